// samples.hard_negatives — a second training round on the mistakes of the first (hard
// negative mining). A balanced set draws its negatives at random, so almost all are walls
// and open floor and the model rarely sees the furniture it is later confused with: a
// toilet model then fires on every low box by a wall, in rooms with no toilet. This stage
// scores every negative of the training scenes with the first model and adds the k x
// positives highest-scoring ones that are not in the set yet; svm.train on the result is
// the second round. Mining changes the negatives' distribution, so a prior correction
// (svm.predict prior=corrected) afterwards is only approximate: the stage records the new
// positive share as prior.training_set and the number mined as prior.hard_negatives.
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <tuple>

#include "../common/classifier.hpp"
#include "../common/parallel.hpp"
#include "../common/svm_model.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class HardNegatives : public Stage {
 public:
  static constexpr In<Model> kModel{"model"};
  static constexpr Gather<Samples> kScenes{"samples"};
  static constexpr In<Samples> kSet{"training_set"};
  static constexpr Out<Samples> kOut{"samples"};
  static constexpr Par<double> kK{"k"};
  static constexpr Par<double> kPerScene{"max_scene_share"};

  static StageSpec spec() {
    return StageSpec("samples.hard_negatives",
                     "The training set plus the negatives a first model scores highest (hard negative mining).")
        .input(kModel, "the first round's model (svm.train on training_set)")
        .gather_input(kScenes, "the training scenes' labelled samples, all of them (the features stage's output)")
        .input(kSet, "the first round's training set (samples.balance)")
        .output(kOut, "training_set's rows, then the mined negatives in scene and row order")
        .param(Param::Float(kK, 1).range(0, 1000).describe("hard negatives added per positive of training_set"))
        .param(Param::Float(kPerScene, 0.25).range(0, 1)
                   .describe("cap on what one scene may give, as a share of the negatives asked for (0: none), so one "
                             "odd room does not make the whole second round"))
        .gathered_one_by_one(kScenes)
        .with_version("1");
  }

  void run(Context& ctx) override {
    auto model = ctx.in(kModel);
    auto set = ctx.in(kSet);
    if (model->format != svm::kFormat)
      throw Error("model format '" + model->format + "' is not '" + svm::kFormat + "': mining needs an svm.train model");
    const auto m = svm::ModelData::deserialize(model->payload);
    m.check_layout(*set, "input 'training_set'");
    std::size_t positives = 0;
    for (auto y : set->y) positives += y > 0;
    if (positives == 0) throw Error("input 'training_set' holds no positive samples");
    const auto want = static_cast<std::size_t>(std::llround(ctx.get(kK) * static_cast<double>(positives)));
    const double share = ctx.get(kPerScene);
    // Rows already in the set, by (scene id, query point, candidate).
    using Key = std::tuple<std::string, uint32_t, uint32_t>;
    std::set<Key> in_set;
    for (std::size_t r = 0; r < set->rows(); ++r)
      in_set.emplace(set->scene_ids.at(set->scene[r]), set->qpoint[r], set->candidate[r]);
    const svm::FastPredictor fast(m);
    const double sign = m.label0 == 1 ? 1.0 : -1.0;  // decision values are for LIBSVM's first label

    // Pass 1: score every negative not in the set; keep each scene's best (capped), then
    // the best of all. (score, scene item, row)
    std::vector<std::tuple<double, std::size_t, std::size_t>> pool;
    std::vector<std::string> keys;
    std::size_t scored = 0, skipped_nonfinite = 0, set_rows_found = 0;
    const std::size_t per_scene_cap =
        share > 0 ? std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(share * static_cast<double>(want)))) : want;
    ctx.each(kScenes, [&](const std::string& key, const Samples& s) {
      const std::size_t item = keys.size();
      keys.push_back(key);
      m.check_layout(s, "scene '" + key + "'");
      const std::string sid = s.scene_ids.empty() ? key : s.scene_ids[0];
      std::vector<std::size_t> rows;
      for (std::size_t r = 0; r < s.rows(); ++r) {
        const bool in = in_set.count(Key{sid, s.qpoint[r], s.candidate[r]}) > 0;
        set_rows_found += in;
        if (s.y[r] < 0 && !in) rows.push_back(r);
      }
      std::vector<double> score(rows.size(), -HUGE_VAL);
      std::vector<uint8_t> finite(rows.size(), 1);
      constexpr std::size_t kBlock = 1024;
      parallel_for(ctx, (rows.size() + kBlock - 1) / kBlock, [&](std::size_t b) {
        const std::size_t r0 = b * kBlock, nb = std::min(kBlock, rows.size() - r0);
        thread_local std::vector<double> X, dec;
        thread_local std::vector<float> Xf;
        X.resize(nb * m.dim), Xf.resize(nb * m.dim), dec.resize(nb);
        for (std::size_t i = 0; i < nb; ++i) {
          const float* x = s.row(rows[r0 + i]);
          for (uint32_t k = 0; k < m.dim; ++k) finite[r0 + i] &= std::isfinite(x[k]) ? 1 : 0;
          m.scaling.apply(x, X.data() + i * m.dim, m.dim);
        }
        for (std::size_t k = 0; k < nb * m.dim; ++k) Xf[k] = std::isfinite(X[k]) ? static_cast<float>(X[k]) : 0.f;
        fast.decision_values(Xf.data(), nb, dec.data());
        for (std::size_t i = 0; i < nb; ++i)
          if (finite[r0 + i]) score[r0 + i] = sign * dec[i];
      });
      std::vector<std::size_t> order;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        if (finite[i]) order.push_back(i);
        else ++skipped_nonfinite;
      }
      scored += order.size();
      const std::size_t keep = std::min(per_scene_cap, order.size());
      std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(keep), order.end(),
                        [&](std::size_t a, std::size_t b) { return score[a] > score[b]; });
      for (std::size_t i = 0; i < keep; ++i) pool.emplace_back(score[order[i]], item, rows[order[i]]);
    });
    if (keys.empty()) throw Error("no samples are connected to input 'samples'");
    // Otherwise the set's own rows would be mined again as new ones.
    if (set_rows_found < set->rows())
      throw Error("only " + std::to_string(set_rows_found) + " of training_set's " + std::to_string(set->rows()) +
                  " rows are among the scenes' samples (by scene id, query point, candidate): draw training_set from "
                  "input 'samples'");
    if (skipped_nonfinite)
      ctx.warn(std::to_string(skipped_nonfinite) + " negatives have NaN or infinite features and were not mined");
    std::sort(pool.begin(), pool.end(), [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
    if (pool.size() < want)
      ctx.warn("only " + std::to_string(pool.size()) + " negatives could be mined for the " + std::to_string(want) +
               " asked (max_scene_share or the scenes' negatives limit them)");
    pool.resize(std::min(pool.size(), want));
    std::sort(pool.begin(), pool.end(), [](const auto& a, const auto& b) {
      return std::tie(std::get<1>(a), std::get<2>(a)) < std::tie(std::get<1>(b), std::get<2>(b));
    });

    // Pass 2: copy the set, then the mined rows scene by scene.
    auto out = std::make_shared<Samples>(*set);
    std::map<std::string, uint32_t> scene_index;
    for (uint32_t i = 0; i < out->scene_ids.size(); ++i) scene_index.emplace(out->scene_ids[i], i);
    const std::size_t base = out->rows();
    out->x.resize((base + pool.size()) * out->dim);
    std::size_t k = 0, item = 0;
    double mined_p = 0;
    ctx.each(kScenes, [&](const std::string& key, const Samples& s) {
      if (item >= keys.size() || key != keys[item]) throw Error("the scenes came in another order the second time (at '" + key + "')");
      const std::string sid = s.scene_ids.empty() ? key : s.scene_ids[0];
      auto [it, added] = scene_index.emplace(sid, static_cast<uint32_t>(out->scene_ids.size()));
      if (added) out->scene_ids.push_back(sid);
      for (; k < pool.size() && std::get<1>(pool[k]) == item; ++k) {
        const std::size_t r = std::get<2>(pool[k]);
        std::copy(s.row(r), s.row(r) + s.dim, out->x.data() + (base + k) * out->dim);
        out->y.push_back(s.y[r]);
        out->scene.push_back(it->second);
        out->qpoint.push_back(s.qpoint[r]);
        out->candidate.push_back(s.candidate[r]);
        if (m.has_probability) mined_p += svm::positive_probability(m, sign * std::get<0>(pool[k]));
      }
      ++item;
    });
    if (k != pool.size() || item != keys.size()) throw Error("the scenes came as " + std::to_string(item) + ", not " + std::to_string(keys.size()) + ", the second time");
    const double n = static_cast<double>(out->rows());
    out->provenance["prior.training_set"] = provenance::num(static_cast<double>(positives) / n);
    out->provenance["prior.hard_negatives"] = std::to_string(pool.size());
    ctx.metric("negatives_scored", static_cast<double>(scored));
    ctx.metric("mined", static_cast<double>(pool.size()));
    ctx.metric("mined_mean_p", pool.empty() ? 0.0 : mined_p / static_cast<double>(pool.size()));
    ctx.metric("samples", n);
    ctx.out(kOut, out);
  }
};

}  // namespace

CTX3D_PLUGIN("hard_negatives", "1.0", HardNegatives)
