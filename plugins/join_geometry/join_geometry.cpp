// features.join_geometry — appends a candidate's geometric descriptors (features.geometry:
// height, distances to the nearest raised / vertical / horizontal / any surface point, the
// local point count) to every context sample of that candidate, or replaces the context
// columns by them. So a classifier sees "what the surroundings look like" (the VFH blocks)
// beside "where the candidate is" (its geometry), and an ablation (context only, geometry
// only, both) is a graph edit: graphs/parts/features/*.xml.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "../common/names.hpp"
#include "../evaluate/competitors.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

// The fit of a geometry.fit_bins model a scene's candidates are scored with. `out_of_fold`
// (a training scene): the fit made without this scene, and an error when there is none, so
// a training sample never gets a fit that saw its own labels. Otherwise (a test scene): the
// fit on every training scene, never a leave-out fit, even where a test scene's id is also
// a training scene's. Also returns the columns the model reads.
eval::BinnedModel bins_fit_for(const Model& m, const std::string& scene, bool out_of_fold, std::vector<std::string>& columns) {
  const std::string who = "scene '" + scene + "': input bins: ";
  if (m.format != eval::kBinsFormat)
    throw Error(who + "a model of format '" + m.format + "', not " + eval::kBinsFormat + " (connect geometry.fit_bins)");
  eval::BinnedModel fit;
  bool found = false;
  try {
    found = eval::read_bins_payload(m.payload, out_of_fold ? scene : "*", columns, fit);
  } catch (const std::exception& e) {
    throw Error(who + "a malformed model (" + e.what() + ")");
  }
  if (found) return fit;
  if (out_of_fold)
    throw Error(who + "no fit was made without this scene, so its geo_bins would come from a fit that saw its labels "
                      "(geometry.fit_bins: leave_one_out=true and at least two training scenes; a training scene must be among its inputs)");
  throw Error(who + "the model has no fit on every training scene ('fit *')");
}

class JoinGeometry : public Stage {
 public:
  static constexpr In<Samples> kSamplesIn{"samples"};
  static constexpr In<Samples> kGeometry{"geometry"};
  static constexpr In<Model> kBins{"bins"};
  static constexpr Par<std::string> kBinsFold{"bins_fold"};
  static constexpr Out<Samples> kSamplesOut{"samples"};
  static constexpr Par<std::string> kColumns{"columns"};
  static constexpr Par<bool> kKeepContext{"keep_context"};

  static StageSpec spec() {
    return StageSpec("features.join_geometry",
                     "Appends the geometric descriptors of each sample's candidate (features.geometry) to the sample "
                     "as one block per column (geo_height, ...), or keeps only them (keep_context=false). Rows, labels "
                     "and their order are unchanged.")
        .input(kSamplesIn, "context samples of one scene (features.context_vfh)")
        .input(kGeometry, "features.geometry of the same scene's candidates (one row per candidate)")
        .optional_input(kBins, "optional: geometry.fit_bins's model; appends geo_bins, the binned geometry log-odds of the "
                               "sample's candidate (out of fold where the model was fitted without this scene)")
        .output(kSamplesOut, "the samples with the chosen geometry columns appended (or alone)")
        .param(Param::String(kColumns, "height,proximity,vertical,horizontal,free,count")
                   .describe("geometry columns to append, comma-separated, in this order"))
        .param(Param::Bool(kKeepContext, true).describe("keep the context columns (false: the geometry columns alone)"))
        .param(Param::Enum(kBinsFold, "all", {"all", "out_of_fold"})
                   .describe("with bins: all (test scenes: the fit on every training scene) or out_of_fold (training scenes: "
                             "the fit made without this scene, an error if there is none)"))
        // Its output is a copy of the context samples plus a few columns: stored, it took
        // half of what a 50-room evaluation put in the cache (14.5 of 30 GB), and remaking
        // it from the cached inputs costs a copy.
        .not_stored();
  }

