// gbt.train and gbt.predict — gradient-boosted trees (XGBoost, binary logistic objective) as
// a second classifier family beside the SVM (issue #15). The same ports as svm.train and
// svm.predict, the same model conventions (a self-contained ctx3d::Model whose meta records
// the preprocessing of the training samples, pre.*), the same checks at prediction and the
// same step from per-sample to per-candidate probabilities (plugins/common/classifier.hpp),
// so a graph swaps the classifier by naming the other stages (graphs/parts/classifier_*.xml).
//
// Trees need no feature scaling (splits are thresholds), so the model is XGBoost's own
// model bytes and nothing else; the feature layout travels in the meta.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <sstream>

#include "../common/classifier.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/plugin.hpp"
#include "xgb.hpp"

using namespace ctx3d;

namespace {

// The feature layout as meta text, "name:offset:width,..." in column order, and back.
std::string layout_text(const std::vector<FeatureBlock>& blocks) {
  std::string t;
  for (auto& b : blocks) t += (t.empty() ? "" : ",") + b.name + ":" + std::to_string(b.offset) + ":" + std::to_string(b.width);
  return t;
}

std::vector<FeatureBlock> layout_from(const std::string& text) {
  std::vector<FeatureBlock> out;
  std::istringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    auto b = item.rfind(':');
    auto a = b == std::string::npos || b == 0 ? std::string::npos : item.rfind(':', b - 1);
    if (a == std::string::npos) throw Error("the model's meta 'blocks' is malformed: '" + text + "'");
    FeatureBlock fb;
    fb.name = item.substr(0, a);
    fb.offset = static_cast<uint32_t>(std::stoul(item.substr(a + 1, b - a - 1)));
    fb.width = static_cast<uint32_t>(std::stoul(item.substr(b + 1)));
    out.push_back(fb);
  }
  return out;
}

// Both stages' XGBoost threads.
constexpr Par<int> kThreads{"threads"};
int threads_of(Context& ctx) {
  int t = ctx.get(kThreads);
  return t > 0 ? t : ctx.threads();
}

class Train : public Stage {
 public:
  static constexpr Gather<Samples> kSamples{"samples"};
  static constexpr Out<Model> kModel{"model"};
  static constexpr Par<int> kRounds{"rounds"};
  static constexpr Par<int> kMaxDepth{"max_depth"};
  static constexpr Par<double> kEta{"eta"};
  static constexpr Par<double> kSubsample{"subsample"};
  static constexpr Par<double> kColsample{"colsample"};
  static constexpr Par<double> kMinChildWeight{"min_child_weight"};
  static constexpr Par<double> kWeightPositive{"weight_positive"};
  static constexpr Par<std::string> kTreeMethod{"tree_method"};
  static constexpr Par<int> kSeed{"seed"};

  static StageSpec spec() {
    return StageSpec("gbt.train",
                     "Trains gradient-boosted trees (XGBoost, binary:logistic, so predictions are probabilities) on the "
                     "(balanced) training samples of many scenes.")
        .gather_input(kSamples, "training samples (every item is used)")
        .output(kModel,
                "the self-contained model (format ctx3d-gbt/1): XGBoost's UBJSON model bytes; meta: the feature layout and "
                "the preprocessing its samples were made with (pre.spacing, pre.normal_radius, pre.object_size, ...)")
        .param(Param::Int(kRounds, 200).with_unit("trees").range(1, 100000).describe("boosting rounds (one tree each)"))
        .param(Param::Int(kMaxDepth, 6).with_unit("levels").range(1, 32).describe("maximum depth of a tree"))
        .param(Param::Float(kEta, 0.1).with_unit("1").range(1e-6, 1).describe("learning rate (shrinkage of each tree)"))
        .param(Param::Float(kSubsample, 0.8).with_unit("1").range(0.01, 1).describe("share of the samples each tree sees (seeded)"))
        .param(Param::Float(kColsample, 0.8).with_unit("1").range(0.01, 1).describe("share of the features each tree sees (colsample_bytree, seeded)"))
        .param(Param::Float(kMinChildWeight, 1).with_unit("1").range(0, 1e6).describe("least hessian sum in a leaf"))
        .param(Param::Float(kWeightPositive, 1).with_unit("1").range(1e-6, 1e6).describe("weight of the positive class (scale_pos_weight)"))
        .param(Param::Enum(kTreeMethod, "hist", {"hist", "approx", "exact"}).describe("XGBoost's split finding"))
        .param(Param::Int(kThreads, 0).with_unit("threads").range(0, 1024).describe("XGBoost's threads (0: the cores the kernel gives the stage)"))
        .param(Param::Int(kSeed, 1).with_unit("1").range(0, 2147483647).describe("XGBoost's seed for subsample and colsample (fixed: the same model every run)"));
  }

