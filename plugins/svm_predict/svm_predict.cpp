// svm.predict — context probabilities for every sample, then per candidate ("from sample
// base to point base", thesis 3.4.1): the maximum, or the mean, over the samples that have
// the candidate as OPoint. Decision values are computed from the model directly in
// batches, in single precision (method=fast) or double (method=exact), or by LIBSVM's
// svm_predict_probability per sample (method=libsvm, the reference).
#include <cmath>
#include <memory>
#include <mutex>

#include <libsvm/svm.h>

#include "../common/classifier.hpp"
#include "../common/parallel.hpp"
#include "../common/svm_model.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Predict : public Stage {
 public:
  static constexpr Par<std::string> kMethod{"method"};

  static StageSpec spec() {
    return classifier::predict_spec("svm.predict", "Probability of being the object's context for every sample and every candidate.",
                                    "a model from svm.train")
        .param(Param::Enum(kMethod, "fast", {"fast", "exact", "libsvm"})
                   .describe("fast: batched float decision values; exact: the same in double; libsvm: svm_predict_probability per sample"))
        .param(classifier::prior_param())
        .chunkable_input(classifier::kSamples)
        .with_version("3");  // 2: refuses samples made with another preprocessing than the model's; 3: prior
  }

  void run(Context& ctx) override {
    auto model = ctx.in(classifier::kModel);
    auto cand = ctx.in(classifier::kCandidates);
    if (model->format != svm::kFormat)
      throw Error("model format '" + model->format + "' is not '" + svm::kFormat + "'" +
                  (model->format.rfind("ctx3d-gbt", 0) == 0 ? std::string(": a gbt.train model, predict it with gbt.predict (classifier=gbt)")
                                                            : std::string(" (not made by svm.train?)")));
    auto m = svm::ModelData::deserialize(model->payload);
    const bool use_libsvm = ctx.get(kMethod) == "libsvm";
    const bool exact = ctx.get(kMethod) == "exact";
    std::unique_ptr<svm::FastPredictor> fast;
    svm_model* lib = nullptr;
    // Only the candidates of the samples are kept (classifier::take_samples), and rows are
    // scored in blocks of kBlock from the scene's first row, chunked (--chunks) or not.
    Samples kept;
    std::vector<double> p;
    std::size_t bad = 0;
    auto check = [&](const Samples& s, const std::string& id, bool first) {
      m.check_layout(s, "scene '" + id + "'");  // every chunk
      if (!first) return;
      classifier::check_preprocessing(ctx, *model, s, id);
      if (!m.has_probability) throw Error("the model was trained with probability=false; it gives no probabilities");
      if (!use_libsvm && !exact) fast = std::make_unique<svm::FastPredictor>(m);
      if (use_libsvm) lib = svm::load_libsvm(m);
    };
    auto score = [&](const float* x, std::size_t n) {
      const std::size_t r_first = p.size();
      p.resize(r_first + n);
      bad += probabilities(ctx, m, x, n, fast.get(), lib, p.data() + r_first);
    };
    std::string id;
    try {
      id = classifier::take_samples(ctx, *cand, m.dim, kBlock, kept, check, score);
    } catch (...) {
      if (lib) svm_free_and_destroy_model(&lib);
      throw;
    }
    if (lib) svm_free_and_destroy_model(&lib);
    if (bad) throw Error("scene '" + id + "': " + std::to_string(bad) + " sample features are NaN or infinite");
    // Samples to candidates.
    classifier::correct_prior(ctx, *model, p);
    auto out = classifier::to_candidates(ctx, kept, *cand, p, id, ctx.get(classifier::kAggregate) == "mean",
                                         ctx.get(classifier::kObjectClass));
    ctx.out(classifier::kProbabilities, out);
  }

 private:
  // The positive-class probability of each of n rows (n x dim) into p; returns the number of
  // non-finite features (the blocks holding them are left unscored).
  static constexpr std::size_t kBlock = 1024;
  static std::size_t probabilities(Context& ctx, const svm::ModelData& m, const float* rows, std::size_t n,
                                   const svm::FastPredictor* fast, svm_model* lib, double* p) {
    const std::size_t dim = m.dim;
    const std::size_t block = kBlock;
    std::size_t blocks = (n + block - 1) / block;
    std::size_t bad = 0;
    std::mutex bad_m;
    parallel_for(ctx, blocks, [&](std::size_t b) {
      std::size_t r0 = b * block, nb = std::min(block, n - r0);
      // Per-thread buffers, reused block after block (no allocation in the loop).
      thread_local std::vector<double> X, dec;
      thread_local std::vector<float> Xf;
      X.resize(nb * dim);
      dec.resize(nb);
      Xf.resize(fast ? nb * dim : 0);
      std::size_t nonfinite = 0;
      for (std::size_t r = 0; r < nb; ++r) {
        const float* x = rows + (r0 + r) * dim;
        for (std::size_t k = 0; k < dim; ++k) nonfinite += !std::isfinite(x[k]);
        m.scaling.apply(x, X.data() + r * dim, static_cast<uint32_t>(dim));
      }
      if (fast)
        for (std::size_t k = 0; k < nb * dim; ++k) Xf[k] = static_cast<float>(X[k]);
      if (nonfinite) {
        std::lock_guard<std::mutex> lk(bad_m);
        bad += nonfinite;
        return;
      }
      if (lib) {
        std::vector<svm_node> nodes(dim + 1);
        double est[2];
        int labels[2];
        svm_get_labels(lib, labels);
        for (std::size_t r = 0; r < nb; ++r) {
          std::size_t j = 0;
          for (std::size_t k = 0; k < dim; ++k)
            if (X[r * dim + k] != 0) nodes[j++] = {static_cast<int>(k + 1), X[r * dim + k]};
          nodes[j] = {-1, 0};
          svm_predict_probability(lib, nodes.data(), est);
          p[r0 + r] = labels[0] == 1 ? est[0] : est[1];
        }
      } else {
        if (fast) fast->decision_values(Xf.data(), nb, dec.data());
        else svm::decision_values(m, X.data(), nb, dec.data());
        for (std::size_t r = 0; r < nb; ++r) p[r0 + r] = svm::positive_probability(m, dec[r]);
      }
    });
    return bad;
  }
};

}  // namespace

CTX3D_PLUGIN("svm_predict", "1.0", Predict)
