// samples.balance — the training set (thesis 3.3): every positive sample plus k times as
// many negatives drawn at random (seeded), over the samples of many scenes; or a fixed
// positive share (the thesis's first trash-bin runs used 10% positive, 90% negative).
#include <algorithm>
#include <random>

#include "../resample/provenance.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Balance : public Stage {
 public:
  static constexpr Gather<Samples> kSamplesIn{"samples"};
  static constexpr Out<Samples> kSamplesOut{"samples"};
  static constexpr Par<std::string> kMode{"mode"};
  static constexpr Par<double> kK{"k"};
  static constexpr Par<double> kPositiveShare{"positive_share"};
  static constexpr Par<int> kMaxSamples{"max_samples"};
  static constexpr Par<double> kExtractionNegativeShare{"extraction_negative_share"};

  static StageSpec spec() {
    return StageSpec("samples.balance",
                     "All positives plus k x as many random negatives (or a given positive share), from every scene.").uses_seed()
        .gather_input(kSamplesIn, "labelled samples of the training scenes")
        .output(kSamplesOut,
                "the training set, scene provenance kept; the preprocessing record (Samples::provenance) of every "
                "scene, which must agree (differing values are an error naming them)")
        .param(Param::Enum(kMode, "ratio", {"ratio", "share"}).describe("ratio: k negatives per positive; share: positive share"))
        .param(Param::Float(kK, 2).range(0, 1e6).describe("negatives per positive (mode=ratio)"))
        .param(Param::Float(kPositiveShare, 0.1).range(0.0001, 1).describe("share of positives in the set (mode=share)"))
        .param(Param::Int(kMaxSamples, 0).range(0, 2000000000).describe("cap on the set size, keeping the balance (0: none)"))
        .param(Param::Float(kExtractionNegativeShare, 1).range(1e-9, 1)
                   .describe("the negative_share the feature stage kept negatives with, so the class prior before "
                             "extraction and balancing can be recorded (prior.samples) for prior-corrected prediction"))
        .gathered_one_by_one(kSamplesIn)
        .with_version("3");  // 3: records the priors (provenance prior.samples, prior.training_set)
  }

  void run(Context& ctx) override {
    // Two passes, one scene at a time (the kernel may keep the scenes on disk meanwhile):
    // the labels decide which rows are drawn, then the drawn rows are copied. So the set
    // never needs every scene's samples in memory at once.
    std::vector<std::pair<std::size_t, std::size_t>> pos, neg;  // (item, row)
    std::vector<std::string> keys, scene_ids;
    std::vector<provenance::Map> provs;
    uint32_t dim = 0;
    std::vector<FeatureBlock> blocks;
    ctx.each(kSamplesIn, [&](const std::string& key, const Samples& s) {
      const std::size_t i = keys.size();
      if (i == 0) dim = s.dim, blocks = s.blocks;
      if (s.dim != dim) throw Error("scene '" + key + "' has another feature layout");
      for (std::size_t r = 0; r < s.rows(); ++r) {
        if (s.y[r] > 0) pos.emplace_back(i, r);
        else if (s.y[r] < 0) neg.emplace_back(i, r);
      }
      keys.push_back(key);
      scene_ids.push_back(s.scene_ids.empty() ? key : s.scene_ids[0]);
      provs.push_back(s.provenance);
    });
    const std::size_t scenes = keys.size();
    if (scenes == 0) throw Error("no samples are connected");
    // One preprocessing for all scenes (spacing, normal radius, object size, blocks, ...).
    std::vector<std::pair<std::string, const provenance::Map*>> records;
    for (std::size_t i = 0; i < scenes; ++i) records.emplace_back(keys[i], &provs[i]);
    std::size_t unrecorded = 0;
    auto merged = provenance::merge(records, &unrecorded);
    if (unrecorded && unrecorded < scenes)
      ctx.warn(std::to_string(unrecorded) + " of " + std::to_string(scenes) +
               " scenes' samples record no preprocessing; the model records that of the others");
    if (pos.empty()) throw Error("no positive samples in " + std::to_string(scenes) + " scenes: is object_class right?");
    if (neg.empty()) throw Error("no negative samples in " + std::to_string(scenes) + " scenes");
    std::size_t want_neg;
    if (ctx.get(kMode) == "ratio") {
      want_neg = static_cast<std::size_t>(std::llround(ctx.get(kK) * static_cast<double>(pos.size())));
    } else {
      double share = ctx.get(kPositiveShare);
      want_neg = static_cast<std::size_t>(std::llround(static_cast<double>(pos.size()) * (1 - share) / share));
    }
    // The positive share of samples as the scenes hold them (negatives were kept with
    // probability extraction_negative_share), and below that of the balanced set: a
    // prediction stage with prior=corrected moves Platt's probabilities from the second
    // to the first.
    const double all_neg = static_cast<double>(neg.size()) / ctx.get(kExtractionNegativeShare);
    const double prior_samples = static_cast<double>(pos.size()) / (static_cast<double>(pos.size()) + all_neg);
    std::mt19937_64 rng(ctx.seed());
    std::size_t cap = static_cast<std::size_t>(ctx.get(kMaxSamples));
    if (cap && pos.size() + std::min(want_neg, neg.size()) > cap) {
      double f = static_cast<double>(cap) / static_cast<double>(pos.size() + std::min(want_neg, neg.size()));
      std::shuffle(pos.begin(), pos.end(), rng);
      pos.resize(std::max<std::size_t>(1, static_cast<std::size_t>(static_cast<double>(pos.size()) * f)));
      want_neg = static_cast<std::size_t>(static_cast<double>(want_neg) * f);
    }
    if (want_neg > neg.size()) {
      ctx.warn("only " + std::to_string(neg.size()) + " negatives for the " + std::to_string(want_neg) + " asked; all are used");
      want_neg = neg.size();
    }
    // A partial Fisher-Yates: the first want_neg entries are a uniform random subset.
    for (std::size_t k = 0; k < want_neg; ++k) {
      std::uniform_int_distribution<std::size_t> u(k, neg.size() - 1);
      std::swap(neg[k], neg[u(rng)]);
    }
    neg.resize(want_neg);
    std::vector<std::pair<std::size_t, std::size_t>> all = pos;
    all.insert(all.end(), neg.begin(), neg.end());
    std::sort(all.begin(), all.end());  // keep scene and row order
    auto out = std::make_shared<Samples>();
    out->dim = dim;
    out->blocks = blocks;
    out->provenance = std::move(merged);
    out->scene_ids = scene_ids;
    out->x.resize(all.size() * out->dim);
    out->y.reserve(all.size()), out->scene.reserve(all.size());
    out->qpoint.reserve(all.size()), out->candidate.reserve(all.size());
    std::size_t k = 0, i = 0;  // all is sorted by (item, row): each scene's drawn rows in one go
    ctx.each(kSamplesIn, [&](const std::string& key, const Samples& s) {
      if (i >= scenes || key != keys[i]) throw Error("the scenes came in another order the second time (at '" + key + "')");
      for (; k < all.size() && all[k].first == i; ++k) {
        std::size_t r = all[k].second;
        std::copy(s.row(r), s.row(r) + s.dim, out->x.data() + k * out->dim);
        out->y.push_back(s.y[r]);
        out->scene.push_back(static_cast<uint32_t>(i));
        out->qpoint.push_back(s.qpoint[r]);
        out->candidate.push_back(s.candidate[r]);
      }
      ++i;
    });
    if (i != scenes || k != all.size()) throw Error("the scenes came as " + std::to_string(i) + ", not " + std::to_string(scenes) + ", the second time");
    out->provenance["prior.samples"] = provenance::num(prior_samples);
    out->provenance["prior.training_set"] = provenance::num(static_cast<double>(pos.size()) / static_cast<double>(all.size()));
    ctx.metric("prior_samples", prior_samples);
    ctx.metric("positives", static_cast<double>(pos.size()));
    ctx.metric("negatives", static_cast<double>(neg.size()));
    ctx.metric("samples", static_cast<double>(all.size()));
    ctx.out(kSamplesOut, out);
  }
};

}  // namespace

CTX3D_PLUGIN("balance", "1.0", Balance)