  void run(Context& ctx) override {
    auto items = ctx.all(kSamples);
    if (items.empty()) throw Error("no training samples are connected");
    const Samples& first = *items[0].second;
    const uint32_t dim = first.dim;
    std::size_t l = 0;
    for (auto& [key, s] : items) {
      bool same = s->dim == dim && s->blocks.size() == first.blocks.size();
      for (std::size_t k = 0; same && k < first.blocks.size(); ++k)
        same = s->blocks[k].name == first.blocks[k].name && s->blocks[k].width == first.blocks[k].width;
      if (!same)
        throw Error("training samples of '" + key + "' have another feature layout than those of '" + items[0].first + "'");
      l += s->rows();
    }
    if (l == 0) throw Error("the training set is empty");
    // The preprocessing the samples were made with goes into the model (meta "pre.<key>"),
    // so gbt.predict can refuse samples made otherwise.
    std::vector<std::pair<std::string, const provenance::Map*>> records;
    for (auto& it : items) records.emplace_back(it.first, &it.second->provenance);
    const auto pre = provenance::merge(records);
    if (pre.empty())
      ctx.warn("the training samples record no preprocessing: gbt.predict cannot check that it is given samples made the same way");
    // One dense matrix (XGBoost copies it into its own DMatrix) and 0/1 labels.
    std::vector<float> X(l * dim);
    std::vector<float> y(l);
    std::size_t row = 0, pos = 0;
    for (auto& [key, s] : items) {
      for (std::size_t r = 0; r < s->rows(); ++r, ++row) {
        const float* x = s->row(r);
        for (uint32_t k = 0; k < dim; ++k)
          if (!std::isfinite(x[k]))
            throw Error("training sample " + std::to_string(r) + " of '" + key + "' has a non-finite feature " + std::to_string(k));
        if (s->y[r] == 0) throw Error("training samples of '" + key + "' are unlabelled");
        std::copy(x, x + dim, X.begin() + static_cast<std::ptrdiff_t>(row * dim));
        y[row] = s->y[r] > 0 ? 1.f : 0.f;
        pos += s->y[r] > 0;
      }
    }
    if (pos == 0 || pos == l)
      throw Error("the training set holds a single class (" + std::to_string(pos) + " positive of " + std::to_string(l) + ")");

    const int threads = threads_of(ctx);
    const int rounds = ctx.get(kRounds);
    gbt::DMatrix train(X.data(), l, dim, threads);
    train.set_labels(y);
    X = {};
    gbt::Booster b(train);
    auto num = [](double v) { return Param::format_number(v); };
    const std::vector<std::pair<std::string, std::string>> params = {
        {"objective", "binary:logistic"},
        {"booster", "gbtree"},
        {"tree_method", ctx.get(kTreeMethod)},
        {"max_depth", std::to_string(ctx.get(kMaxDepth))},
        {"eta", num(ctx.get(kEta))},
        {"subsample", num(ctx.get(kSubsample))},
        {"colsample_bytree", num(ctx.get(kColsample))},
        {"min_child_weight", num(ctx.get(kMinChildWeight))},
        {"scale_pos_weight", num(ctx.get(kWeightPositive))},
        {"seed", std::to_string(ctx.get(kSeed))},
    };
    for (auto& [k, v] : params) b.set(k, v);
    b.set("nthread", std::to_string(threads));  // not part of the model: its trees do not depend on it
    b.set("verbosity", "0");
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < rounds; ++i) {
      b.update(i, train);
      ctx.progress(i + 1, rounds);
    }
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    auto out = std::make_shared<Model>();
    out->format = gbt::kFormat;
    out->payload = b.save_ubj();
    std::string settings;
    for (auto& [k, v] : params) settings += (settings.empty() ? "" : " ") + k + "=" + v;
    out->meta["booster"] = "gbtree";
    out->meta["objective"] = "binary:logistic";
    out->meta["parameters"] = settings;
    out->meta["trees"] = std::to_string(b.rounds());
    out->meta["training_samples"] = std::to_string(l);
    out->meta["positives"] = std::to_string(pos);
    out->meta["dim"] = std::to_string(dim);
    out->meta["blocks"] = layout_text(first.blocks);
    out->meta["xgboost"] = gbt::xgboost_version();
    for (auto& kv : pre) out->meta["pre." + kv.first] = kv.second;
    ctx.metric("training_samples", static_cast<double>(l));
    ctx.metric("positives", static_cast<double>(pos));
    ctx.metric("trees", b.rounds());
    ctx.metric("train_s", secs);
    ctx.log("trained " + std::to_string(rounds) + " trees on " + std::to_string(l) + " samples (" + std::to_string(pos) +
            " positive) in " + std::to_string(secs) + " s, " + std::to_string(threads) + " threads");
    ctx.out(kModel, out);
  }
};

