// evaluate.context — the thesis's E curve (eq. 3.3): rank a scene's candidates by
// probability; E(f) = |top f ∩ Lp| / |Lp|. A context claim is checkable only beside the
// competitors that need no context, so every metric is computed in the same run for the
// model and for each competitor (competitors.hpp: proximity, height, height_wall,
// height_support, geometry, support_band, geometry_bins), with bootstrap intervals over scenes and PAIRED differences model − competitor
// (the same resampled scenes for both, so the interval is of the difference itself).
//
// Only candidates some sample reached are ranked (a cell no QPoint's search radius covers
// has no prediction); the unreached are counted separately. Metrics are pooled over scenes
// (every candidate of every scene in one ranking) and, as the thesis ranks per cloud, also
// the mean of the per-scene values. With the scenes connected, objects are instances
// (instances.hpp: connected points of the class, removed ones included) and the robot's
// question is asked: greedy non-maximum suppression of each ranking gives proposals
// (proposals.hpp); success@k is the share of instances with a proposal within the object
// size among the first k, with Wilson intervals; every instance counts, also those no
// candidate reaches. The model's probabilities get a Brier score and a reliability table.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "../common/instances.hpp"
#include "../common/proposals.hpp"
#include "../common/sizes.hpp"
#include "competitors.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
#include "ranking.hpp"

using namespace ctx3d;
using namespace ctx3d::eval;
using json = nlohmann::json;

