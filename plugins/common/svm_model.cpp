#include "svm_model.hpp"
#include "classifier.hpp"
#include "svm_gemm.hpp"

#include "ctx3d/kernel/util.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>

#include <Eigen/Core>
#include <libsvm/svm.h>

namespace ctx3d::svm {

using namespace io;

Kernel kernel_from(const std::string& n) {
  if (n == "linear") return Kernel::Linear;
  if (n == "rbf") return Kernel::Rbf;
  if (n == "chi2") return Kernel::Chi2;
  if (n == "two_part") return Kernel::TwoPart;
  throw Error("unknown kernel '" + n + "' (linear, rbf, chi2, two_part)");
}
const char* kernel_name(Kernel k) {
  switch (k) {
    case Kernel::Linear: return "linear";
    case Kernel::Rbf: return "rbf";
    case Kernel::Chi2: return "chi2";
    case Kernel::TwoPart: return "two_part";
  }
  return "?";
}

namespace {
bool is_histogram(const std::string& block) { return block == "vfh_shape" || block == "vfh_viewpoint"; }
}  // namespace

void Scaling::finish(const std::vector<FeatureBlock>& blocks, uint32_t dim) {
  mul.assign(dim, 1.0);
  add.assign(dim, 0.0);
  if (mode == "none") return;
  if (mode == "per_feature") {
    for (uint32_t k = 0; k < dim; ++k) {
      if (hi[k] == lo[k]) { mul[k] = 0; add[k] = 0; continue; }  // svm-scale drops constant features
      mul[k] = (upper - lower) / (hi[k] - lo[k]);
      add[k] = lower - lo[k] * mul[k];
    }
    return;
  }
  for (auto& b : blocks) {
    if (is_histogram(b.name)) {
      double m = 0;
      for (uint32_t k = b.offset; k < b.offset + b.width; ++k) m = std::max(m, hi[k]);
      for (uint32_t k = b.offset; k < b.offset + b.width; ++k) mul[k] = m > 0 ? 1.0 / m : 0.0;
    } else {
      for (uint32_t k = b.offset; k < b.offset + b.width; ++k) {
        if (hi[k] == lo[k]) { mul[k] = 0; continue; }
        mul[k] = 1.0 / (hi[k] - lo[k]);
        add[k] = -lo[k] * mul[k];
      }
    }
  }
}

std::string ModelData::serialize() const {
  std::ostringstream o;
  put_tag(o, "ctx3d-svm", 1);
  put<int32_t>(o, static_cast<int32_t>(kernel.type));
  put(o, kernel.gamma);
  put<int32_t>(o, static_cast<int32_t>(kernel.kernel_a));
  put<int32_t>(o, static_cast<int32_t>(kernel.kernel_b));
  put(o, kernel.gamma_a);
  put(o, kernel.gamma_b);
  put(o, kernel.weight_a);
  put(o, kernel.weight_b);
  put_str(o, scaling.mode);
  put(o, scaling.lower);
  put(o, scaling.upper);
  put_vec(o, scaling.lo);
  put_vec(o, scaling.hi);
  put(o, dim);
  put<uint64_t>(o, blocks.size());
  for (auto& b : blocks) {
    put_str(o, b.name);
    put(o, b.offset);
    put(o, b.width);
  }
  put<int32_t>(o, label0);
  put_vec(o, sv);
  put_vec(o, coef);
  put(o, rho);
  put<uint8_t>(o, has_probability);
  put(o, prob_a);
  put(o, prob_b);
  put_str(o, libsvm_text);
  put<uint64_t>(o, n_train);
  put<uint64_t>(o, n_positive);
  return o.str();
}

ModelData ModelData::deserialize(const std::string& payload) {
  std::istringstream i(payload);
  ModelData m;
  auto v = expect_tag(i, "ctx3d-svm");
  if (v != 1) throw Error("model payload version " + std::to_string(v) + " is not supported (this build reads 1)");
  m.kernel.type = static_cast<Kernel>(get<int32_t>(i));
  m.kernel.gamma = get<double>(i);
  m.kernel.kernel_a = static_cast<Kernel>(get<int32_t>(i));
  m.kernel.kernel_b = static_cast<Kernel>(get<int32_t>(i));
  m.kernel.gamma_a = get<double>(i);
  m.kernel.gamma_b = get<double>(i);
  m.kernel.weight_a = get<double>(i);
  m.kernel.weight_b = get<double>(i);
  m.scaling.mode = get_str(i);
  m.scaling.lower = get<double>(i);
  m.scaling.upper = get<double>(i);
  m.scaling.lo = get_vec<double>(i);
  m.scaling.hi = get_vec<double>(i);
  m.dim = get<uint32_t>(i);
  auto nb = get<uint64_t>(i);
  for (uint64_t k = 0; k < nb; ++k) {
    FeatureBlock b;
    b.name = get_str(i);
    b.offset = get<uint32_t>(i);
    b.width = get<uint32_t>(i);
    m.blocks.push_back(b);
  }
  m.label0 = get<int32_t>(i);
  m.sv = get_vec<double>(i);
  m.coef = get_vec<double>(i);
  m.rho = get<double>(i);
  m.has_probability = get<uint8_t>(i) != 0;
  m.prob_a = get<double>(i);
  m.prob_b = get<double>(i);
  m.libsvm_text = get_str(i);
  m.n_train = get<uint64_t>(i);
  m.n_positive = get<uint64_t>(i);
  if (m.scaling.lo.size() != m.dim || m.sv.size() != m.nsv() * m.dim)
    throw Error("model payload is inconsistent (dimensions do not match)");
  m.scaling.finish(m.blocks, m.dim);
  m.part_b.assign(m.dim, 0);
  for (auto& b : m.blocks)
    if (is_histogram(b.name))
      for (uint32_t k = b.offset; k < b.offset + b.width; ++k) m.part_b[k] = 1;
  return m;
}

void ModelData::check_layout(const Samples& s, const std::string& where) const {
  classifier::check_layout(blocks, dim, s, where);
}

namespace {
double rbf(const double* a, const double* b, uint32_t dim, const uint8_t* mask, uint8_t want, double g) {
  double s = 0;
  for (uint32_t k = 0; k < dim; ++k)
    if (!mask || mask[k] == want) {
      double d = a[k] - b[k];
      s += d * d;
    }
  return std::exp(-g * s);
}
double chi2(const double* a, const double* b, uint32_t dim, const uint8_t* mask, uint8_t want, double g) {
  double s = 0;
  for (uint32_t k = 0; k < dim; ++k)
    if (!mask || mask[k] == want) {
      double t = a[k] + b[k];
      if (t > 0) {
        double d = a[k] - b[k];
        s += d * d / t;
      }
    }
  return std::exp(-g * s);
}
double linear(const double* a, const double* b, uint32_t dim, const uint8_t* mask, uint8_t want) {
  double s = 0;
  for (uint32_t k = 0; k < dim; ++k)
    if (!mask || mask[k] == want) s += a[k] * b[k];
  return s;
}
double part(Kernel k, const double* a, const double* b, uint32_t dim, const uint8_t* mask, uint8_t want, double g) {
  switch (k) {
    case Kernel::Linear: return linear(a, b, dim, mask, want);
    case Kernel::Rbf: return rbf(a, b, dim, mask, want, g);
    case Kernel::Chi2: return chi2(a, b, dim, mask, want, g);
    default: throw Error("a part of the two-part kernel cannot itself be two-part");
  }
}
}  // namespace

double kernel_value(const ModelData& m, const double* a, const double* b) {
  const auto& k = m.kernel;
  switch (k.type) {
    case Kernel::Linear: return linear(a, b, m.dim, nullptr, 0);
    case Kernel::Rbf: return rbf(a, b, m.dim, nullptr, 0, k.gamma);
    case Kernel::Chi2: return chi2(a, b, m.dim, nullptr, 0, k.gamma);
    case Kernel::TwoPart:
      return k.weight_a * part(k.kernel_a, a, b, m.dim, m.part_b.data(), 0, k.gamma_a) +
             k.weight_b * part(k.kernel_b, a, b, m.dim, m.part_b.data(), 1, k.gamma_b);
  }
  return 0;
}

void decision_values(const ModelData& m, const double* x, std::size_t n, double* out) {
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const std::size_t nsv = m.nsv(), dim = m.dim;
  if (m.kernel.type == Kernel::Linear) {
    // w = sum_i coef_i sv_i, then one dot product per row.
    std::vector<double> w(dim, 0.0);
    for (std::size_t i = 0; i < nsv; ++i)
      for (std::size_t k = 0; k < dim; ++k) w[k] += m.coef[i] * m.sv[i * dim + k];
    for (std::size_t r = 0; r < n; ++r) {
      double s = 0;
      for (std::size_t k = 0; k < dim; ++k) s += w[k] * x[r * dim + k];
      out[r] = s - m.rho;
    }
    return;
  }
  if (m.kernel.type == Kernel::Rbf) {
    Eigen::Map<const RowMat> X(x, static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(dim));
    Eigen::Map<const RowMat> S(m.sv.data(), static_cast<Eigen::Index>(nsv), static_cast<Eigen::Index>(dim));
    Eigen::VectorXd ss = S.rowwise().squaredNorm();
    Eigen::Map<const Eigen::VectorXd> coef(m.coef.data(), static_cast<Eigen::Index>(nsv));
    const Eigen::Index block = 256;
    RowMat G;
    for (Eigen::Index r0 = 0; r0 < static_cast<Eigen::Index>(n); r0 += block) {
      Eigen::Index nb = std::min<Eigen::Index>(block, static_cast<Eigen::Index>(n) - r0);
      G.noalias() = X.middleRows(r0, nb) * S.transpose();
      for (Eigen::Index r = 0; r < nb; ++r) {
        double xx = X.row(r0 + r).squaredNorm(), s = 0;
        for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(nsv); ++j)
          s += coef[j] * std::exp(-m.kernel.gamma * std::max(0.0, xx + ss[j] - 2 * G(r, j)));
        out[r0 + r] = s - m.rho;
      }
    }
    return;
  }
  for (std::size_t r = 0; r < n; ++r) {
    double s = 0;
    for (std::size_t i = 0; i < nsv; ++i) s += m.coef[i] * kernel_value(m, x + r * dim, m.sv.data() + i * dim);
    out[r] = s - m.rho;
  }
}