  void run(Context& ctx) override {
    auto s = ctx.in(kSamplesIn);
    auto g = ctx.in(kGeometry);
    const std::string scene = s->scene_ids.empty() ? std::string("?") : s->scene_ids[0];
    const std::string name = "scene '" + scene + "'";
    if (g->scene_ids.size() != 1 || (s->scene_ids.size() == 1 && g->scene_ids[0] != scene))
      throw Error(name + ": the geometry input belongs to " +
                  (g->scene_ids.empty() ? std::string("no scene") : "scene '" + g->scene_ids[0] + "'") +
                  " (wire features.geometry of the same scene)");
    if (s->scene_ids.size() > 1) throw Error("features.join_geometry takes the samples of one scene, got " + std::to_string(s->scene_ids.size()));
    // The geometry columns by name, so a reordered features.geometry cannot shift them.
    std::vector<uint32_t> cols;
    std::vector<std::string> names = split_names(ctx.get(kColumns));
    if (names.empty()) throw Error("columns is empty: name at least one geometry column");
    for (auto& n : names) {
      auto it = std::find_if(g->blocks.begin(), g->blocks.end(), [&](const FeatureBlock& b) { return b.name == n; });
      if (it == g->blocks.end() || it->width != 1) {
        std::string have;
        for (auto& b : g->blocks) have += (have.empty() ? "" : ", ") + b.name;
        throw Error("geometry has no column '" + n + "' (it has " + have + ")");
      }
      cols.push_back(it->offset);
    }
    const bool keep = ctx.get(kKeepContext);
    const std::size_t rows = s->rows(), grows = g->rows();
    for (std::size_t r = 0; r < rows; ++r)
      if (s->candidate[r] >= grows)
        throw Error(name + ": sample " + std::to_string(r) + " names candidate " + std::to_string(s->candidate[r]) +
                    " but the geometry has " + std::to_string(grows) + " rows (geometry of other candidates?)");

    // The binned log-odds, once per candidate (many samples share one).
    auto bins_model = ctx.in(kBins);
    std::vector<float> bins;
    std::string bins_columns;
    if (bins_model) {
      std::vector<std::string> bnames;
      const bool oof = ctx.get(kBinsFold) == "out_of_fold";
      auto fit = bins_fit_for(*bins_model, g->scene_ids[0], oof, bnames);
      std::vector<uint32_t> bcols;
      for (auto& n : bnames) {
        auto it = std::find_if(g->blocks.begin(), g->blocks.end(), [&](const FeatureBlock& b) { return b.name == n && b.width == 1; });
        if (it == g->blocks.end()) throw Error(name + ": the bins model reads geometry column '" + n + "', which this geometry lacks");
        bcols.push_back(it->offset);
        bins_columns += (bins_columns.empty() ? "" : ",") + n;
      }
      bins.resize(grows);
      std::vector<float> v(bcols.size());
      for (std::size_t c = 0; c < grows; ++c) {
        for (std::size_t k = 0; k < bcols.size(); ++k) {
          v[k] = g->row(c)[bcols[k]];
          if (!std::isfinite(v[k]))
            throw Error(name + ": geometry column '" + bnames[k] + "' of candidate " + std::to_string(c) + " is not finite");
        }
        bins[c] = static_cast<float>(fit.logit(v));
      }
      ctx.metric("bins_out_of_fold", oof ? 1 : 0);
    }

    auto out = std::make_shared<Samples>();
    const uint32_t base = keep ? s->dim : 0;
    const uint32_t extra = static_cast<uint32_t>(cols.size()) + (bins_model ? 1 : 0);
    out->dim = base + extra;
    if (keep) out->blocks = s->blocks;
    for (std::size_t k = 0; k < cols.size(); ++k) out->blocks.push_back({"geo_" + names[k], base + static_cast<uint32_t>(k), 1});
    if (bins_model) out->blocks.push_back({"geo_bins", base + static_cast<uint32_t>(cols.size()), 1});
    out->x.resize(rows * out->dim);
    for (std::size_t r = 0; r < rows; ++r) {
      float* o = out->x.data() + r * out->dim;
      if (keep) std::copy(s->row(r), s->row(r) + s->dim, o);
      const float* gr = g->row(s->candidate[r]);
      for (std::size_t k = 0; k < cols.size(); ++k) o[base + k] = gr[cols[k]];
      if (bins_model) o[base + cols.size()] = bins[s->candidate[r]];
    }
    out->y = s->y;
    out->scene = s->scene;
    out->qpoint = s->qpoint;
    out->candidate = s->candidate;
    out->scene_ids = s->scene_ids;
    // Both inputs' preprocessing must agree (a model is refused on samples made otherwise);
    // the geometry's own settings are recorded under geometry.*.
    out->provenance = s->provenance;
    for (const char* k : {"spacing", "normal_radius", "object_size"}) {
      auto a = s->provenance.find(k), b = g->provenance.find(k);
      if (a != s->provenance.end() && b != g->provenance.end() && a->second != b->second)
        throw Error(name + ": the samples were made with " + k + " " + a->second + ", the geometry with " + b->second);
    }
    for (auto& kv : g->provenance)
      if (kv.first != "feature_stage" && kv.first != "feature_blocks" && kv.first != "descriptor" &&
          kv.first != "spacing_measured")
        out->provenance.emplace(kv.first == "spacing" || kv.first == "normal_radius" || kv.first == "object_size"
                                    ? kv.first
                                    : "geometry." + kv.first,
                                kv.second);
    const std::string ctx_descriptor = s->provenance.count("descriptor") ? s->provenance.at("descriptor") : "context";
    out->provenance["descriptor"] = keep ? ctx_descriptor + "+geometry" : "geometry";
    out->provenance["feature_blocks"] = provenance::blocks_text(out->blocks);
    if (bins_model) out->provenance["geometry.bins_columns"] = bins_columns;
    ctx.metric("rows", static_cast<double>(rows));
    ctx.metric("dim", static_cast<double>(out->dim));
    ctx.out(kSamplesOut, out);
  }
};

}  // namespace

CTX3D_PLUGIN("join_geometry", "1.0", JoinGeometry)
