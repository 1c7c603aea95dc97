// svm.train — LIBSVM C-SVC on the (balanced) training samples of many scenes (thesis 3.2.2,
// Learning; 3.2.3). Scaling is fitted here, on the training samples only, and stored with
// the model. Linear and RBF kernels go to LIBSVM directly; chi-square and the two-part
// kernel through LIBSVM's precomputed-kernel mode.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>

#include <libsvm/svm.h>

#include "../common/parallel.hpp"
#include "../common/svm_model.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/kernel/util.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

// LIBSVM's rand() state, print hook and locale switching are process-wide.
std::mutex& libsvm_mutex() { return named_mutex("libsvm"); }
void quiet(const char*) {}

class Train : public Stage {
 public:
  static constexpr Gather<Samples> kSamples{"samples"};
  static constexpr Out<Model> kModel{"model"};
  static constexpr Par<std::string> kKernel{"kernel"};
  static constexpr Par<double> kC{"C"};
  static constexpr Par<double> kGamma{"gamma"};
  static constexpr Par<double> kWeightPositive{"weight_positive"};
  static constexpr Par<double> kWeightNegative{"weight_negative"};
  static constexpr Par<std::string> kKernelA{"kernel_a"};
  static constexpr Par<std::string> kKernelB{"kernel_b"};
  static constexpr Par<double> kGammaA{"gamma_a"};
  static constexpr Par<double> kGammaB{"gamma_b"};
  static constexpr Par<double> kWeightA{"weight_a"};
  static constexpr Par<double> kWeightB{"weight_b"};
  static constexpr Par<std::string> kScaling{"scaling"};
  static constexpr Par<double> kLower{"lower"};
  static constexpr Par<double> kUpper{"upper"};
  static constexpr Par<bool> kProbability{"probability"};
  static constexpr Par<double> kCacheMb{"cache_mb"};
  static constexpr Par<double> kEps{"eps"};
  static constexpr Par<bool> kShrinking{"shrinking"};
  static constexpr Par<int> kLibsvmSeed{"libsvm_seed"};

  static StageSpec spec() {
    return StageSpec("svm.train",
                     "Trains a LIBSVM C-SVC context model with per-class weights and Platt probabilities; kernels "
                     "linear, rbf, chi2 (exp(-gamma chi^2)) and two_part (one kernel on [h, theta], one on the histograms).")
        .gather_input(kSamples, "training samples (every item is used)")
        .output(kModel,
                "the self-contained model: LIBSVM decision function, scaling, layout, kernel, and the preprocessing "
                "its samples were made with (meta pre.spacing, pre.normal_radius, pre.object_size, ...)")
        .param(Param::Enum(kKernel, "rbf", {"linear", "rbf", "chi2", "two_part"}).describe("kernel"))
        .param(Param::Float(kC, 1).range(1e-6, 1e9).describe("misclassification cost"))
        .param(Param::Float(kGamma, 0.01).range(1e-9, 1e6).describe("gamma of rbf / chi2"))
        .param(Param::Float(kWeightPositive, 1).range(1e-6, 1e6).describe("C multiplier of the positive class (thesis w_1)"))
        .param(Param::Float(kWeightNegative, 1).range(1e-6, 1e6).describe("C multiplier of the negative class (w_-1)"))
        .param(Param::Enum(kKernelA, "rbf", {"linear", "rbf", "chi2"}).describe("two_part: kernel on the scalar blocks"))
        .param(Param::Enum(kKernelB, "chi2", {"linear", "rbf", "chi2"}).describe("two_part: kernel on the histogram blocks"))
        .param(Param::Float(kGammaA, 1).range(1e-9, 1e6).describe("two_part: gamma of kernel_a"))
        .param(Param::Float(kGammaB, 0.01).range(1e-9, 1e6).describe("two_part: gamma of kernel_b"))
        .param(Param::Float(kWeightA, 0.5).range(0, 1e6).describe("two_part: weight of kernel_a"))
        .param(Param::Float(kWeightB, 0.5).range(0, 1e6).describe("two_part: weight of kernel_b"))
        .param(Param::Enum(kScaling, "auto", {"auto", "per_feature", "per_block", "none"})
                   .describe("auto: per_feature for linear/rbf, per_block (non-negative) for chi2/two_part"))
        .param(Param::Float(kLower, -1).describe("per_feature scaling: lower bound (svm-scale -l)"))
        .param(Param::Float(kUpper, 1).describe("per_feature scaling: upper bound (svm-scale -u)"))
        .param(Param::Bool(kProbability, true).describe("fit Platt's sigmoid (LIBSVM -b 1)"))
        .param(Param::Float(kCacheMb, 500).with_unit("MiB").range(1, 100000).describe("LIBSVM kernel cache"))
        .param(Param::Float(kEps, 0.001).range(1e-12, 1).describe("LIBSVM stopping tolerance"))
        .param(Param::Bool(kShrinking, true).describe("LIBSVM shrinking heuristics"))
        .param(Param::Int(kLibsvmSeed, 1).describe("srand() seed for LIBSVM's probability cross-validation (1 = svm-train's)"))
        .with_version("2");  // 2: the model records the preprocessing (meta pre.*)
  }

