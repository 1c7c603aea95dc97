// The context model: scaling fitted on the training samples, the kernel, the feature
// layout it was trained on, and the binary C-SVC decision function with Platt's sigmoid.
// Stored as one self-describing payload in a ctx3d::Model ("ctx3d-svm/1").
#pragma once

#include <string>
#include <vector>

#include "ctx3d/artifacts.hpp"

struct svm_model;

namespace ctx3d::svm {

enum class Kernel { Linear, Rbf, Chi2, TwoPart };
Kernel kernel_from(const std::string& name);
const char* kernel_name(Kernel k);

struct KernelSpec {
  Kernel type = Kernel::Rbf;
  double gamma = 0.01;                    // rbf, chi2
  // two-part: part a = scalar blocks (height, orientation, offset), part b = histograms
  Kernel kernel_a = Kernel::Rbf, kernel_b = Kernel::Chi2;
  double gamma_a = 1, gamma_b = 0.01, weight_a = 0.5, weight_b = 0.5;
};

// svm-scale semantics per feature (x' = lower + (upper - lower)(x - min)/(max - min), a
// constant feature becomes 0), or per block: scalar blocks to [0, 1] per feature and each
// histogram block divided by its largest training value, so histograms stay non-negative.
struct Scaling {
  std::string mode = "per_feature";  // per_feature | per_block | none
  double lower = -1, upper = 1;
  std::vector<double> lo, hi;        // per feature: min and max on the training set
  std::vector<double> mul, add;      // derived: x' = x * mul + add
  void finish(const std::vector<FeatureBlock>& blocks, uint32_t dim);
  // per_block values are clipped at 0: a test value below the training minimum must not
  // turn negative, or the chi-square kernel would be undefined for it.
  void apply(const float* in, double* out, uint32_t dim) const {
    const bool clip = mode == "per_block";
    for (uint32_t k = 0; k < dim; ++k) {
      double v = mul.empty() ? in[k] : in[k] * mul[k] + add[k];
      out[k] = clip && v < 0 ? 0.0 : v;
    }
  }
};

struct ModelData {
  KernelSpec kernel;
  Scaling scaling;
  uint32_t dim = 0;
  std::vector<FeatureBlock> blocks;
  std::vector<uint8_t> part_b;   // per feature: 1 when in a histogram block (two-part kernel)
  int label0 = 1;                // LIBSVM's first label: decision values are for it
  std::vector<double> sv;        // support vectors, scaled, dense (nsv x dim)
  std::vector<double> coef;      // y_i alpha_i
  double rho = 0;
  bool has_probability = false;
  double prob_a = 0, prob_b = 0;
  std::string libsvm_text;       // LIBSVM's own model file (linear and rbf)
  std::size_t n_train = 0, n_positive = 0;

  std::size_t nsv() const { return coef.size(); }
  std::string serialize() const;
  static ModelData deserialize(const std::string& payload);
  // The layout check at prediction: a clear message when the samples do not match.
  void check_layout(const Samples& s, const std::string& where) const;
};

constexpr const char* kFormat = "ctx3d-svm/1";

// K(a, b) for this model's kernel, on scaled dense vectors.
double kernel_value(const ModelData& m, const double* a, const double* b);
// Decision values for n scaled rows (row-major n x dim), computed from the model directly:
// for RBF one matrix product per block of rows (|x|^2 + |s|^2 - 2 x.s), for linear one dot.
void decision_values(const ModelData& m, const double* x, std::size_t n, double* out);
// The fast predictor: the same decision function in single precision, for linear and RBF
// (one float matrix product per block of rows, Eigen's vectorised exp, one matrix-vector
// product with the coefficients). Agrees with LIBSVM within about 1e-5 in probability; the
// double-precision decision_values above is the exact one the oracle tests use. Other
// kernels fall back to decision_values. Built once per model, then used from any thread.
class FastPredictor {
 public:
  // allow_simd: use the AVX2 + FMA product when the CPU has it (false: baseline only).
  explicit FastPredictor(const ModelData& m, bool allow_simd = true);
  ~FastPredictor();
  FastPredictor(const FastPredictor&) = delete;
  FastPredictor& operator=(const FastPredictor&) = delete;
  // n scaled rows (row-major n x dim, float) -> decision values.
  void decision_values(const float* x, std::size_t n, double* out) const;
  bool uses_simd() const;

 private:
  struct Impl;
  Impl* impl_;
};

// P(sample is positive) from a decision value, as LIBSVM's svm_predict_probability.
double positive_probability(const ModelData& m, double dec);

// LIBSVM's own model (linear, rbf) for the reference predictor; caller frees it.
svm_model* load_libsvm(const ModelData& m);

// LIBSVM's text form of a model (svm_save_model), kept in ModelData::libsvm_text so the
// reference predictor can load it back. LIBSVM only reads and writes files, so both go
// through one temporary file here.
std::string save_libsvm(const svm_model* model);

}  // namespace ctx3d::svm
