// What every classifier's prediction stage does around its own model (svm.predict,
// gbt.predict): the checks of the samples against the model (feature layout, the
// preprocessing the training samples were made with, candidate indices) and the step from
// per-sample probabilities to per-candidate ones ("from sample base to point base", thesis
// 3.4.1). Header-only, standard library and the artifact types only: the classifier
// plugins include it and must not link PCL's libraries.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "../resample/provenance.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/stage.hpp"

namespace ctx3d::classifier {

// The layout check at prediction: a clear message when the samples' feature blocks are not
// the ones the model was trained on.
inline void check_layout(const std::vector<FeatureBlock>& blocks, uint32_t dim, const Samples& s, const std::string& where) {
  auto text = [](const std::vector<FeatureBlock>& bs, uint32_t d) {
    std::string t;
    for (auto& b : bs) t += (t.empty() ? "" : ", ") + b.name + "(" + std::to_string(b.width) + ")";
    return t + " = " + std::to_string(d);
  };
  bool same = s.dim == dim && s.blocks.size() == blocks.size();
  for (std::size_t k = 0; same && k < blocks.size(); ++k)
    same = s.blocks[k].name == blocks[k].name && s.blocks[k].offset == blocks[k].offset && s.blocks[k].width == blocks[k].width;
  if (!same)
    throw Error(where + ": the model was trained on features [" + text(blocks, dim) + "] but the samples have [" +
                text(s.blocks, s.dim) + "]");
}

// The model records the preprocessing of its training samples (meta pre.*, written by the
// training stage); samples made otherwise (another object size, spacing, normal radius,
// blocks, ...) are refused with one error naming every differing value. A model or samples
// without the record (older files) only warn. spacing_measured is compared as a ratio (a
// warning): 3x, since one sensor's scans already spread (synthetic rooms: 4 to 14 mm median
// nearest-neighbour distance; mOSD Kinect scans 1.4 mm).
inline void check_preprocessing(Context& ctx, const Model& model, const Samples& s, const std::string& id) {
  constexpr double kDensityRatio = 3;
  const auto pre = provenance::from_meta(model.meta);
  if (pre.empty()) {
    ctx.warn("the model records no preprocessing (a model from before ctx3d recorded it): cannot check that scene '" + id +
             "' was preprocessed as its training scenes were (spacing, normal_radius, object_size)");
    return;
  }
  if (s.provenance.empty()) {
    ctx.warn("the samples of scene '" + id + "' record no preprocessing: cannot check them against the model's");
    return;
  }
  std::string missing;
  const std::string diff = provenance::mismatch(pre, s.provenance, &missing);
  if (!diff.empty())
    throw Error(diff + ". Preprocess the scenes as the training scenes were (the graph variables of the same names), or retrain");
  if (!missing.empty())
    ctx.warn("scene '" + id + "': recorded by only one of the model and the samples, so not compared: " + missing);
  auto a = pre.find("spacing_measured");
  auto b = s.provenance.find("spacing_measured");
  if (a != pre.end() && b != s.provenance.end()) {
    bool ok_a = false, ok_b = false;
    double va = provenance::to_number(a->second, ok_a), vb = provenance::to_number(b->second, ok_b);
    if (ok_a && ok_b && va > 0 && vb > 0 && std::max(va, vb) > kDensityRatio * std::min(va, vb))
      ctx.warn("scene '" + id + "' has a point spacing of " + b->second + " m, the model's training scenes " + a->second +
               " m (median nearest-neighbour distances): features of scans this different in density are not "
               "comparable; resample both to one spacing (scene.resample, graph variable spacing)");
  }
}

// Every sample must name one of the scene's candidates.
inline void check_candidates(const Samples& s, const Candidates& cand, const std::string& id) {
  for (auto c : s.candidate)
    if (c >= cand.points.size())
      throw Error("scene '" + id + "': a sample names candidate " + std::to_string(c) + " of " + std::to_string(cand.points.size()) +
                  " (samples of another scene?)");
}

// The ports and the common parameters of a prediction stage (svm.predict, gbt.predict):
// the same wiring whatever the classifier, so a graph swaps one for the other by name.
constexpr In<Model> kModel{"model"};
constexpr In<Samples> kSamples{"samples"};
constexpr In<Candidates> kCandidates{"candidates"};
constexpr Out<Probabilities> kProbabilities{"probabilities"};
constexpr In<Scene> kNames{"names"};
constexpr Par<std::string> kAggregate{"aggregate"};
constexpr Par<std::string> kObjectClass{"object_class"};
inline StageSpec predict_spec(const std::string& name, const std::string& doc, const std::string& model_doc) {
  return StageSpec(name, doc)
      .input(kModel, model_doc)
      .input(kSamples, "the scene's samples")
      .input(kCandidates, "the scene's candidates (their labels are carried along for evaluation)")
      .output(kProbabilities, "one probability per candidate (0 where no sample reached it)")
      .optional_input(kNames, "optional: the scene, for the object class name in the output")
      .param(Param::Enum(kAggregate, "max", {"max", "mean"}).describe("samples to candidate: maximum or mean"))
      .param(Param::String(kObjectClass, "").describe("name recorded with the probabilities"));
}

// Platt's probabilities are calibrated to the training set's class balance (samples.balance:
// 1 positive in 3), while in a scan positives are a fraction of a percent of the samples,
// so most probabilities saturate. prior=corrected moves each sample's probability to the
// scans' prior recorded at balancing (Bayes with the odds ratio r = odds(prior.samples) /
// odds(prior.training_set): p' = r p / (r p + 1 - p)). The ranking is unchanged (the map is
// monotone and the same for every sample, so it commutes with the maximum over samples).
constexpr Par<std::string> kPrior{"prior"};
inline ParamSpec prior_param() {
  return Param::Enum(kPrior, "training", {"training", "corrected"})
      .describe("training: probabilities at the balanced training set's prior; corrected: at the training scans' own "
                "prior (same ranking, calibrated for rare positives)");
}
inline void correct_prior(Context& ctx, const Model& model, std::vector<double>& p) {
  if (ctx.get(kPrior) != "corrected") return;
  auto a = model.meta.find("pre.prior.samples"), b = model.meta.find("pre.prior.training_set");
  if (a == model.meta.end() || b == model.meta.end())
    throw Error("prior=corrected needs the class priors the training set was balanced from (meta pre.prior.samples, "
                "pre.prior.training_set); this model does not record them (trained before samples.balance recorded "
                "them): retrain it, or use prior=training");
  bool ok_a = false, ok_b = false;
  const double pa = provenance::to_number(a->second, ok_a), pb = provenance::to_number(b->second, ok_b);
  if (!ok_a || !ok_b || !(pa > 0 && pa < 1) || !(pb > 0 && pb < 1))
    throw Error("the model's recorded priors are not probabilities: " + a->second + ", " + b->second);
  const double r = (pa / (1 - pa)) / (pb / (1 - pb));
  // Mined negatives (samples.hard_negatives) are not a random draw: Platt's curve is already
  // lowered where they lie, and the odds correction lowers it again.
  auto h = model.meta.find("pre.prior.hard_negatives");
  if (h != model.meta.end() && h->second != "0")
    ctx.warn("prior=corrected on a model trained with " + h->second + " mined hard negatives: the correction assumes "
             "random negatives, so its probabilities are too low where the mined ones lie (the ranking is unchanged)");
  for (double& v : p) v = r * v / (r * v + 1 - v);
  ctx.metric("prior_odds_ratio", r);
}

// Samples to candidates: per candidate the maximum (or, mean = true, the mean) of the
// probabilities p (one per sample) of the samples that have it as OPoint; candidates no
// sample reached get 0 and reached = 0. Reports the metrics samples and
// candidates_without_samples.
inline std::shared_ptr<Probabilities> to_candidates(Context& ctx, const Samples& s, const Candidates& cand,
                                                    const std::vector<double>& p, const std::string& id, bool mean,
                                                    const std::string& object_class) {
  const std::size_t n = s.candidate.size();  // (rows(): the features, which a chunked reader does not keep)
  if (p.size() != n) throw Error("scene '" + id + "': " + std::to_string(p.size()) + " probabilities for " + std::to_string(n) + " samples");
  auto out = std::make_shared<Probabilities>();
  out->scene_id = cand.scene_id.empty() ? id : cand.scene_id;
  out->object_class = object_class;
  out->p.assign(cand.points.size(), 0.f);
  out->label = cand.label;
  std::vector<uint32_t> hits(cand.points.size(), 0);
  for (std::size_t r = 0; r < n; ++r) {
    auto c = s.candidate[r];
    float v = static_cast<float>(p[r]);
    out->p[c] = mean ? out->p[c] + v : std::max(out->p[c], v);
    ++hits[c];
  }
  std::size_t unseen = 0;
  for (std::size_t c = 0; c < hits.size(); ++c) {
    if (mean && hits[c]) out->p[c] /= static_cast<float>(hits[c]);
    unseen += hits[c] == 0;
  }
  out->reached.resize(hits.size());
  for (std::size_t c = 0; c < hits.size(); ++c) out->reached[c] = hits[c] > 0;
  ctx.metric("samples", static_cast<double>(n));
  ctx.metric("candidates_without_samples", static_cast<double>(unseen));
  return out;
}

// A prediction stage's samples, whole or chunk after chunk (ctx3d run --chunks), fed to
// score(rows, n) in blocks of `block` rows counted from the scene's first row, so both ways
// give the same bits (a block's product may round differently than the same rows split
// otherwise): a chunk's rows wait here until their block is complete. check(s, id, first)
// runs on every part before it is scored (first: the scene's first part); candidate
// indices are checked here. Of a part only its rows' candidates are kept, in `kept`, for
// to_candidates, not its features. Returns the scene id.
template <class Check, class Score>
std::string take_samples(Context& ctx, const Candidates& cand, std::size_t dim, std::size_t block, Samples& kept,
                         Check&& check, Score&& score) {
  std::string id;
  std::vector<float> pending;
  auto take = [&](const Samples& s, bool chunk) {
    const bool first = id.empty();
    if (first) id = s.scene_ids.empty() ? ctx.key() : s.scene_ids[0];
    check(s, id, first);
    check_candidates(s, cand, id);
    kept.candidate.insert(kept.candidate.end(), s.candidate.begin(), s.candidate.end());
    if (!chunk) return score(s.x.data(), s.rows());
    pending.insert(pending.end(), s.x.data(), s.x.data() + s.rows() * dim);
    const std::size_t full = pending.size() / dim / block * block;
    if (full == 0) return;
    score(pending.data(), full);
    pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(full * dim));
  };
  if (ctx.chunked(kSamples)) {
    while (auto c = ctx.next_chunk(kSamples)) take(*c, true);
    if (!pending.empty()) score(pending.data(), pending.size() / dim);
  } else {
    take(*ctx.in(kSamples), false);
  }
  if (id.empty()) throw Error("input 'samples' came as no chunk at all");
  return id;
}

}  // namespace ctx3d::classifier