struct FastPredictor::Impl {
  using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const ModelData& m;
  RowMatF S;          // support vectors, nsv x dim
  Eigen::VectorXf ss, coef, w;
  float gamma = 0;
  bool simd = false;          // AVX2 + FMA product (svm_gemm_avx2.cpp), chosen at run time
  std::size_t dp = 0;         // padded row length for it
  std::vector<float> Sp;      // support vectors, nsv x dp, zero padded
  explicit Impl(const ModelData& md) : m(md) {}
};

FastPredictor::FastPredictor(const ModelData& m, bool allow_simd) : impl_(new Impl(m)) {
  const auto nsv = static_cast<Eigen::Index>(m.nsv()), dim = static_cast<Eigen::Index>(m.dim);
  impl_->coef.resize(nsv);
  for (Eigen::Index i = 0; i < nsv; ++i) impl_->coef[i] = static_cast<float>(m.coef[i]);
  if (m.kernel.type == Kernel::Linear) {
    impl_->w = Eigen::VectorXf::Zero(dim);
    for (Eigen::Index i = 0; i < nsv; ++i)
      for (Eigen::Index k = 0; k < dim; ++k) impl_->w[k] += static_cast<float>(m.coef[i] * m.sv[i * dim + k]);
  } else if (m.kernel.type == Kernel::Rbf) {
    impl_->S.resize(nsv, dim);
    for (Eigen::Index i = 0; i < nsv; ++i)
      for (Eigen::Index k = 0; k < dim; ++k) impl_->S(i, k) = static_cast<float>(m.sv[i * dim + k]);
    impl_->ss = impl_->S.rowwise().squaredNorm();
    impl_->gamma = static_cast<float>(m.kernel.gamma);
    impl_->simd = allow_simd && have_avx2_fma();
    if (impl_->simd) {
      impl_->dp = (m.dim + 7) / 8 * 8;
      impl_->Sp.assign(m.nsv() * impl_->dp, 0.f);
      for (std::size_t i = 0; i < m.nsv(); ++i)
        for (std::size_t k = 0; k < m.dim; ++k) impl_->Sp[i * impl_->dp + k] = impl_->S(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
    }
  }
}
bool FastPredictor::uses_simd() const { return impl_->simd; }
FastPredictor::~FastPredictor() { delete impl_; }

void FastPredictor::decision_values(const float* x, std::size_t n, double* out) const {
  using RowMatF = Impl::RowMatF;
  const ModelData& m = impl_->m;
  const auto dim = static_cast<Eigen::Index>(m.dim);
  if (m.kernel.type == Kernel::Linear) {
    Eigen::Map<const RowMatF> X(x, static_cast<Eigen::Index>(n), dim);
    Eigen::VectorXf d = X * impl_->w;
    for (std::size_t r = 0; r < n; ++r) out[r] = static_cast<double>(d[static_cast<Eigen::Index>(r)]) - m.rho;
    return;
  }
  if (m.kernel.type != Kernel::Rbf) {  // exact path for the kernels without a matrix form
    std::vector<double> xd(x, x + n * m.dim);
    ctx3d::svm::decision_values(m, xd.data(), n, out);
    return;
  }
  // Blocks of 64 rows keep the 64 x nsv kernel block in cache.
  const Eigen::Index block = 64;
  RowMatF G;
  Eigen::VectorXf xx, d;
  std::vector<float> Xp(impl_->simd ? block * impl_->dp : 0, 0.f);
  const auto nsv = static_cast<Eigen::Index>(m.nsv());
  for (Eigen::Index r0 = 0; r0 < static_cast<Eigen::Index>(n); r0 += block) {
    Eigen::Index nb = std::min<Eigen::Index>(block, static_cast<Eigen::Index>(n) - r0);
    Eigen::Map<const RowMatF> X(x + r0 * dim, nb, dim);
    if (impl_->simd) {
      for (Eigen::Index r = 0; r < nb; ++r) std::copy(x + (r0 + r) * dim, x + (r0 + r + 1) * dim, Xp.data() + r * impl_->dp);
      G.resize(nb, nsv);
      gemm_xst_avx2(Xp.data(), static_cast<std::size_t>(nb), impl_->Sp.data(), m.nsv(), impl_->dp, G.data());
      xx = X.rowwise().squaredNorm();
      d.resize(nb);
      rbf_sum_avx2(G.data(), static_cast<std::size_t>(nb), m.nsv(), xx.data(), impl_->ss.data(), impl_->coef.data(),
                   impl_->gamma, d.data());
      for (Eigen::Index r = 0; r < nb; ++r) out[r0 + r] = static_cast<double>(d[r]) - m.rho;
      continue;
    } else {
      G.noalias() = X * impl_->S.transpose();
    }
    xx = X.rowwise().squaredNorm();
    G *= -2.f;
    G.colwise() += xx;
    G.rowwise() += impl_->ss.transpose();
    G = (G.array().max(0.f) * (-impl_->gamma)).exp().matrix();
    d.noalias() = G * impl_->coef;
    for (Eigen::Index r = 0; r < nb; ++r) out[r0 + r] = static_cast<double>(d[r]) - m.rho;
  }
}

double positive_probability(const ModelData& m, double dec) {
  if (!m.has_probability) throw Error("the model was trained without probability estimates (probability=false)");
  // LIBSVM's sigmoid_predict, clamped as in svm_predict_probability.
  double f = dec * m.prob_a + m.prob_b;
  double p = f >= 0 ? std::exp(-f) / (1.0 + std::exp(-f)) : 1.0 / (1 + std::exp(f));
  p = std::min(std::max(p, 1e-7), 1 - 1e-7);
  return m.label0 == 1 ? p : 1 - p;
}

namespace {
// A temporary file that is removed when it goes out of scope, also on an exception.
struct TempFile {
  char path[32] = "/tmp/ctx3d-svm-XXXXXX";
  TempFile() {
    int fd = ::mkstemp(path);
    if (fd < 0) throw Error("cannot create a temporary file for the LIBSVM model");
    ::close(fd);
  }
  ~TempFile() { std::remove(path); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
};
}  // namespace

svm_model* load_libsvm(const ModelData& m) {
  if (m.libsvm_text.empty()) throw Error("the model has no LIBSVM model text (precomputed kernels keep none)");
  TempFile f;
  std::ofstream(f.path) << m.libsvm_text;
  svm_model* model = nullptr;
  {
    std::lock_guard<std::mutex> lk(named_mutex("libsvm"));  // svm_load_model calls setlocale
    model = svm_load_model(f.path);
  }
  if (!model) throw Error("LIBSVM could not read the stored model");
  return model;
}

std::string save_libsvm(const svm_model* model) {
  TempFile f;
  int saved;
  {
    std::lock_guard<std::mutex> lk(named_mutex("libsvm"));  // svm_save_model calls setlocale
    saved = svm_save_model(f.path, model);
  }
  if (saved != 0) throw Error("LIBSVM could not write the trained model");
  std::ifstream in(f.path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace ctx3d::svm
