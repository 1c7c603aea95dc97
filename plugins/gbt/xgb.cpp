#include "xgb.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>

#include <xgboost/c_api.h>

#include "ctx3d/data.hpp"

namespace ctx3d::gbt {

namespace {
void check(int rc, const char* call) {
  if (rc != 0) {
    const char* e = XGBGetLastError();
    throw Error(std::string("XGBoost ") + call + " failed: " + (e && *e ? e : "(no message)"));
  }
}
}  // namespace

std::string xgboost_version() {
  int major = 0, minor = 0, patch = 0;
  XGBoostVersion(&major, &minor, &patch);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch);
}

DMatrix::DMatrix(const float* x, std::size_t n, std::size_t dim, int threads) {
  DMatrixHandle h = nullptr;
  // missing = NaN: callers have refused non-finite features, so every value is kept.
  check(XGDMatrixCreateFromMat_omp(x, static_cast<bst_ulong>(n), static_cast<bst_ulong>(dim), NAN, &h, threads),
        "XGDMatrixCreateFromMat_omp");
  h_ = h;
}
DMatrix::~DMatrix() {
  if (h_) XGDMatrixFree(h_);
}
void DMatrix::set_labels(const std::vector<float>& y) {
  check(XGDMatrixSetFloatInfo(h_, "label", y.data(), static_cast<bst_ulong>(y.size())), "XGDMatrixSetFloatInfo(label)");
}

Booster::Booster() {
  BoosterHandle h = nullptr;
  check(XGBoosterCreate(nullptr, 0, &h), "XGBoosterCreate");
  h_ = h;
}
Booster::Booster(const DMatrix& train) {
  BoosterHandle h = nullptr;
  DMatrixHandle d[1] = {train.handle()};
  check(XGBoosterCreate(d, 1, &h), "XGBoosterCreate");
  h_ = h;
}
Booster::~Booster() {
  if (h_) XGBoosterFree(h_);
}
void Booster::set(const std::string& name, const std::string& value) {
  check(XGBoosterSetParam(h_, name.c_str(), value.c_str()), ("XGBoosterSetParam(" + name + "=" + value + ")").c_str());
}
void Booster::update(int iteration, const DMatrix& train) {
  check(XGBoosterUpdateOneIter(h_, iteration, train.handle()), "XGBoosterUpdateOneIter");
}
std::string Booster::save_ubj() const {
  bst_ulong len = 0;
  const char* buf = nullptr;
  check(XGBoosterSaveModelToBuffer(h_, R"({"format": "ubj"})", &len, &buf), "XGBoosterSaveModelToBuffer");
  return std::string(buf, static_cast<std::size_t>(len));  // copied before any other XGBoost call
}
void Booster::load(const std::string& bytes) {
  check(XGBoosterLoadModelFromBuffer(h_, bytes.data(), static_cast<bst_ulong>(bytes.size())), "XGBoosterLoadModelFromBuffer");
}
int Booster::rounds() const {
  int r = 0;
  check(XGBoosterBoostedRounds(h_, &r), "XGBoosterBoostedRounds");
  return r;
}
std::size_t Booster::features() const {
  bst_ulong n = 0;
  check(XGBoosterGetNumFeature(h_, &n), "XGBoosterGetNumFeature");
  return static_cast<std::size_t>(n);
}
void Booster::predict_dense(const float* x, std::size_t n, std::size_t dim, float* out) const {
  if (n == 0) return;
  // NumPy's __array_interface__ (version 3) for the caller's buffer: XGBoost reads it in place.
  const std::string values = "{\"data\": [" + std::to_string(reinterpret_cast<std::uintptr_t>(x)) +
                             ", true], \"shape\": [" + std::to_string(n) + ", " + std::to_string(dim) +
                             "], \"typestr\": \"<f4\", \"version\": 3}";
  const char* config = R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false, "missing": NaN, "cache_id": 0})";
  const bst_ulong* shape = nullptr;
  bst_ulong ndim = 0;
  const float* result = nullptr;
  check(XGBoosterPredictFromDense(h_, values.c_str(), config, nullptr, &shape, &ndim, &result), "XGBoosterPredictFromDense");
  bst_ulong total = 1;
  for (bst_ulong k = 0; k < ndim; ++k) total *= shape[k];
  if (total != n)
    throw Error("XGBoost returned " + std::to_string(total) + " predictions for " + std::to_string(n) +
                " rows (not a binary model?)");
  std::memcpy(out, result, n * sizeof(float));
}

}  // namespace ctx3d::gbt