class Predict : public Stage {
 public:
  static StageSpec spec() {
    return classifier::predict_spec("gbt.predict",
                                    "Probability of being the object's context for every sample and every candidate "
                                    "(gradient-boosted trees).",
                                    "a model from gbt.train")
        .param(Param::Int(kThreads, 0).with_unit("threads").range(0, 1024).describe("XGBoost's threads (0: the cores the kernel gives the stage)"))
        .param(classifier::prior_param())
        .chunkable_input(classifier::kSamples);
  }

  static std::string wrong_format(const std::string& format) {
    std::string msg = "model format '" + format + "' is not '" + gbt::kFormat + "'";
    if (format.rfind("ctx3d-svm/", 0) == 0)
      return msg + ": an SVM model (svm.train) is applied with svm.predict (graph variable classifier=svm), not gbt.predict";
    return msg + " (not made by gbt.train?)";
  }

  void run(Context& ctx) override {
    auto model = ctx.in(classifier::kModel);
    auto cand = ctx.in(classifier::kCandidates);
    if (model->format != gbt::kFormat) throw Error(wrong_format(model->format));
    auto meta = [&](const char* key) {
      auto it = model->meta.find(key);
      if (it == model->meta.end()) throw Error(std::string("the model's meta has no '") + key + "' (not made by gbt.train?)");
      return it->second;
    };
    const uint32_t dim = static_cast<uint32_t>(std::stoul(meta("dim")));
    const auto layout = layout_from(meta("blocks"));
    gbt::Booster b;
    bool loaded = false;  // once the first rows are checked, so a bad scene is named first
    // Only the candidates of the samples are kept (classifier::take_samples), and rows are
    // predicted in blocks of kBlock from the scene's first row, chunked (--chunks) or not.
    // Blocks also let a long scene report progress and be cancelled; XGBoost spreads each
    // block over the threads.
    Samples kept;
    std::vector<float> pf;
    std::size_t bad = 0, total = 0;
    auto score = [&](const float* x, std::size_t n) {
      for (std::size_t k = 0; k < n * dim; ++k) bad += !std::isfinite(x[k]);
      if (bad) return;  // refused below, naming the scene
      if (!loaded) {
        b.load(model->payload);
        if (b.features() != dim)
          throw Error("the model's trees take " + std::to_string(b.features()) + " features, its meta says " + std::to_string(dim));
        b.set("nthread", std::to_string(threads_of(ctx)));
        loaded = true;
      }
      const std::size_t r_first = pf.size();
      pf.resize(r_first + n);
      for (std::size_t r0 = 0; r0 < n; r0 += kBlock) {
        const std::size_t nb = std::min(kBlock, n - r0);
        b.predict_dense(x + r0 * dim, nb, dim, pf.data() + r_first + r0);
        ctx.progress(static_cast<double>(r_first + r0 + nb), static_cast<double>(std::max(total, r_first + r0 + nb)));
      }
    };
    auto check = [&](const Samples& s, const std::string& id, bool first) {
      if (first) classifier::check_preprocessing(ctx, *model, s, id);
      classifier::check_layout(layout, dim, s, "scene '" + id + "'");  // every chunk
      total += s.rows();
    };
    const std::string id = classifier::take_samples(ctx, *cand, dim, kBlock, kept, check, score);
    if (bad) throw Error("scene '" + id + "': " + std::to_string(bad) + " sample features are NaN or infinite");
    std::vector<double> p(pf.begin(), pf.end());
    classifier::correct_prior(ctx, *model, p);
    auto out = classifier::to_candidates(ctx, kept, *cand, p, id, ctx.get(classifier::kAggregate) == "mean",
                                         ctx.get(classifier::kObjectClass));
    ctx.out(classifier::kProbabilities, out);
  }

 private:
  static constexpr std::size_t kBlock = 16384;
};

}  // namespace

CTX3D_PLUGIN("gbt", "1.0", Train, Predict)