namespace {

std::string pct(double f) {
  std::ostringstream s;
  s << "E(" << static_cast<int>(std::lround(f * 100)) << "%)";
  return s.str();
}
std::string fmt(double v, int digits = 3) {
  if (!std::isfinite(v)) return "";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

const std::vector<std::string> kRankings = {"model",        "proximity",     "height",
                                            "height_wall",  "height_support", "geometry",
                                            "support_band", "geometry_bins",  "geometry_bins_extent",
                                            "model_plus_bins"};
// model_plus_bins is not a competitor: the model's log-odds plus those of the strongest binned
// competitor (geometry_bins_extent where it is fitted, else geometry_bins). Ranked beside the
// others it asks whether the model's scores hold anything the best geometry lacks; its
// paired difference is taken against the strongest competitor (1 .. kCombined - 1).
constexpr std::size_t kCombined = 9;
const std::vector<int> kSuccessAt = {1, 3, 5, 10};
// Bootstrapped per ranking, and as paired differences model − competitor.
const std::vector<std::string> kBoot = {"E(5%)", "E(10%)", "AUROC", "AP", "scene_mean.E(5%)", "success@5", "object_hit_rate"};

struct SceneEval {
  std::string id;
  std::vector<uint32_t> cand;               // reached candidates (indices into the scene's candidates)
  std::vector<uint8_t> pos;                 // their labels
  std::vector<std::vector<float>> score;    // per ranking, per reached candidate
  double positives = 0, unreached = 0, unreached_positives = 0;
  std::vector<double> E5;                   // per ranking: this scene's E(5%) (NaN without positives)
  // Instances (with the scenes connected).
  std::size_t instances = 0, instances_unreached = 0;
  std::vector<std::vector<int>> found_rank; // per ranking, per instance: 1-based proposal rank, 0 = not found
  std::vector<std::vector<uint8_t>> hit;    // per ranking, per instance: a positive in the top hit_fraction
};

class Evaluate : public Stage {
 public:
  static constexpr Gather<Probabilities> kProbabilities{"probabilities"};
  static constexpr Gather<Candidates> kCandidates{"candidates"};
  static constexpr Gather<Candidates> kTrainCandidates{"train_candidates"};
  static constexpr Gather<Scene> kScenes{"scenes"};
  static constexpr Gather<Samples> kGeometry{"geometry"};
  static constexpr Gather<Samples> kTrainGeometry{"train_geometry"};
  static constexpr Out<Metrics> kMetrics{"metrics"};
  static constexpr Out<Table> kCurves{"curves"};
  static constexpr Out<Table> kCompetitors{"competitors"};
  static constexpr Out<Table> kReliability{"reliability"};
  static constexpr Par<int> kBootstrap{"bootstrap"};
  static constexpr Par<double> kHeightBin{"height_bin"};
  static constexpr Par<double> kWallBin{"wall_bin"};
  static constexpr Par<double> kSupportBin{"support_bin"};
  static constexpr Par<double> kBandQuantile{"band_quantile"};
  static constexpr Par<double> kL2{"l2"};
  static constexpr Par<std::string> kPrefix{"prefix"};
  static constexpr Par<double> kHitFraction{"hit_fraction"};
  static constexpr Par<int> kMaxProposals{"max_proposals"};
  static constexpr Par<double> kInstanceTolerance{"instance_tolerance"};
  static constexpr Par<int> kCalibrationBins{"calibration_bins"};
  static constexpr Par<double> kProposalSmooth{"proposal_smooth"};
  static constexpr Par<std::string> kProposalSmoothBy{"proposal_smooth_by"};
  static constexpr Par<std::string> kBandSurface{"band_surface"};
  static constexpr Par<bool> kGeometryBelow{"geometry_below"};
  static constexpr Par<int> kBins{"bins"};
  static constexpr Par<double> kBinsSmooth{"bins_smooth"};

  static StageSpec spec() {
    auto s = StageSpec("evaluate.context",
                       "E curve, E(1/5/10/20%), lift, AUROC and AP of the model and of its geometric competitors "
                       "(proximity, height, height_wall, height_support, geometry, support_band, geometry_bins, geometry_bins_extent), pooled and per scene, with bootstrap intervals and "
                       "paired differences over scenes; per-instance hit rate and success@k of proposals; calibration; and model_plus_bins "
                       "(the model's log-odds plus the strongest binned competitor's) against the strongest competitor.")
                 .uses_seed()
                 .with_version("3")  // 2: the geometry_bins_extent ranking; 3: model_plus_bins
                 .gather_input(kProbabilities, "the held-out scenes' candidate probabilities (with labels)")
                 .gather_input(kCandidates, "the same scenes' candidates")
                 .optional_gather_input(kTrainCandidates, "optional: labelled training candidates (height competitor)")
                 .optional_gather_input(kScenes, "optional: the held-out scenes (world frame): instances, success@k")
                 .optional_gather_input(kGeometry, "optional: features.geometry of the held-out candidates")
                 .optional_gather_input(kTrainGeometry, "optional: features.geometry of the labelled training candidates")
                 .output(kMetrics, "pooled metrics of the model and the competitors, paired differences")
                 .output(kCurves, "E curves: f, model, random, and each competitor")
                 .output(kCompetitors, "model vs competitors: E(5%) with intervals, paired differences, success@5")
                 .output(kReliability, "the model's reliability diagram: bins of predicted probability")
                 .param(Param::Int(kBootstrap, 1000).range(0, 100000).describe("bootstrap resamples over scenes for the intervals"))
                 .param(Param::Float(kHeightBin, 0.05).with_unit("m").range(0.001, 10).describe("height bin of the height competitors"))
                 .param(Param::Float(kWallBin, 0.1).with_unit("m").range(0.001, 10).describe("wall-distance bin of height_wall"))
                 .param(Param::Float(kSupportBin, 0.05).with_unit("m").range(0.001, 10)
                            .describe("horizontal-surface-distance bin of height_support"))
                 .param(Param::Float(kBandQuantile, 0.025).range(0, 0.49)
                            .describe("support_band: share of the training positives' heights left out at each end of its band"))
                 .param(Param::Enum(kBandSurface, "horizontal", {"horizontal", "below"})
                            .describe("support_band's 'near a surface' inside its band: horizontal (the nearest horizontal-surface "
                                      "point, any direction) or below (the gap down to the one beneath)"))
                 .param(Param::Bool(kGeometryBelow, false)
                            .describe("the geometry competitor also fits on the 'below' column and its square (features.geometry, version 3)"))
                 .param(Param::Float(kL2, 1e-3).range(0, 1e3).describe("L2 penalty of the geometry competitor's logistic regression"))
                 .param(Param::Int(kBins, 10).range(2, 100)
                            .describe("geometry_bins: quantile bins per column, over all training candidates and again over the positives"))
                 .param(Param::Float(kBinsSmooth, 1e-3).range(0, 1e3)
                            .describe("geometry_bins: penalty on the difference of adjacent bins' log-odds"))
                 .param(Param::String(kPrefix, "").describe("prefix of the written files (metrics.json, e_curve.csv, ...)"))
                 .param(Param::Float(kHitFraction, 0.05).range(0.0001, 1).describe("top fraction of a scene's candidates for the object hit rate"))
                 .param(sizes::object_size_param())
                 .param(Param::Int(kMaxProposals, 100).range(1, 100000).describe("proposals per scene and ranking for success@k"))
                 .param(Param::Float(kInstanceTolerance, 0.05).with_unit("m").range(0.001, 10)
                            .describe("object points closer than this are one instance"))
                 .param(Param::Float(kProposalSmooth, 0).with_unit("m").range(0, 10)
                            .describe("proposals (success@k) of every ranking rank by the mean score within this radius (0: the scores)"))
                 .param(Param::Enum(kProposalSmoothBy, "score", {"score", "rank"})
                            .describe("what proposal_smooth averages: each ranking's scores, or their ranks within the scene "
                                      "(the same for any scale of a ranking's scores)"))
                 .param(Param::Int(kCalibrationBins, 10).range(2, 1000).describe("bins of the reliability diagram"));
    return s;
  }

  void run(Context& ctx) override {
    auto probs = ctx.all(kProbabilities);
    auto cands = ctx.all(kCandidates);
    if (probs.empty()) throw Error("no probabilities to evaluate");
    if (cands.size() != probs.size()) throw Error("probabilities and candidates come from different numbers of scenes");
    // Geometry rows belong to a scene by the scene's own id (gather keys need not be unique
    // when single-scene nodes are listed side by side).
    std::map<std::string, std::shared_ptr<const Samples>> geo_by_id;
    for (auto& kv : ctx.all(kGeometry)) {
      std::string id = kv.second->scene_ids.size() == 1 ? kv.second->scene_ids[0] : kv.first;
      if (!geo_by_id.emplace(id, kv.second).second) throw Error("two geometry inputs for scene '" + id + "'");
    }
    bool have_geo = !geo_by_id.empty();
    const bool band_below = ctx.get(kBandSurface) == "below";
    const bool geometry_below = ctx.get(kGeometryBelow);
    // The descriptors of one candidate that geometry and geometry_bins read, then 'below'
    // and 'extent' when asked.
    auto descriptor_row = [](const float* x, const GeometryColumns& col, bool with_below, bool with_extent = false) {
      std::vector<float> r = {x[col.height], x[col.vertical], x[col.horizontal], x[col.free], x[col.count]};
      if (with_below) r.push_back(x[col.below]);
      if (with_extent) r.push_back(x[col.extent]);
      return r;
    };
    auto need_below = [&](const GeometryColumns& col, const std::string& id) {
      if (col.below >= 0) return;
      if (band_below) throw Error("scene '" + id + "': band_surface=below needs the geometry column 'below' (features.geometry, version 3)");
      if (geometry_below) throw Error("scene '" + id + "': geometry_below needs the geometry column 'below' (features.geometry, version 3)");
    };

    // geometry_bins reads 'below' too when every geometry input has it (features.geometry
    // since version 3): the strongest geometric competitor should see what geometry can.
    // geometry_bins_extent is the same with 'extent' (version 4) when every input has it: a
    // separate ranking, because the column helps on small tops and hurts on the floor, where
    // it is the room's floor area, so a claim must beat both. Every input is checked here,
    // before any fit, for the columns the options need.
    bool bins_below = true, bins_extent = true;
    for (auto* in : {&kGeometry, &kTrainGeometry})
      for (auto& kv : ctx.all(*in)) {
        const std::string id = kv.second->scene_ids.size() == 1 ? kv.second->scene_ids[0] : kv.first;
        const auto col = columns(*kv.second, id);
        need_below(col, id);
        bins_below = bins_below && col.below >= 0;
        bins_extent = bins_extent && col.extent >= 0;
      }
    const std::string bins_columns = std::string("height,vertical,horizontal,free,count") + (bins_below ? ",below" : "");
    const std::size_t bins_width = bins_below ? 6 : 5;

    // ---- fit the competitors on the training candidates only -------------------------
    HeightModel height;
    HeightWallModel height_wall;
    HeightWallModel height_support;  // the same table, over the distance to a horizontal surface
    GeometryModel geometry;
    SupportBandModel support_band;
    BinnedModel geometry_bins, geometry_bins_extent;
    double hbin = ctx.get(kHeightBin);
    {
      std::vector<float> h, wall, support;
      std::vector<uint8_t> pos;
      // One copy of the training rows serves all three: geometry_below needs 'below' in every
      // input (need_below), so geometry's columns are always the first of geometry_bins',
      // and those the first of geometry_bins_extent's.
      std::vector<std::vector<float>> rows;
      auto train_geo = ctx.all(kTrainGeometry);
      for (auto& kv : train_geo) {
        auto col = columns(*kv.second, kv.first);
        need_below(col, kv.first);
        for (std::size_t r = 0; r < kv.second->rows(); ++r) {
          int8_t y = kv.second->y[r];
          if (y == 0) continue;
          const float* x = kv.second->row(r);
          h.push_back(x[col.height]);
          wall.push_back(x[col.vertical]);
          support.push_back(x[col.horizontal]);
          rows.push_back(descriptor_row(x, col, bins_below, bins_extent));
          pos.push_back(y > 0);
        }
      }
      if (train_geo.empty())  // candidates alone: the height competitor from their heights
        for (auto& kv : ctx.all(kTrainCandidates))
          for (std::size_t k = 0; k < kv.second->points.size() && k < kv.second->label.size(); ++k) {
            h.push_back(kv.second->points[k][2]);
            pos.push_back(kv.second->label[k] > 0);
          }
      height.fit(h, pos, hbin);
      if (!height.fitted() && !pos.empty()) ctx.warn("the training candidates hold no positives: no fitted competitor");
      if (!rows.empty() && height.fitted()) {
        height_wall.fit(h, wall, pos, hbin, ctx.get(kWallBin));
        height_support.fit(h, support, pos, hbin, ctx.get(kSupportBin));
        geometry.fit(rows, pos, ctx.get(kL2), geometry_below ? 6 : 5);
        ctx.metric("geometry_fit_iterations", geometry.iterations());
        support_band.fit(h, pos, ctx.get(kBandQuantile));
        geometry_bins.fit(rows, pos, ctx.get(kBins), ctx.get(kBinsSmooth), bins_width);
        ctx.metric("geometry_bins_fit_iterations", geometry_bins.iterations());
        if (bins_extent) {
          geometry_bins_extent.fit(rows, pos, ctx.get(kBins), ctx.get(kBinsSmooth));
          ctx.metric("geometry_bins_extent_fit_iterations", geometry_bins_extent.iterations());
        }
      }
      if (train_geo.empty() && ctx.connected(kTrainCandidates) && have_geo)
        ctx.warn("train_geometry is not connected: height_wall, height_support, geometry, support_band and geometry_bins are not fitted");
    }
    std::vector<bool> present = {true, have_geo, height.fitted(), height_wall.fitted() && have_geo,
                                 height_support.fitted() && have_geo, geometry.fitted() && have_geo,
                                 support_band.fitted() && have_geo, geometry_bins.fitted() && have_geo,
                                 geometry_bins_extent.fitted() && have_geo};
    const std::size_t bins_of = present[8] ? 8 : 7;  // the binned competitor model_plus_bins adds
    present.push_back(present[bins_of]);
    const std::size_t R = kRankings.size();

    // ---- per scene: reached candidates, labels, every ranking's scores -----------------
    std::vector<SceneEval> scenes;
    for (std::size_t s = 0; s < probs.size(); ++s) {
      const auto& p = *probs[s].second;
      const auto& c = *cands[s].second;
      SceneEval d;
      d.id = p.scene_id.empty() ? probs[s].first : p.scene_id;  // the data's own id over the map key
      if (p.p.size() != c.points.size())
        throw Error("scene '" + d.id + "': " + std::to_string(p.p.size()) + " probabilities for " + std::to_string(c.points.size()) +
                    " candidates");
      if (p.label.size() != p.p.size())
        throw Error("scene '" + d.id + "' has no candidate labels: set object_class on its candidates stage");
      if (!p.reached.empty() && p.reached.size() != p.p.size())
        throw Error("scene '" + d.id + "': reached flags for " + std::to_string(p.reached.size()) + " of " + std::to_string(p.p.size()) +
                    " candidates");
      const Samples* g = nullptr;
      GeometryColumns col;
      if (have_geo) {
        auto it = geo_by_id.find(d.id);
        if (it == geo_by_id.end()) throw Error("scene '" + d.id + "' has no geometry (features.geometry) among the inputs");
        g = it->second.get();
        col = columns(*g, d.id);
        need_below(col, d.id);
        if (g->rows() != c.points.size())
          throw Error("scene '" + d.id + "': geometry has " + std::to_string(g->rows()) + " rows for " + std::to_string(c.points.size()) +
                      " candidates");
      }
      d.score.assign(R, {});
      for (std::size_t k = 0; k < p.p.size(); ++k) {
        if (!std::isfinite(p.p[k])) throw Error("scene '" + d.id + "': probability " + std::to_string(k) + " is not finite");
        uint8_t y = p.label[k] > 0;
        if (!p.reached.empty() && !p.reached[k]) {
          d.unreached += 1;
          d.unreached_positives += y;
          continue;
        }
        d.cand.push_back(static_cast<uint32_t>(k));
        d.pos.push_back(y);
        d.positives += y;
        d.score[0].push_back(p.p[k]);
        if (g) {
          const float* x = g->row(k);
          d.score[1].push_back(-x[col.proximity]);
          d.score[2].push_back(static_cast<float>(height(x[col.height])));
          if (present[3]) d.score[3].push_back(static_cast<float>(height_wall(x[col.height], x[col.vertical])));
          if (present[4]) d.score[4].push_back(static_cast<float>(height_support(x[col.height], x[col.horizontal])));
          if (present[5]) d.score[5].push_back(static_cast<float>(geometry(descriptor_row(x, col, geometry_below))));
          if (present[6]) d.score[6].push_back(static_cast<float>(support_band(x[col.height], x[band_below ? col.below : col.horizontal])));
          if (present[7]) d.score[7].push_back(static_cast<float>(geometry_bins.logit(descriptor_row(x, col, bins_below))));
          if (present[8]) d.score[8].push_back(static_cast<float>(geometry_bins_extent.logit(descriptor_row(x, col, bins_below, true))));
          if (present[kCombined]) {
            // Platt probabilities reach 0 and 1 in float: clamp so the log-odds stay finite.
            const double q = std::min(1.0 - 1e-6, std::max(1e-6, static_cast<double>(p.p[k])));
            d.score[kCombined].push_back(static_cast<float>(std::log(q / (1 - q)) + d.score[bins_of].back()));
          }
        } else if (present[2]) {
          d.score[2].push_back(static_cast<float>(height(c.points[k][2])));
        }
      }
      if (d.positives == 0) ctx.warn("scene '" + d.id + "' has no labelled-positive candidates: it has no E curve of its own");
      scenes.push_back(std::move(d));
    }
    const std::size_t S = scenes.size();
    double total_pos = 0;
    for (auto& d : scenes) total_pos += d.positives;
    if (total_pos == 0) {
      double unreached = 0;
      for (auto& d : scenes) unreached += d.unreached_positives;
      throw Error("none of the " + std::to_string(S) + " scenes has a labelled-positive candidate" +
                  (unreached > 0 ? " that a sample reaches (" + fmt(unreached, 0) + " positives are unreached)" : std::string()) +
                  ": nothing to evaluate");
    }

    // ---- pooled and per-scene rankings ---------------------------------------------------
    std::vector<std::unique_ptr<Ranking>> pooled(R);
    std::vector<std::vector<std::unique_ptr<Ranking>>> per_scene(R);
    for (std::size_t r = 0; r < R; ++r) {
      if (!present[r]) continue;
      std::vector<float> sc;
      std::vector<uint8_t> pos;
      std::vector<uint32_t> sid;
      for (std::size_t s = 0; s < S; ++s) {
        sc.insert(sc.end(), scenes[s].score[r].begin(), scenes[s].score[r].end());
        pos.insert(pos.end(), scenes[s].pos.begin(), scenes[s].pos.end());
        sid.insert(sid.end(), scenes[s].pos.size(), static_cast<uint32_t>(s));
      }
      pooled[r] = std::make_unique<Ranking>(sc, pos, sid);
      for (std::size_t s = 0; s < S; ++s) {
        std::vector<uint32_t> zero(scenes[s].pos.size(), 0);
        per_scene[r].push_back(std::make_unique<Ranking>(scenes[s].score[r], scenes[s].pos, zero));
      }
    }
    std::vector<double> ones(S, 1.0);
    std::vector<Summary> whole(R);
    std::vector<std::vector<Summary>> scene_sum(R, std::vector<Summary>(S));
    for (std::size_t r = 0; r < R; ++r) {
      if (!present[r]) continue;
      whole[r] = pooled[r]->summary(ones);
      for (std::size_t s = 0; s < S; ++s) scene_sum[r][s] = per_scene[r][s]->summary({1.0});
    }
    for (auto& d : scenes) d.E5.assign(R, NAN);
    for (std::size_t r = 0; r < R; ++r)
      if (present[r])
        for (std::size_t s = 0; s < S; ++s) scenes[s].E5[r] = scene_sum[r][s].E[1];

    // ---- instances, hits and proposals ---------------------------------------------------
    auto scene_inputs = ctx.all(kScenes);
    bool have_instances = !scene_inputs.empty();
    double object_size = ctx.get(sizes::kObjectSize);
    std::size_t total_instances = 0;
    if (have_instances) {
      std::map<std::string, const Scene*> by_id;
      for (auto& kv : scene_inputs) by_id[kv.second->id] = kv.second.get();
      instances::Options io;
      io.tolerance = ctx.get(kInstanceTolerance);
      double hit_fraction = ctx.get(kHitFraction);
      auto max_prop = static_cast<std::size_t>(ctx.get(kMaxProposals));
      double smooth_r = ctx.get(kProposalSmooth);
      const bool smooth_ranks = smooth_r > 0 && ctx.get(kProposalSmoothBy) == "rank";
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
      for (std::size_t s = 0; s < S; ++s) {
        auto& d = scenes[s];
        auto it = by_id.find(d.id);
        if (it == by_id.end()) continue;  // reported below, outside the parallel loop
        const auto& c = *cands[s].second;
        const auto& cls = probs[s].second->object_class;
        auto inst = instances::of_class(*it->second, cls, io);
        d.instances = inst.size();
        // Each reached positive belongs to the instance whose point is nearest to it.
        std::vector<int> owner(d.cand.size(), -1);
        std::vector<uint8_t> reached_inst(inst.size(), 0);
        for (std::size_t k = 0; k < d.cand.size(); ++k) {
          if (!d.pos[k] || inst.empty()) continue;
          double best = 1e300;
          for (std::size_t i = 0; i < inst.size(); ++i) {
            double dist = instances::distance(inst[i], c.points[d.cand[k]]);
            if (dist < best) best = dist, owner[k] = static_cast<int>(i);
          }
          reached_inst[owner[k]] = 1;
        }
        for (auto v : reached_inst) d.instances_unreached += !v;
        d.found_rank.assign(R, std::vector<int>(inst.size(), 0));
        d.hit.assign(R, std::vector<uint8_t>(inst.size(), 0));
        for (std::size_t r = 0; r < R; ++r) {
          if (!present[r] || inst.empty()) continue;
          // Hits: a positive of the instance among the scene's top hit_fraction (equal
          // scores in the seeded order the proposals use).
          std::vector<float> full(c.points.size(), NAN);
          for (std::size_t k = 0; k < d.cand.size(); ++k) full[d.cand[k]] = d.score[r][k];
          std::size_t top = static_cast<std::size_t>(std::ceil(hit_fraction * static_cast<double>(d.cand.size())));
          auto ranked = proposals::order(full, ctx.seed());  // unreached (NaN) last, never in the top
          for (std::size_t j = 0; j < top && j < ranked.size(); ++j) {
            auto pos_at = std::lower_bound(d.cand.begin(), d.cand.end(), static_cast<uint32_t>(ranked[j])) - d.cand.begin();
            if (owner[pos_at] >= 0) d.hit[r][owner[pos_at]] = 1;
          }
          auto props = proposals::nms(c.points, proposals::smooth(c.points, smooth_ranks ? proposals::ranks(full) : full, smooth_r),
                                      object_size, max_prop, ctx.seed());
          for (std::size_t i = 0; i < inst.size(); ++i)
            for (std::size_t j = 0; j < props.size(); ++j)
              if (instances::distance(inst[i], props[j].at) <= object_size) {
                d.found_rank[r][i] = static_cast<int>(j + 1);
                break;
              }
        }
      }
      for (auto& d : scenes) {
        if (!by_id.count(d.id)) throw Error("scene '" + d.id + "' is not among the scenes given for the instances");
        total_instances += d.instances;
      }
      if (total_instances == 0) ctx.warn("no instance of the class in any scene: no hit rate, no success@k");
    }
    auto success = [&](std::size_t r, int k, const std::vector<double>& w, double* n_out = nullptr) {
      double x = 0, n = 0;
      for (std::size_t s = 0; s < S; ++s) {
        n += w[s] * static_cast<double>(scenes[s].instances);
        if (scenes[s].found_rank.empty()) continue;
        for (int rank : scenes[s].found_rank[r]) x += w[s] * (rank > 0 && rank <= k);
      }
      if (n_out) *n_out = n;
      return n > 0 ? x / n : NAN;
    };
    auto hit_rate = [&](std::size_t r, const std::vector<double>& w) {
      double x = 0, n = 0;
      for (std::size_t s = 0; s < S; ++s) {
        n += w[s] * static_cast<double>(scenes[s].instances);
        if (scenes[s].hit.empty()) continue;
        for (auto h : scenes[s].hit[r]) x += w[s] * h;
      }
      return n > 0 ? x / n : NAN;
    };
    auto scene_mean = [&](std::size_t r, const std::vector<double>& w) {
      double x = 0, n = 0;
      for (std::size_t s = 0; s < S; ++s)
        if (std::isfinite(scenes[s].E5[r])) x += w[s] * scenes[s].E5[r], n += w[s];
      return n > 0 ? x / n : NAN;
    };

    // ---- bootstrap over scenes: intervals and paired differences ---------------------------
    int B = ctx.get(kBootstrap);
    const std::size_t M = kBoot.size();
    // draws[r][m][b]
    std::vector<std::vector<std::vector<double>>> draws(R, std::vector<std::vector<double>>(M, std::vector<double>(B > 0 ? B : 0, NAN)));
    if (B > 0 && S > 1) {
      uint64_t seed = ctx.seed();
#pragma omp parallel for schedule(dynamic, 8) num_threads(ctx.threads())
      for (int b = 0; b < B; ++b) {
        // One generator per resample: the same draws for any number of threads.
        std::mt19937_64 rng(proposals::mix(seed ^ proposals::mix(static_cast<uint64_t>(b) + 1)));
        std::uniform_int_distribution<std::size_t> u(0, S - 1);
        std::vector<double> w(S, 0.0);
        for (std::size_t k = 0; k < S; ++k) w[u(rng)] += 1;
        for (std::size_t r = 0; r < R; ++r) {
          if (!present[r]) continue;
          auto sm = pooled[r]->summary(w, {0.05, 0.10});
          if (sm.positives <= 0) continue;
          double v[] = {sm.E[0], sm.E[1], sm.auroc, sm.ap, scene_mean(r, w),
                        have_instances ? success(r, 5, w) : NAN, have_instances ? hit_rate(r, w) : NAN};
          for (std::size_t m = 0; m < M; ++m) draws[r][m][static_cast<std::size_t>(b)] = v[m];
        }
      }
    }

    // ---- metrics -------------------------------------------------------------------------
    auto metrics = std::make_shared<Metrics>();
    json j;
    std::vector<std::map<std::string, double>> point(R);  // the whole-sample values of kBoot
    for (std::size_t r = 0; r < R; ++r) {
      if (!present[r]) continue;
      const auto& name = kRankings[r];
      json& out = j["pooled"][name];
      const auto& sm = whole[r];
      for (std::size_t i = 0; i < fractions().size(); ++i) {
        double f = fractions()[i];
        metrics->set(name + "." + pct(f), sm.E[i]);
        metrics->set(name + ".lift" + pct(f).substr(1), sm.E[i] / f);
        out[pct(f)] = num(sm.E[i]);
      }
      metrics->set(name + ".AUROC", sm.auroc);
      metrics->set(name + ".AP", sm.ap);
      out["AUROC"] = num(sm.auroc);
      out["AP"] = num(sm.ap);
      double mean5 = scene_mean(r, ones);
      metrics->set(name + ".scene_mean.E(5%)", mean5);
      out["scene_mean"]["E(5%)"] = num(mean5);
      point[r] = {{"E(5%)", sm.E[1]}, {"E(10%)", sm.E[2]}, {"AUROC", sm.auroc}, {"AP", sm.ap}, {"scene_mean.E(5%)", mean5}};
      if (have_instances && total_instances > 0) {
        double n = 0;
        for (int k : kSuccessAt) {
          double v = success(r, k, ones, &n);
          auto ci = wilson(v * n, n);
          std::string key = name + ".success@" + std::to_string(k);
          metrics->set(key, v);
          metrics->set(key + ".ci_low", ci.first);
          metrics->set(key + ".ci_high", ci.second);
          out["success@" + std::to_string(k)] = {{"value", num(v)}, {"wilson95", {num(ci.first), num(ci.second)}}};
          if (k == 5) point[r]["success@5"] = v;
        }
        double hr = hit_rate(r, ones);
        auto hci = wilson(hr * n, n);
        metrics->set(name + ".object_hit_rate", hr);
        metrics->set(name + ".object_hit_rate.ci_low", hci.first);
        metrics->set(name + ".object_hit_rate.ci_high", hci.second);
        out["object_hit_rate"] = {{"value", num(hr)}, {"wilson95", {num(hci.first), num(hci.second)}}};
        point[r]["object_hit_rate"] = hr;
        // Proposals visited before the object: unfound instances count max_proposals + 1,
        // so this is a lower bound when some are unfound.
        double visits = 0, unfound = 0;
        int max_prop = ctx.get(kMaxProposals);
        for (auto& d : scenes)
          for (int rank : d.found_rank[r]) {
            visits += rank > 0 ? rank : max_prop + 1;
            unfound += rank == 0;
          }
        metrics->set(name + ".proposals_visited", visits / static_cast<double>(total_instances));
        metrics->set(name + ".unfound_within_max", unfound / static_cast<double>(total_instances));
        out["proposals_visited"] = visits / static_cast<double>(total_instances);
        out["unfound_within_" + std::to_string(max_prop)] = unfound / static_cast<double>(total_instances);
      }
      for (std::size_t m = 0; m < M; ++m) {
        auto ci = percentile95(draws[r][m]);
        if (!std::isfinite(ci.first)) continue;
        out["ci95"][kBoot[m]] = {ci.first, ci.second};
        // Shares of instances keep their Wilson interval as the metric; the scene
        // bootstrap's is in metrics.json (ci95) and drives the paired differences.
        if (kBoot[m] == "success@5" || kBoot[m] == "object_hit_rate") continue;
        metrics->set(name + "." + kBoot[m] + ".ci_low", ci.first);
        metrics->set(name + "." + kBoot[m] + ".ci_high", ci.second);
      }
    }
    // The best any ranking can do: the top f holds at most f·n candidates, so E(f) <=
    // min(1, f·n / positives) — below 1 wherever positives exceed f of the candidates.
    for (double f : fractions()) {
      double cap = std::min(1.0, f * whole[0].n / whole[0].positives);
      metrics->set("attainable." + pct(f), cap);
      j["pooled"]["attainable"][pct(f)] = cap;
    }
    // Random ranking: its expected value, not a measured run.
    for (double f : fractions()) {
      metrics->set("random." + pct(f), f);
      j["pooled"]["random"][pct(f)] = f;
    }
    metrics->set("random.AUROC", 0.5);
    metrics->set("random.AP", whole[0].positives / whole[0].n);
    j["pooled"]["random"]["AUROC"] = 0.5;
    j["pooled"]["random"]["AP"] = whole[0].positives / whole[0].n;
    j["pooled"]["random"]["note"] = "expected value of a random ranking, not a measured run";
    // Paired differences model − competitor, and the strongest competitor by E(5%).
    int strongest = -1;
    for (std::size_t r = 1; r < kCombined; ++r)
      if (present[r] && (strongest < 0 || whole[r].E[1] > whole[static_cast<std::size_t>(strongest)].E[1])) strongest = static_cast<int>(r);
    std::vector<std::map<std::string, std::pair<double, double>>> diff_ci(R);
    for (std::size_t r = 1; r < R; ++r) {
      if (!present[r]) continue;
      const auto& name = kRankings[r];
      for (std::size_t m = 0; m < M; ++m) {
        if (!point[0].count(kBoot[m]) || !point[r].count(kBoot[m])) continue;
        double dv = point[0][kBoot[m]] - point[r][kBoot[m]];
        std::vector<double> dd;
        for (std::size_t b = 0; b < draws[0][m].size(); ++b) dd.push_back(draws[0][m][b] - draws[r][m][b]);
        auto ci = percentile95(dd);
        diff_ci[r][kBoot[m]] = ci;
        std::vector<std::string> keys = {"paired." + name + "." + kBoot[m]};
        if (static_cast<int>(r) == strongest) keys.push_back("paired.strongest." + kBoot[m]);
        for (auto& key : keys) {
          metrics->set(key, dv);
          if (std::isfinite(ci.first)) {
            metrics->set(key + ".ci_low", ci.first);
            metrics->set(key + ".ci_high", ci.second);
          }
        }
        j["paired"][name][kBoot[m]] = {{"model_minus", dv}, {"ci95", {num(ci.first), num(ci.second)}}};
      }
    }
    if (strongest > 0) {
      j["strongest_competitor"] = kRankings[static_cast<std::size_t>(strongest)];
      auto ci = diff_ci[static_cast<std::size_t>(strongest)]["E(5%)"];
      double dv = whole[0].E[1] - whole[static_cast<std::size_t>(strongest)].E[1];
      std::string verdict = !std::isfinite(ci.first) ? "no interval (one scene)"
                            : ci.first > 0           ? "the model beats it (interval above 0)"
                            : ci.second < 0          ? "the model loses to it (interval below 0)"
                                                     : "no significant difference (interval spans 0)";
      j["verdict"] = "E(5%) model " + fmt(whole[0].E[1]) + " vs " + kRankings[static_cast<std::size_t>(strongest)] + " " +
                     fmt(whole[static_cast<std::size_t>(strongest)].E[1]) + ": difference " + fmt(dv) + ", " + verdict;
      ctx.log(j["verdict"].get<std::string>());
    }
    if (strongest > 0 && present[kCombined]) {
      const auto st = static_cast<std::size_t>(strongest);
      json& jc = j["model_plus_bins"];
      jc["adds"] = kRankings[bins_of];
      jc["against"] = kRankings[st];
      for (std::size_t m = 0; m < M; ++m) {
        if (!point[kCombined].count(kBoot[m]) || !point[st].count(kBoot[m])) continue;
        double dv = point[kCombined][kBoot[m]] - point[st][kBoot[m]];
        std::vector<double> dd;
        for (std::size_t b = 0; b < draws[kCombined][m].size(); ++b) dd.push_back(draws[kCombined][m][b] - draws[st][m][b]);
        auto ci = percentile95(dd);
        const std::string key = "model_plus_bins.minus_strongest." + kBoot[m];
        metrics->set(key, dv);
        if (std::isfinite(ci.first)) {
          metrics->set(key + ".ci_low", ci.first);
          metrics->set(key + ".ci_high", ci.second);
        }
        jc["minus_strongest"][kBoot[m]] = {{"value", dv}, {"ci95", {num(ci.first), num(ci.second)}}};
      }
      ctx.log("E(5%) model_plus_bins " + fmt(whole[kCombined].E[1]) + " vs " + kRankings[st] + " " + fmt(whole[st].E[1]));
    }

    // ---- calibration of the model's probabilities -------------------------------------------
    int bins = ctx.get(kCalibrationBins);
    std::vector<double> bn(bins, 0), bp(bins, 0), by(bins, 0);
    double brier = 0, n_all = 0;
    std::vector<float> all_p;
    for (auto& d : scenes)
      for (std::size_t k = 0; k < d.pos.size(); ++k) {
        double p = d.score[0][k], y = d.pos[k];
        brier += (p - y) * (p - y);
        n_all += 1;
        // (+1e-6: a float 0.9 is 0.89999998 and belongs in the 0.9 bin)
        int b = std::min(bins - 1, std::max(0, static_cast<int>(std::floor(p * bins + 1e-6))));
        bn[b] += 1, bp[b] += p, by[b] += y;
        all_p.push_back(d.score[0][k]);
      }
    brier /= n_all;
    std::sort(all_p.begin(), all_p.end(), std::greater<float>());
    std::size_t top10 = std::max<std::size_t>(1, all_p.size() / 10);
    double saturated = 0;
    for (std::size_t k = 0; k < top10; ++k) saturated += all_p[k] >= 0.9f;
    saturated /= static_cast<double>(top10);
    metrics->set("model.brier", brier);
    metrics->set("model.saturated_top10", saturated);
    j["calibration"]["brier"] = brier;
    j["calibration"]["base_rate"] = whole[0].positives / whole[0].n;
    j["calibration"]["top10_share_p_ge_0.9"] = saturated;
    j["calibration"]["top10_lowest_p"] = all_p[top10 - 1];
    if (saturated > 0.5) {
      std::string note = fmt(100 * saturated, 0) + "% of the top 10% of candidates have p >= 0.9 while " +
                         fmt(100 * whole[0].positives / whole[0].n, 2) +
                         "% of candidates are positive: the probabilities saturate (a heat map of them is red almost everywhere)";
      j["calibration"]["note"] = note;
      ctx.warn(note);
    }
    auto reliability = std::make_shared<Table>();
    reliability->columns = {"bin_low", "bin_high", "candidates", "mean_probability", "observed_rate"};
    for (int b = 0; b < bins; ++b) {
      reliability->rows.push_back({Param::format_number(static_cast<double>(b) / bins), Param::format_number(static_cast<double>(b + 1) / bins),
                                   Param::format_number(bn[b]), bn[b] > 0 ? Param::format_number(bp[b] / bn[b]) : "",
                                   bn[b] > 0 ? Param::format_number(by[b] / bn[b]) : ""});
    }

    // ---- per scene, counts ---------------------------------------------------------------------
    double unreached = 0, unreached_pos = 0;
    for (std::size_t s = 0; s < S; ++s) {
      auto& d = scenes[s];
      json js;
      js["candidates"] = d.cand.size();
      js["positives"] = d.positives;
      js["unreached_candidates"] = d.unreached;
      js["unreached_positives"] = d.unreached_positives;
      unreached += d.unreached;
      unreached_pos += d.unreached_positives;
      if (d.positives > 0) {
        const auto& sm = scene_sum[0][s];
        js["E(5%)"] = num(sm.E[1]);
        js["E(10%)"] = num(sm.E[2]);
        js["AUROC"] = num(sm.auroc);
        js["AP"] = num(sm.ap);
        for (std::size_t r = 1; r < R; ++r)
          if (present[r]) js[kRankings[r]] = {{"E(5%)", num(scene_sum[r][s].E[1])}, {"AUROC", num(scene_sum[r][s].auroc)}};
      } else {
        js["note"] = "no labelled-positive candidates";
      }
      if (have_instances) {
        js["instances"] = d.instances;
        js["instances_unreached"] = d.instances_unreached;
        if (!d.found_rank.empty()) {
          js["model_proposal_rank"] = d.found_rank[0];
          std::size_t hits = 0;
          for (auto h : d.hit[0]) hits += h;
          js["instances_hit"] = hits;
        }
      }
      j["scenes"][d.id] = js;
    }
    j["scenes_evaluated"] = S;
    j["candidates"] = whole[0].n;
    j["positives"] = whole[0].positives;
    j["unreached_candidates"] = unreached;
    j["unreached_positives"] = unreached_pos;
    metrics->set("scenes", static_cast<double>(S));
    metrics->set("candidates", whole[0].n);
    metrics->set("positives", whole[0].positives);
    metrics->set("unreached_candidates", unreached);
    metrics->set("unreached_positives", unreached_pos);
    if (have_instances) {
      std::size_t iu = 0;
      for (auto& d : scenes) iu += d.instances_unreached;
      metrics->set("instances", static_cast<double>(total_instances));
      metrics->set("instances_unreached", static_cast<double>(iu));
      j["instances"] = total_instances;
      j["instances_unreached"] = iu;
    }
    if (present[6]) {  // the band the rule used, so a reader can see what "the training heights" were
      metrics->set("support_band.band_low", support_band.low());
      metrics->set("support_band.band_high", support_band.high());
      j["support_band_heights"] = {num(support_band.low()), num(support_band.high())};
      j["support_band_surface"] = band_below ? "below" : "horizontal";
    }
    if (present[5]) {
      j["geometry_columns"] = geometry_below ? "height,vertical,horizontal,free,count,below" : "height,vertical,horizontal,free,count";
    }
    if (present[7]) j["geometry_bins_columns"] = bins_columns;
    if (present[8]) j["geometry_bins_extent_columns"] = bins_columns + ",extent";
    if (!present[1] || !present[3] || !present[4] || !present[5] || !present[6] || !present[7])
      j["competitors_missing"] = "connect geometry (test) and train_geometry (training) from features.geometry for proximity, "
                                 "height_wall, height_support, geometry, support_band, geometry_bins and (with the extent column, features.geometry "
                                 "version 4) geometry_bins_extent";

    // ---- tables and files ------------------------------------------------------------------------
    auto curves = std::make_shared<Table>();
    curves->columns = {"f", "model", "random"};
    for (std::size_t r = 1; r < R; ++r)
      if (present[r]) curves->columns.push_back(kRankings[r]);
    std::vector<double> grid;
    for (int k = 0; k <= 100; ++k) grid.push_back(k / 100.0);
    std::vector<std::vector<double>> curve(R);
    for (std::size_t r = 0; r < R; ++r)
      if (present[r]) curve[r] = pooled[r]->summary(ones, grid).E;
    for (std::size_t k = 0; k < grid.size(); ++k) {
      std::vector<std::string> row = {Param::format_number(grid[k]), Param::format_number(curve[0][k]), Param::format_number(grid[k])};
      for (std::size_t r = 1; r < R; ++r)
        if (present[r]) row.push_back(Param::format_number(curve[r][k]));
      curves->rows.push_back(row);
    }
    auto comp = std::make_shared<Table>();
    comp->columns = {"ranking", "E(5%)", "E(5%) 95% CI", "model - it, E(5%)", "paired 95% CI", "scene-mean E(5%)", "E(10%)", "AUROC", "AP",
                     "success@5", "success@5 Wilson 95%", "object hit rate"};
    auto ci_text = [](double lo, double hi) { return std::isfinite(lo) ? "[" + fmt(lo) + ", " + fmt(hi) + "]" : std::string(); };
    for (std::size_t r = 0; r < R; ++r) {
      if (!present[r]) continue;
      const auto& name = kRankings[r];
      auto get = [&](const std::string& k) {
        for (auto& kv : metrics->values)
          if (kv.first == k) return kv.second;
        return static_cast<double>(NAN);
      };
      std::string dname = r == 0 ? "" : fmt(point[0]["E(5%)"] - point[r]["E(5%)"]);
      std::string dci = r == 0 ? "" : ci_text(diff_ci[r]["E(5%)"].first, diff_ci[r]["E(5%)"].second);
      std::string label = name + (static_cast<int>(r) == strongest ? " (strongest competitor)" : "");
      if (r == kCombined) label += " (the model + " + kRankings[bins_of] + ", not a competitor)";
      comp->rows.push_back({label, fmt(whole[r].E[1]),
                            ci_text(get(name + ".E(5%).ci_low"), get(name + ".E(5%).ci_high")), dname, dci,
                            fmt(get(name + ".scene_mean.E(5%)")), fmt(whole[r].E[2]), fmt(whole[r].auroc), fmt(whole[r].ap),
                            fmt(get(name + ".success@5")), ci_text(get(name + ".success@5.ci_low"), get(name + ".success@5.ci_high")),
                            fmt(get(name + ".object_hit_rate"))});
    }
    comp->rows.push_back({"attainable (a perfect ranking)", fmt(std::min(1.0, 0.05 * whole[0].n / whole[0].positives)), "", "", "", "",
                          fmt(std::min(1.0, 0.10 * whole[0].n / whole[0].positives)), fmt(1.0), fmt(1.0), "", "", ""});
    comp->rows.push_back({"random (expected value)", fmt(0.05), "", fmt(whole[0].E[1] - 0.05), "", fmt(0.05), fmt(0.10), fmt(0.5),
                          fmt(whole[0].positives / whole[0].n), "", "", ""});
    auto prefix = ctx.get(kPrefix);
    std::ofstream(ctx.output_file(prefix + "metrics.json")) << j.dump(2) << "\n";
    std::ofstream(ctx.output_file(prefix + "e_curve.csv")) << curves->to_csv();
    std::ofstream(ctx.output_file(prefix + "competitors.csv")) << comp->to_csv();
    std::ofstream(ctx.output_file(prefix + "reliability.csv")) << reliability->to_csv();
    for (auto& kv : metrics->values)
      if (std::isfinite(kv.second)) ctx.metric(kv.first, kv.second);
    ctx.out(kMetrics, metrics);
    ctx.out(kCurves, curves);
    ctx.out(kCompetitors, comp);
    ctx.out(kReliability, reliability);
  }

  static GeometryColumns columns(const Samples& g, const std::string& id) {
    GeometryColumns c;
    for (auto& b : g.blocks) {
      int o = static_cast<int>(b.offset);
      if (b.name == "height") c.height = o;
      else if (b.name == "proximity") c.proximity = o;
      else if (b.name == "vertical") c.vertical = o;
      else if (b.name == "horizontal") c.horizontal = o;
      else if (b.name == "free") c.free = o;
      else if (b.name == "count") c.count = o;
      else if (b.name == "below") c.below = o;  // optional: band_surface=below, geometry_below and geometry_bins read it
      else if (b.name == "extent") c.extent = o;  // optional: geometry_bins_extent reads it
    }
    for (int v : {c.height, c.proximity, c.vertical, c.horizontal, c.free, c.count})
      if (v < 0) throw Error("scene '" + id + "': the geometry samples lack a column (height, proximity, vertical, horizontal, free, count): "
                             "connect features.geometry");
    return c;
  }
};

}  // namespace

CTX3D_PLUGIN("evaluate", "2.0", Evaluate)
