// A small RAII layer over XGBoost's C API (<xgboost/c_api.h>, Debian's libxgboost 1.7):
// every call's return code checked, XGBGetLastError's text in the ctx3d::Error, handles
// freed on every path. Only what gbt.train and gbt.predict use.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace ctx3d::gbt {

constexpr const char* kFormat = "ctx3d-gbt/1";  // Model::format; the payload is XGBoost's UBJSON model

// "1.7.4": the library actually loaded.
std::string xgboost_version();

// A dense training matrix (row-major n x dim floats, no missing values) with 0/1 labels.
class DMatrix {
 public:
  DMatrix(const float* x, std::size_t n, std::size_t dim, int threads);
  ~DMatrix();
  DMatrix(const DMatrix&) = delete;
  DMatrix& operator=(const DMatrix&) = delete;
  void set_labels(const std::vector<float>& y);
  void* handle() const { return h_; }

 private:
  void* h_ = nullptr;
};

class Booster {
 public:
  Booster();                                     // empty, for load()
  explicit Booster(const DMatrix& train);        // to be trained on `train`
  ~Booster();
  Booster(const Booster&) = delete;
  Booster& operator=(const Booster&) = delete;

  void set(const std::string& name, const std::string& value);
  void update(int iteration, const DMatrix& train);  // one boosting round
  std::string save_ubj() const;                      // the model, XGBoost's UBJSON format
  void load(const std::string& bytes);
  int rounds() const;
  std::size_t features() const;
  // P(positive) for n dense rows (row-major n x dim floats), XGBoost's in-place prediction
  // (no DMatrix copy), using the booster's nthread.
  void predict_dense(const float* x, std::size_t n, std::size_t dim, float* out) const;

 private:
  void* h_ = nullptr;
};

}  // namespace ctx3d::gbt
