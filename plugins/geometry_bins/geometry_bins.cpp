// geometry.fit_bins — fits geometry_bins, evaluate.context's additive binned competitor, on
// the training candidates' geometric descriptors: once on every training scene, and once
// without each of them. features.join_geometry (its input `bins`) then gives a training
// sample the log-odds of the fit that never saw its scene (out of fold) and a test sample
// those of the fit on every training scene, so the classifier learns how much to trust the
// best geometric competitor beside the context features (stacking), where
// evaluate.context's model_plus_bins can only add the two with weight one each.
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "../common/parallel.hpp"
#include "../common/names.hpp"
#include "../evaluate/competitors.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class FitBins : public Stage {
 public:
  static constexpr Gather<Samples> kGeometry{"geometry"};
  static constexpr Out<Model> kModel{"model"};
  static constexpr Par<std::string> kColumns{"columns"};
  static constexpr Par<int> kBins{"bins"};
  static constexpr Par<double> kSmooth{"smooth"};
  static constexpr Par<bool> kLeaveOut{"leave_one_out"};

  static StageSpec spec() {
    return StageSpec("geometry.fit_bins",
                     "Fits the additive binned geometry model (evaluate.context's geometry_bins) on labelled "
                     "candidates' descriptors, on every scene and once without each scene, for "
                     "features.join_geometry's out-of-fold column geo_bins (stacking).")
        .gather_input(kGeometry, "features.geometry of the labelled training candidates (every training scene)")
        .output(kModel, "the fits (format ctx3d-geometry-bins/1): one on every scene, one per scene left out")
        .param(Param::String(kColumns, "height,vertical,horizontal,free,count,below,extent")
                   .describe("descriptor columns the model bins, comma-separated (evaluate's geometry_bins_extent reads these)"))
        .param(Param::Int(kBins, 10).range(2, 100).describe("quantile bins per column, over all candidates and again over the positives"))
        .param(Param::Float(kSmooth, 1e-3).range(0, 1e3).describe("penalty on the difference of adjacent bins' log-odds"))
        .param(Param::Bool(kLeaveOut, true)
                   .describe("also fit once without each scene, so a training scene's column never comes from a fit that saw it"));
  }

  void run(Context& ctx) override {
    const auto names = split_names(ctx.get(kColumns));
    if (names.empty()) throw Error("columns is empty: name at least one geometry column");
    struct Part {
      std::string id;
      std::vector<std::vector<float>> rows;
      std::vector<uint8_t> pos;
    };
    std::vector<Part> parts;
    std::size_t positives = 0, rows = 0;
    for (auto& kv : ctx.all(kGeometry)) {
      const Samples& g = *kv.second;
      Part p;
      // Leave-one-out goes by the scene's own id, which features.join_geometry matches.
      if (g.scene_ids.size() != 1)
        throw Error("input '" + kv.first + "' holds " + std::to_string(g.scene_ids.size()) + " scenes: connect features.geometry of one scene per input");
      p.id = g.scene_ids[0];
      if (p.id == "*" || p.id.find('\n') != std::string::npos) throw Error("scene id '" + p.id + "' is reserved or holds a line break");
      std::vector<uint32_t> col;
      for (auto& n : names) {
        const FeatureBlock* b = nullptr;
        for (auto& c : g.blocks)
          if (c.name == n && c.width == 1) b = &c;
        if (!b) {
          std::string have;
          for (auto& c : g.blocks) have += (have.empty() ? "" : ", ") + c.name;
          throw Error("scene '" + p.id + "': the geometry has no column '" + n + "' (it has " + have + ")");
        }
        col.push_back(b->offset);
      }
      // Candidates of unknown label (y = 0) are left out, as evaluate.context leaves them out.
      for (std::size_t r = 0; r < g.rows(); ++r) {
        if (g.y[r] == 0) continue;
        const float* x = g.row(r);
        std::vector<float> row(col.size());
        for (std::size_t k = 0; k < col.size(); ++k) {
          row[k] = x[col[k]];
          if (!std::isfinite(row[k]))
            throw Error("scene '" + p.id + "': geometry column '" + names[k] + "' of candidate " + std::to_string(r) + " is not finite");
        }
        p.rows.push_back(std::move(row));
        p.pos.push_back(g.y[r] > 0);
        positives += g.y[r] > 0;
      }
      rows += p.rows.size();
      parts.push_back(std::move(p));
    }
    if (parts.empty()) throw Error("no training geometry");
    if (positives == 0) throw Error("the training candidates hold no positives: nothing to fit");
    for (std::size_t a = 0; a < parts.size(); ++a)
      for (std::size_t b = a + 1; b < parts.size(); ++b)
        if (parts[a].id == parts[b].id) throw Error("two geometry inputs for scene '" + parts[a].id + "'");

    // Fit 0 on every scene; fit s + 1 without scene s.
    const bool leave_out = ctx.get(kLeaveOut) && parts.size() > 1;
    if (ctx.get(kLeaveOut) && !leave_out)
      ctx.warn("one training scene: no leave-one-out fit, so features.join_geometry with bins_fold=out_of_fold will refuse it");
    const std::size_t fits = 1 + (leave_out ? parts.size() : 0);
    std::vector<eval::BinnedModel> model(fits);
    const auto t0 = std::chrono::steady_clock::now();
    parallel_for(ctx, fits, [&](std::size_t f) {
      std::vector<std::vector<float>> x;
      std::vector<uint8_t> y;
      for (std::size_t s = 0; s < parts.size(); ++s) {
        if (f == s + 1) continue;
        x.insert(x.end(), parts[s].rows.begin(), parts[s].rows.end());
        y.insert(y.end(), parts[s].pos.begin(), parts[s].pos.end());
      }
      model[f].fit(x, y, ctx.get(kBins), ctx.get(kSmooth));
      if (!model[f].fitted())
        throw Error(f == 0 ? std::string("the fit on every scene failed (one class only?)")
                           : "without scene '" + parts[f - 1].id + "' the other scenes hold no positives: no out-of-fold fit for it");
    });
    std::vector<std::pair<std::string, const eval::BinnedModel*>> named;
    for (std::size_t f = 0; f < fits; ++f) named.emplace_back(f == 0 ? std::string("*") : parts[f - 1].id, &model[f]);
    auto m = std::make_shared<Model>();
    m->format = eval::kBinsFormat;
    m->payload = eval::write_bins_payload(names, named);
    m->meta["columns"] = ctx.get(kColumns);
    m->meta["bins"] = std::to_string(ctx.get(kBins));
    m->meta["scenes"] = std::to_string(parts.size());
    m->meta["leave_one_out"] = leave_out ? "true" : "false";
    ctx.metric("scenes", static_cast<double>(parts.size()));
    ctx.metric("rows", static_cast<double>(rows));
    ctx.metric("positives", static_cast<double>(positives));
    ctx.metric("fits", static_cast<double>(fits));
    ctx.metric("fit_iterations", model[0].iterations());
    ctx.metric("seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    ctx.out(kModel, m);
  }
};

}  // namespace

CTX3D_PLUGIN("geometry_bins", "1.0", FitBins)