  void run(Context& ctx) override {
    // Concatenate every gathered item.
    auto items = ctx.all(kSamples);
    if (items.empty()) throw Error("no training samples are connected");
    const auto& first = *items[0].second;
    uint32_t dim = first.dim;
    std::size_t l = 0;
    for (auto& it : items) {
      if (it.second->dim != dim || it.second->blocks.size() != first.blocks.size())
        throw Error("training samples of '" + it.first + "' have another feature layout than those of '" + items[0].first + "'");
      l += it.second->rows();
    }
    if (l == 0) throw Error("the training set is empty");
    // The preprocessing the samples were made with goes into the model (meta "pre.<key>"),
    // so svm.predict can refuse samples made otherwise.
    std::vector<std::pair<std::string, const provenance::Map*>> records;
    for (auto& it : items) records.emplace_back(it.first, &it.second->provenance);
    std::size_t unrecorded = 0;
    const auto pre = provenance::merge(records, &unrecorded);
    if (pre.empty())
      ctx.warn("the training samples record no preprocessing: svm.predict cannot check that it is given samples made the same way");
    std::vector<const float*> rows;
    std::vector<double> y;
    rows.reserve(l);
    for (auto& it : items)
      for (std::size_t r = 0; r < it.second->rows(); ++r) {
        const float* x = it.second->row(r);
        for (uint32_t k = 0; k < dim; ++k)
          if (!std::isfinite(x[k]))
            throw Error("training sample " + std::to_string(r) + " of '" + it.first + "' has a non-finite feature " +
                        std::to_string(k));
        if (it.second->y[r] == 0) throw Error("training samples of '" + it.first + "' are unlabelled");
        rows.push_back(x);
        y.push_back(it.second->y[r] > 0 ? 1 : -1);
      }
    std::size_t pos = static_cast<std::size_t>(std::count(y.begin(), y.end(), 1.0));
    if (pos == 0 || pos == l)
      throw Error("the training set holds a single class (" + std::to_string(pos) + " positive of " + std::to_string(l) + ")");

    svm::ModelData m;
    m.dim = dim;
    m.blocks = first.blocks;
    m.kernel.type = svm::kernel_from(ctx.get(kKernel));
    m.kernel.gamma = ctx.get(kGamma);
    m.kernel.kernel_a = svm::kernel_from(ctx.get(kKernelA));
    m.kernel.kernel_b = svm::kernel_from(ctx.get(kKernelB));
    m.kernel.gamma_a = ctx.get(kGammaA);
    m.kernel.gamma_b = ctx.get(kGammaB);
    m.kernel.weight_a = ctx.get(kWeightA);
    m.kernel.weight_b = ctx.get(kWeightB);
    bool precomputed = m.kernel.type == svm::Kernel::Chi2 || m.kernel.type == svm::Kernel::TwoPart;
    std::string mode = ctx.get(kScaling);
    if (mode == "auto") mode = precomputed ? "per_block" : "per_feature";
    m.scaling.mode = mode;
    m.scaling.lower = ctx.get(kLower);
    m.scaling.upper = ctx.get(kUpper);
    m.scaling.lo.assign(dim, INFINITY);
    m.scaling.hi.assign(dim, -INFINITY);
    for (auto* x : rows)
      for (uint32_t k = 0; k < dim; ++k) {
        m.scaling.lo[k] = std::min(m.scaling.lo[k], static_cast<double>(x[k]));
        m.scaling.hi[k] = std::max(m.scaling.hi[k], static_cast<double>(x[k]));
      }
    m.scaling.finish(m.blocks, dim);
    // The serialised model must reproduce these multipliers: build part_b the same way.
    m = svm::ModelData::deserialize(m.serialize());
    std::vector<double> X(l * dim);
    for (std::size_t r = 0; r < l; ++r) m.scaling.apply(rows[r], X.data() + r * dim, dim);
    if (precomputed)
      for (double v : X)
        if (v < 0) throw Error("the chi-square kernel needs non-negative features; use scaling=per_block or lower=0");
    m.n_train = l;
    m.n_positive = pos;

    // The problem: sparse rows (zeros omitted, as svm-scale writes them) or kernel rows.
    std::vector<std::vector<svm_node>> nodes(l);
    if (!precomputed) {
      for (std::size_t r = 0; r < l; ++r) {
        for (uint32_t k = 0; k < dim; ++k)
          if (X[r * dim + k] != 0) nodes[r].push_back({static_cast<int>(k + 1), X[r * dim + k]});
        nodes[r].push_back({-1, 0});
      }
    } else {
      ctx.log("computing the " + std::to_string(l) + " x " + std::to_string(l) + " kernel matrix");
      for (auto& n : nodes) n.resize(l + 2);
      parallel_for(ctx, l, [&](std::size_t i) {
        nodes[i][0] = {0, static_cast<double>(i + 1)};
        for (std::size_t j = 0; j < l; ++j)
          nodes[i][j + 1] = {static_cast<int>(j + 1), svm::kernel_value(m, X.data() + i * dim, X.data() + j * dim)};
        nodes[i][l + 1] = {-1, 0};
      });
    }
    std::vector<svm_node*> xs(l);
    for (std::size_t r = 0; r < l; ++r) xs[r] = nodes[r].data();
    svm_problem prob;
    prob.l = static_cast<int>(l);
    prob.y = y.data();
    prob.x = xs.data();
    svm_parameter par{};
    par.svm_type = C_SVC;
    par.kernel_type = m.kernel.type == svm::Kernel::Linear ? LINEAR : m.kernel.type == svm::Kernel::Rbf ? RBF : PRECOMPUTED;
    par.gamma = m.kernel.gamma;
    par.degree = 3;
    par.cache_size = ctx.get(kCacheMb);
    par.eps = ctx.get(kEps);
    par.C = ctx.get(kC);
    int labels[2] = {1, -1};
    double weights[2] = {ctx.get(kWeightPositive), ctx.get(kWeightNegative)};
    par.nr_weight = 2;
    par.weight_label = labels;
    par.weight = weights;
    par.shrinking = ctx.get(kShrinking) ? 1 : 0;
    par.probability = ctx.get(kProbability) ? 1 : 0;
    if (const char* err = svm_check_parameter(&prob, &par)) throw Error(std::string("LIBSVM refuses the parameters: ") + err);
    auto t0 = std::chrono::steady_clock::now();
    svm_model* model = nullptr;
    {
      std::lock_guard<std::mutex> lk(libsvm_mutex());
      svm_set_print_string_function(&quiet);
      std::srand(static_cast<unsigned>(ctx.get(kLibsvmSeed)));
      model = svm_train(&prob, &par);
    }
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Copy the decision function out of LIBSVM's model.
    int nsv = model->l;
    m.label0 = model->label[0];
    m.rho = model->rho[0];
    m.has_probability = model->probA && model->probB;
    if (m.has_probability) {
      m.prob_a = model->probA[0];
      m.prob_b = model->probB[0];
    }
    m.coef.assign(model->sv_coef[0], model->sv_coef[0] + nsv);
    m.sv.assign(static_cast<std::size_t>(nsv) * dim, 0.0);
    for (int i = 0; i < nsv; ++i) {
      std::size_t src = static_cast<std::size_t>(model->sv_indices[i] - 1);  // 1-based training index
      std::copy(X.begin() + static_cast<std::ptrdiff_t>(src * dim), X.begin() + static_cast<std::ptrdiff_t>((src + 1) * dim),
                m.sv.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(i) * dim));
    }
    try {
      if (!precomputed) m.libsvm_text = svm::save_libsvm(model);  // for the LIBSVM reference predictor
    } catch (...) {
      svm_free_and_destroy_model(&model);
      throw;
    }
    svm_free_and_destroy_model(&model);
    auto out = std::make_shared<Model>();
    out->format = svm::kFormat;
    out->payload = m.serialize();
    out->meta["kernel"] = svm::kernel_name(m.kernel.type);
    out->meta["support_vectors"] = std::to_string(nsv);
    out->meta["training_samples"] = std::to_string(l);
    out->meta["scaling"] = mode;
    for (auto& kv : pre) out->meta["pre." + kv.first] = kv.second;
    ctx.metric("training_samples", static_cast<double>(l));
    ctx.metric("positives", static_cast<double>(pos));
    ctx.metric("support_vectors", nsv);
    ctx.metric("train_s", secs);
    ctx.log("trained on " + std::to_string(l) + " samples (" + std::to_string(pos) + " positive): " + std::to_string(nsv) +
            " support vectors in " + std::to_string(secs) + " s");
    ctx.out(kModel, out);
  }
};

}  // namespace

CTX3D_PLUGIN("svm_train", "1.0", Train)
