// evaluate.context — the thesis's E curve (eq. 3.3): rank a scene's candidates by
// probability; E(f) = |top f ∩ Lp| / |Lp|. Reported per scene and pooled over scenes,
// with AUROC, average precision and lift, 95% bootstrap intervals over scenes, and always
// beside two baselines from the same run: random ranking (E(f) = f) and a height-only prior
// (the height distribution of the positive training candidates). Ties in the ranking get
// their expected value under random tie-breaking, so no order of equal scores is favoured.
// With the scenes connected, also the object-level hit rate: the share of annotated objects
// of the class that have a labelled-positive candidate in their scene's top 5% (each
// positive candidate belongs to the object whose point is nearest to it).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;
using json = nlohmann::json;

namespace {

struct Ranked {
  std::vector<double> score;
  std::vector<int8_t> pos;  // 1 positive, 0 negative
};

// Expected positives among the top k of a ranking with ties broken at random.
double positives_in_top(const std::vector<std::pair<double, int8_t>>& sorted, double k) {
  double got = 0;
  std::size_t i = 0, n = sorted.size();
  while (i < n && k > 0) {
    std::size_t j = i;
    double p = 0;
    while (j < n && sorted[j].first == sorted[i].first) p += sorted[j++].second;
    double g = static_cast<double>(j - i);
    double take = std::min(k, g);
    got += p * take / g;
    k -= take;
    i = j;
  }
  return got;
}

struct Curve {
  double positives = 0, n = 0;
  std::vector<std::pair<double, int8_t>> sorted;  // by score, descending
};

Curve make_curve(const Ranked& r) {
  Curve c;
  for (std::size_t k = 0; k < r.score.size(); ++k) {
    c.sorted.emplace_back(r.score[k], r.pos[k]);
    c.positives += r.pos[k];
  }
  std::sort(c.sorted.begin(), c.sorted.end(), [](auto& a, auto& b) { return a.first > b.first; });
  c.n = static_cast<double>(c.sorted.size());
  return c;
}

double E(const Curve& c, double f) { return c.positives > 0 ? positives_in_top(c.sorted, f * c.n) / c.positives : NAN; }

double auroc(const Curve& c) {
  double neg = c.n - c.positives;
  if (c.positives == 0 || neg == 0) return NAN;
  // Mann-Whitney: negatives ranked below each positive, ties counting one half.
  double below = 0, neg_seen = 0;
  std::size_t i = 0;
  const auto& s = c.sorted;
  // walk from the lowest score up
  std::vector<std::pair<double, int8_t>> asc(s.rbegin(), s.rend());
  while (i < asc.size()) {
    std::size_t j = i;
    double p = 0, q = 0;
    while (j < asc.size() && asc[j].first == asc[i].first) (asc[j++].second ? p : q) += 1;
    below += p * (neg_seen + 0.5 * q);
    neg_seen += q;
    i = j;
  }
  return below / (c.positives * neg);
}

double average_precision(const Curve& c) {
  if (c.positives == 0) return NAN;
  double ap = 0, tp = 0, seen = 0;
  std::size_t i = 0;
  while (i < c.sorted.size()) {
    std::size_t j = i;
    double p = 0;
    while (j < c.sorted.size() && c.sorted[j].first == c.sorted[i].first) p += c.sorted[j++].second;
    tp += p;
    seen += static_cast<double>(j - i);
    ap += (p / c.positives) * (tp / seen);
    i = j;
  }
  return ap;
}

const std::vector<double> kFractions = {0.01, 0.05, 0.10, 0.20};

std::string pct(double f) {
  std::ostringstream s;
  s << "E(" << static_cast<int>(std::lround(f * 100)) << "%)";
  return s.str();
}

class Evaluate : public Stage {
 public:
  static StageSpec spec() {
    auto s = StageSpec("evaluate.context",
                     "E curve, E(1/5/10/20%), lift, AUROC and AP per scene and pooled, with 95% bootstrap intervals over "
                     "scenes, beside random ranking and a height-only prior learned from the training candidates.")
        .gather_input("probabilities", "probabilities", "the held-out scenes' candidate probabilities (with labels)")
        .gather_input("candidates", "candidates", "the same scenes' candidates (heights for the prior)")
        .gather_input("train_candidates", "candidates", "optional: labelled training candidates, for the height prior")
        .gather_input("scenes", "scene", "optional: the held-out scenes (world frame), for the object-level hit rate")
        .output("metrics", "metrics", "pooled metrics of the model and the baselines")
        .output("curves", "table", "E curves: f, model, random, height prior")
        .param(Param::Int("bootstrap", 1000).range(0, 100000).describe("bootstrap resamples over scenes for the intervals"))
        .param(Param::Float("height_bin", 0.05).with_unit("m").range(0.001, 10).describe("bin of the height prior"))
        .param(Param::String("prefix", "").describe("prefix of the written files (metrics.json, e_curve.csv)"))
        .param(Param::Float("hit_fraction", 0.05).range(0.0001, 1).describe("top fraction of a scene's candidates for the object hit rate"));
    s.inputs[2].optional = true;
    s.inputs[3].optional = true;
    return s;
  }

