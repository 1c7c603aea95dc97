// search.proposals — the robot's question "where should I look first?": the K best distinct
// places of a scene's context probabilities (greedy non-maximum suppression with the object
// size as the radius, plugins/common/proposals.hpp), each with the height of the surface the
// object would stand on. Writes <prefix>proposals/<scene>.json for whoever drives the robot.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "../common/proposals.hpp"
#include "../common/sizes.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;
using json = nlohmann::json;

namespace {

// Highest scene point strictly below q within a horizontal radius r: the surface an object
// at q would stand on. NaN when there is none (q floats over nothing the sensor saw).
double support_below(const Cloud& cloud, const std::array<float, 3>& q, double r) {
  double best = -std::numeric_limits<double>::infinity();
  double r2 = r * r;
  for (const auto& p : cloud) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || p.z >= q[2]) continue;
    double dx = p.x - q[0], dy = p.y - q[1];
    if (dx * dx + dy * dy <= r2 && p.z > best) best = p.z;
  }
  return std::isfinite(best) ? best : std::numeric_limits<double>::quiet_NaN();
}

// Short decimal text for the table (0.1 mm, or 6 digits for probabilities).
std::string fixed(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
// Rounded to `digits` decimals, so the JSON reads 0.0045 rather than 0.0045000000000000005.
double rounded(double v, int digits) { return std::stod(fixed(v, digits)); }

class Proposals : public Stage {
 public:
  static constexpr In<Candidates> kCandidates{"candidates"};
  static constexpr In<Probabilities> kProbabilities{"probabilities"};
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Out<Table> kProposals{"proposals"};
  static constexpr Par<long long> kTop{"top"};
  static constexpr Par<double> kRadius{"radius"};
  static constexpr Par<double> kSmooth{"smooth"};
  static constexpr Par<std::string> kPrefix{"prefix"};

  static StageSpec spec() {
    return StageSpec("search.proposals",
                     "Where to look first: the top K candidates by probability, no two closer than the NMS radius "
                     "(unreached candidates skipped), each with the height of the surface below it. Writes "
                     "<prefix>proposals/<scene>.json.").uses_seed()
        .input(kCandidates, "the scene's candidate positions (world frame)")
        .input(kProbabilities, "per-candidate probability (svm.predict); unreached candidates are skipped")
        .input(kScene, "the scene in the world frame (z up), for the support height")
        .output(kProposals, "rank,x,y,z,probability,support_z,candidate (support_z empty when none)")
        .param(Param::Int(kTop, 10).range(1, 100000).describe("K: how many proposals at most"))
        .param(sizes::object_size_param())
        .param(sizes::derived_length(kRadius, 1.0, "NMS radius: no two proposals closer than this"))
        .param(Param::Float(kSmooth, 0).with_unit("m").range(0, 10)
                   .describe("rank by the mean probability of the reached candidates within this radius (0: by the probability)"))
        .param(Param::String(kPrefix, "").describe("prefix of the written file (<prefix>proposals/<scene>.json)"));
  }

  void run(Context& ctx) override {
    auto cand = ctx.in(kCandidates);
    auto prob = ctx.in(kProbabilities);
    auto scene = ctx.in(kScene);
    const std::string name = "scene '" + scene->id + "'";
    if (prob->p.size() != cand->points.size())
      throw Error(name + ": " + std::to_string(prob->p.size()) + " probabilities for " +
                  std::to_string(cand->points.size()) + " candidates");
    if (!prob->reached.empty() && prob->reached.size() != prob->p.size())
      throw Error(name + ": 'reached' holds " + std::to_string(prob->reached.size()) + " flags for " +
                  std::to_string(prob->p.size()) + " probabilities");
    if (!scene->world_frame)
      throw Error(name + " is not in the world frame (z up); run scene.transform first");
    if (!cand->scene_id.empty() && cand->scene_id != scene->id)
      ctx.warn("candidates of scene '" + cand->scene_id + "' used with " + name);

    const double object_size = ctx.get(sizes::kObjectSize);
    const double radius = sizes::length(ctx, kRadius, 1.0);
    const auto k = static_cast<std::size_t>(ctx.get(kTop));
    // Smoothed, unreached candidates count in no mean; the table keeps each proposal's own probability.
    const double smooth = ctx.get(kSmooth);
    std::vector<float> rank_by = prob->p;
    if (!prob->reached.empty())
      for (std::size_t c = 0; c < rank_by.size(); ++c)
        if (!prob->reached[c]) rank_by[c] = std::numeric_limits<float>::quiet_NaN();
    auto found = proposals::nms(cand->points, proposals::smooth(cand->points, rank_by, smooth), radius, k, ctx.seed(), &prob->reached);
    for (auto& f : found) f.score = prob->p[f.candidate];

    auto table = std::make_shared<Table>();
    table->columns = {"rank", "x", "y", "z", "probability", "support_z", "candidate"};
    json j;
    j["scene"] = scene->id;
    j["object_class"] = prob->object_class;
    j["proposals"] = json::array();
    std::size_t unsupported = 0;
    for (std::size_t r = 0; r < found.size(); ++r) {
      const auto& f = found[r];
      double h = support_below(*scene->cloud, f.at, object_size / 2);
      unsupported += std::isnan(h);
      table->rows.push_back({std::to_string(r + 1), fixed(f.at[0], 4), fixed(f.at[1], 4), fixed(f.at[2], 4),
                             fixed(f.score, 6), std::isnan(h) ? "" : fixed(h, 4), std::to_string(f.candidate)});
      json e;
      e["rank"] = r + 1;
      e["position"] = {rounded(f.at[0], 4), rounded(f.at[1], 4), rounded(f.at[2], 4)};
      e["probability"] = rounded(f.score, 6);
      e["support_height"] = std::isnan(h) ? json(nullptr) : json(rounded(h, 4));
      j["proposals"].push_back(e);
    }
    if (found.empty()) ctx.warn(name + ": no proposal (no candidate was reached by a sample)");
    if (unsupported) ctx.log(name + ": " + std::to_string(unsupported) + " proposal(s) with no surface below");
    auto file = ctx.get(kPrefix) + "proposals/" + scene->id + ".json";
    std::ofstream out(ctx.output_file(file));
    out << j.dump(2) << "\n";
    if (!out) throw Error(name + ": cannot write " + file);
    ctx.metric("proposals", static_cast<double>(found.size()));
    if (!found.empty()) ctx.metric("top_probability", found[0].score);
    ctx.out(kProposals, table);
  }
};

}  // namespace

CTX3D_PLUGIN("proposals", "1.0", Proposals)