  void run(Context& ctx) override {
    auto probs = ctx.gather<Probabilities>("probabilities");
    auto cands = ctx.gather<Candidates>("candidates");
    if (probs.empty()) throw Error("no probabilities to evaluate");
    if (cands.size() != probs.size()) throw Error("probabilities and candidates come from different numbers of scenes");
    // Height prior from the training candidates, when given.
    std::map<long, double> prior;
    bool have_prior = false;
    double bin = ctx.get<double>("height_bin");
    double total = 0;
    for (auto& kv : ctx.gather<Candidates>("train_candidates")) {
      const auto& tc = *kv.second;
      for (std::size_t k = 0; k < tc.points.size(); ++k)
        if (!tc.label.empty() && tc.label[k] > 0) {
          prior[std::lround(std::floor(tc.points[k][2] / bin))] += 1;
          total += 1;
        }
    }
    if (total > 0) {
      for (auto& kv : prior) kv.second /= total;
      have_prior = true;
    } else if (ctx.connected("train_candidates")) {
      ctx.warn("the training candidates hold no positives: no height-only baseline");
    }
    struct SceneData {
      std::string id;
      Ranked model, height;
      double positives = 0;
    };
    std::vector<SceneData> scenes;
    for (std::size_t s = 0; s < probs.size(); ++s) {
      const auto& p = *probs[s].second;
      const auto& c = *cands[s].second;
      if (p.p.size() != c.points.size())
        throw Error("scene '" + (p.scene_id.empty() ? probs[s].first : p.scene_id) + "': " + std::to_string(p.p.size()) + " probabilities for " +
                    std::to_string(c.points.size()) + " candidates");
      if (p.label.size() != p.p.size())
        throw Error("scene '" + probs[s].first + "' has no candidate labels: set object_class on its candidates stage");
      SceneData d;
      d.id = p.scene_id.empty() ? probs[s].first : p.scene_id;  // the data's own id over the map key
      std::mt19937_64 tie(ctx.seed() + s);
      for (std::size_t k = 0; k < p.p.size(); ++k) {
        if (!std::isfinite(p.p[k])) throw Error("scene '" + d.id + "': probability " + std::to_string(k) + " is not finite");
        int8_t y = p.label[k] > 0;
        d.model.score.push_back(p.p[k]);
        d.model.pos.push_back(y);
        double h = 0;
        if (have_prior) {
          auto it = prior.find(std::lround(std::floor(c.points[k][2] / bin)));
          h = it == prior.end() ? 0 : it->second;
        }
        d.height.score.push_back(h);
        d.height.pos.push_back(y);
        d.positives += y;
      }
      if (d.positives == 0) ctx.warn("scene '" + d.id + "' has no labelled-positive candidates: it has no E curve of its own");
      scenes.push_back(std::move(d));
    }
    auto pooled = [&](const std::vector<std::size_t>& pick, bool height) {
      Ranked r;
      for (auto i : pick) {
        const auto& src = height ? scenes[i].height : scenes[i].model;
        r.score.insert(r.score.end(), src.score.begin(), src.score.end());
        r.pos.insert(r.pos.end(), src.pos.begin(), src.pos.end());
      }
      return make_curve(r);
    };
    std::vector<std::size_t> all(scenes.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    auto model = pooled(all, false), height = pooled(all, true);
    if (model.positives == 0) throw Error("none of the " + std::to_string(scenes.size()) + " scenes has a labelled-positive candidate: nothing to evaluate");
    auto metrics = std::make_shared<Metrics>();
    json j;
    auto summarise = [&](const Curve& c, const std::string& name, json& out) {
      for (double f : kFractions) {
        double e = E(c, f);
        metrics->set(name + "." + pct(f), e);
        metrics->set(name + ".lift" + pct(f).substr(1), e / f);
        out[pct(f)] = e;
      }
      double a = auroc(c), ap = average_precision(c);
      metrics->set(name + ".AUROC", a);
      metrics->set(name + ".AP", ap);
      out["AUROC"] = a;
      out["AP"] = ap;
    };
    summarise(model, "model", j["pooled"]["model"]);
    if (have_prior) summarise(height, "height_prior", j["pooled"]["height_prior"]);
    for (double f : kFractions) {
      metrics->set("random." + pct(f), f);
      j["pooled"]["random"][pct(f)] = f;
    }
    metrics->set("random.AUROC", 0.5);
    metrics->set("random.AP", model.positives / model.n);
    j["pooled"]["random"]["AUROC"] = 0.5;
    j["pooled"]["random"]["AP"] = model.positives / model.n;
    // Bootstrap over scenes.
    int B = ctx.get<int>("bootstrap");
    if (B > 0 && scenes.size() > 1) {
      std::mt19937_64 rng(ctx.seed());
      std::uniform_int_distribution<std::size_t> u(0, scenes.size() - 1);
      std::map<std::string, std::vector<double>> draws;
      for (int b = 0; b < B; ++b) {
        std::vector<std::size_t> pick(scenes.size());
        for (auto& p : pick) p = u(rng);
        auto m = pooled(pick, false);
        if (m.positives == 0) continue;
        draws["E(5%)"].push_back(E(m, 0.05));
        draws["E(10%)"].push_back(E(m, 0.10));
        draws["AUROC"].push_back(auroc(m));
        draws["AP"].push_back(average_precision(m));
      }
      for (auto& [k, v] : draws) {
        v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
        if (v.empty()) continue;
        std::sort(v.begin(), v.end());
        double lo = v[static_cast<std::size_t>(0.025 * (v.size() - 1))], hi = v[static_cast<std::size_t>(0.975 * (v.size() - 1))];
        metrics->set("model." + k + ".ci_low", lo);
        metrics->set("model." + k + ".ci_high", hi);
        j["pooled"]["model_ci95"][k] = {lo, hi};
      }
    }
    // Per scene.
    for (auto& s : scenes) {
      json js;
      js["candidates"] = s.model.score.size();
      js["positives"] = s.positives;
      if (s.positives > 0) {
        auto c = make_curve(s.model);
        js["E(5%)"] = E(c, 0.05);
        js["E(10%)"] = E(c, 0.10);
        js["AUROC"] = std::isfinite(auroc(c)) ? json(auroc(c)) : json(nullptr);
        js["AP"] = average_precision(c);
      } else {
        js["note"] = "no labelled-positive candidates";
      }
      j["scenes"][s.id] = js;
    }
    j["scenes_evaluated"] = scenes.size();
    j["candidates"] = model.n;
    j["positives"] = model.positives;
    metrics->set("scenes", static_cast<double>(scenes.size()));
    metrics->set("candidates", model.n);
    metrics->set("positives", model.positives);
    // Object-level hit rate.
    auto scene_inputs = ctx.gather<Scene>("scenes");
    if (!scene_inputs.empty()) {
      std::map<std::string, const Scene*> by_id;
      for (auto& kv : scene_inputs) by_id[kv.second->id] = kv.second.get();
      double f = ctx.get<double>("hit_fraction");
      std::size_t objects = 0, hit = 0;
      for (std::size_t s = 0; s < probs.size(); ++s) {
        const auto& p = *probs[s].second;
        const auto& c = *cands[s].second;
        auto it = by_id.find(scenes[s].id);
        if (it == by_id.end()) throw Error("scene '" + scenes[s].id + "' is not among the scenes given for the hit rate");
        const Scene& sc = *it->second;
        auto labels = sc.labels_of(p.object_class);
        std::vector<std::array<float, 3>> opts;
        std::vector<uint32_t> olab;
        for (auto& q : *sc.cloud)
          if (std::find(labels.begin(), labels.end(), q.label) != labels.end()) {
            opts.push_back({q.x, q.y, q.z});
            olab.push_back(q.label);
          }
        std::set<uint32_t> reachable, got;
        std::vector<std::size_t> order(p.p.size());
        for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
        std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return p.p[a] > p.p[b]; });
        std::size_t top = static_cast<std::size_t>(std::ceil(f * static_cast<double>(order.size())));
        std::vector<char> in_top(order.size(), 0);
        for (std::size_t k = 0; k < top && k < order.size(); ++k) in_top[order[k]] = 1;
        for (std::size_t k = 0; k < p.p.size(); ++k) {
          if (p.label[k] <= 0 || opts.empty()) continue;
          std::size_t best = 0;
          double bd = 1e300;
          for (std::size_t j = 0; j < opts.size(); ++j) {
            double dx = opts[j][0] - c.points[k][0], dy = opts[j][1] - c.points[k][1], dz = opts[j][2] - c.points[k][2];
            double d = dx * dx + dy * dy + dz * dz;
            if (d < bd) bd = d, best = j;
          }
          reachable.insert(olab[best]);
          if (in_top[k]) got.insert(olab[best]);
        }
        // Objects are those with a labelled-positive candidate (an object no candidate can
        // reach is outside what any ranking can find).
        objects += reachable.size();
        hit += got.size();
        j["scenes"][scenes[s].id]["objects"] = reachable.size();
        j["scenes"][scenes[s].id]["objects_hit"] = got.size();
      }
      if (objects > 0) {
        metrics->set("model.object_hit_rate", static_cast<double>(hit) / objects);
        j["pooled"]["model"]["object_hit_rate"] = static_cast<double>(hit) / objects;
      }
      metrics->set("objects", static_cast<double>(objects));
      j["objects"] = objects;
    }
    // Curves.
    auto curves = std::make_shared<Table>();
    curves->columns = {"f", "model", "random"};
    if (have_prior) curves->columns.push_back("height_prior");
    for (int k = 0; k <= 100; ++k) {
      double f = k / 100.0;
      std::vector<std::string> row = {Param::format_number(f), Param::format_number(E(model, f)), Param::format_number(f)};
      if (have_prior) row.push_back(Param::format_number(E(height, f)));
      curves->rows.push_back(row);
    }
    auto prefix = ctx.get<std::string>("prefix");
    std::ofstream(ctx.output_file(prefix + "metrics.json")) << j.dump(2) << "\n";
    std::ofstream(ctx.output_file(prefix + "e_curve.csv")) << curves->to_csv();
    for (auto& kv : metrics->values)
      if (std::isfinite(kv.second)) ctx.metric(kv.first, kv.second);
    ctx.output("metrics", metrics);
    ctx.output("curves", curves);
  }
};

}  // namespace

CTX3D_PLUGIN("evaluate", "1.0", Evaluate)
