// Test-only stage for evaluate.context: worlds whose answer is known. Each node emits
// one scene's candidates, the model's probabilities and the features.geometry-style
// descriptors, drawn from a seeded generator under a rule that decides the labels:
//  - wall:      positives are low AND near a wall (a bin beside a wall); the model's
//               scores carry no information, so height_wall must win;
//  - context:   positives depend on a latent "context" variable that no descriptor sees;
//               the model's score is that variable plus noise, so only the model finds them;
//  - proximity: positives have an object surface within 3 cm (the object is present);
//               the model is uninformative, so proximity must find them all.
//  - band:      positives stand on a surface (within 0.1 m of it) at 0.6-0.9 m, in training
//               mostly at 0.6-0.8 m; with `shifted` (the test style) only at 0.8-0.9 m, and
//               every cell at 0.6-0.8 m is an empty surface: the fitted tables rank those
//               decoys first, a rule over the whole band of training heights does not.
//  - beneath:   every cell at 0.6-0.9 m has a horizontal surface within 0.1 m, beneath a
//               quarter of them (positives: on it) and above the rest (under a table top):
//               the nearest horizontal point cannot tell them apart, the gap below can.
//  - bands:     positives stand on a surface, within 0.6 m of a wall, in one of two height
//               bands (0.1-0.3 m, 0.7-0.9 m): no parabola fits two bands, no two-column table
//               sees three columns; an additive model over bins of each column does.
//  - both:      positives stand on a surface at 0.6-0.9 m AND have a latent "context" above
//               0.5 that only the model's score sees: neither the model nor a geometric
//               competitor ranks them alone; model_plus_bins, both together, does.
//  - tops:      positives stand on a small top (under 0.5 m^2) at 0.5-1.1 m; seven times as
//               many cells stand on larger tops (desks) at the same heights: only the 'extent'
//               column (the area of the surface beneath, which this rule always writes) tells them.
// With `objects`, the scene carries one small cluster of class points per listed centre,
// and positives are the candidates within `radius` of a centre (for instances and
// success@k); candidates then sit on a regular grid.
#include <cmath>
#include <random>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class KnownWorld : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.known_world", "Candidates, probabilities and geometry descriptors of a world whose answer is known.")
        .output("candidates", "candidates", "labelled candidates")
        .output("probabilities", "probabilities", "the model's scores")
        .output("geometry", "samples", "height, proximity, vertical, horizontal, free, count, below (and extent) per candidate")
        .output("scene", "scene", "the scene with the objects' points (class 'bin')")
        .param(Param::Enum("rule", "wall", {"wall", "support", "band", "beneath", "bands", "tops", "both", "context", "proximity", "objects"}).describe("what makes a candidate positive"))
        .param(Param::Bool("shifted", false).describe("rule band: the test style (objects at 0.8-0.9 m only)"))
        .param(Param::Bool("below_column", true).describe("write the 'below' column (false: as features.geometry before version 3)"))
        .param(Param::Bool("extent_column", false).describe("write the 'extent' column (features.geometry since version 4; rule tops always does)"))
        .param(Param::Int("candidates", 4000).range(1, 10000000).describe("candidates to draw"))
        .param(Param::Int("seed", 1).range(0, 1000000).describe("generator seed"))
        .param(Param::String("scene", "s").describe("scene id"))
        .param(Param::List("objects", "", ParamType::Float).describe("x,y,z of each object centre (rule objects)"))
        .param(Param::List("scores", "", ParamType::Float).describe("rule objects: the model's score per grid candidate (else 0)"))
        .param(Param::Int("unreached", 0).range(0, 10000000).describe("mark the last N candidates as reached by no sample"))
        .param(Param::Float("radius", 0.15).describe("rule objects: positive within this distance of a centre"));
  }
  void run(Context& ctx) override {
    std::mt19937_64 rng(static_cast<uint64_t>(ctx.get<int>("seed")));
    std::uniform_real_distribution<double> u(0, 1);
    auto rule = ctx.get<std::string>("rule");
    bool shifted = ctx.get<bool>("shifted");
    auto id = ctx.get<std::string>("scene");
    auto cand = std::make_shared<Candidates>();
    auto prob = std::make_shared<Probabilities>();
    auto geo = std::make_shared<Samples>();
    auto scene = std::make_shared<Scene>();
    cand->scene_id = prob->scene_id = scene->id = id;
    scene->world_frame = true;
    scene->classes[1] = "bin";
    prob->object_class = "bin";
    constexpr int kDim = 8;
    const bool with_below = ctx.get<bool>("below_column"), with_extent = rule == "tops" || ctx.get<bool>("extent_column");
    // The columns written: the first six, then 'below' and 'extent' when asked.
    std::vector<int> written = {0, 1, 2, 3, 4, 5};
    if (with_below) written.push_back(6);
    if (with_extent) written.push_back(7);
    const int dim = static_cast<int>(written.size());
    geo->dim = static_cast<uint32_t>(dim);
    geo->scene_ids = {id};
    const char* names[] = {"height", "proximity", "vertical", "horizontal", "free", "count", "below", "extent"};
    for (int k = 0; k < dim; ++k) geo->blocks.push_back({names[written[k]], static_cast<uint32_t>(k), 1});
    auto centres = ctx.get<std::vector<double>>("objects");
    auto scores = ctx.get<std::vector<double>>("scores");
    std::size_t n = rule == "objects" ? 400 : static_cast<std::size_t>(ctx.get<int>("candidates"));
    for (std::size_t i = 0; i + 2 < centres.size(); i += 3)
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c) {
            pcl::PointXYZRGBL q;
            q.x = static_cast<float>(centres[i] + 0.02 * a);
            q.y = static_cast<float>(centres[i + 1] + 0.02 * b);
            q.z = static_cast<float>(centres[i + 2] + 0.02 * c);
            q.label = 1;
            scene->cloud->push_back(q);
          }
    for (std::size_t k = 0; k < n; ++k) {
      double h = 2.5 * u(rng), prox = 0.05 + 1.5 * u(rng), wall = 3 * u(rng), horiz = h, free = 0.05 + 0.5 * u(rng),
             count = 5 * u(rng), model = u(rng), below = -1, extent = 0;
      std::array<float, 3> at{{static_cast<float>(4 * u(rng)), static_cast<float>(4 * u(rng)), static_cast<float>(h)}};
      bool pos = false;
      if (rule == "wall") {
        pos = h < 0.3 && wall < 0.3;
      } else if (rule == "support") {  // on a surface at desk height: most cells at that height float in the air
        horiz = 1.5 * u(rng);
        pos = h > 0.6 && h < 0.9 && horiz < 0.1;
      } else if (rule == "band") {
        bool desk = h > 0.6 && h < 0.8, shelf = h >= 0.8 && h < 0.9;
        horiz = shifted && desk ? 0.1 * u(rng) : 1.5 * u(rng);
        double keep = u(rng);
        pos = horiz < 0.1 && (shifted ? shelf : desk || (shelf && keep < 0.3));
      } else if (rule == "beneath") {
        horiz = 1.5 * u(rng);
        bool band = h > 0.6 && h < 0.9;
        if (band) horiz = 0.1 * u(rng);
        bool on = band && u(rng) < 0.25;
        below = on ? horiz : horiz + 0.3 + 1.5 * u(rng);
        pos = on;
      } else if (rule == "bands") {  // on a surface, near a wall, in one of two height bands: three columns at once
        horiz = 0.8 * u(rng);
        pos = horiz < 0.1 && wall < 0.6 && ((h > 0.1 && h < 0.3) || (h > 0.7 && h < 0.9));
      } else if (rule == "tops") {  // small tops and desks at the same heights
        horiz = 0.8 * u(rng);
        const double area = 4 * u(rng);
        extent = std::log1p(area);
        pos = horiz < 0.1 && h > 0.5 && h < 1.1 && area < 0.5;
      } else if (rule == "both") {  // geometry and context, each necessary
        horiz = 0.8 * u(rng);
        const double latent = u(rng);
        model = 0.01 + 0.98 * latent;
        pos = horiz < 0.1 && h > 0.6 && h < 0.9 && latent > 0.5;
      } else if (rule == "context") {
        double latent = u(rng);
        pos = latent > 0.95;
        model = latent + 0.02 * u(rng);
      } else if (rule == "proximity") {
        pos = u(rng) < 0.03;
        if (pos) prox = 0.03 * u(rng);
      } else {  // objects: a 20 x 20 grid at z = 0.1, 0.2 m apart
        at = {{static_cast<float>(0.2 * (k % 20)), static_cast<float>(0.2 * (k / 20)), 0.1f}};
        h = 0.1;
        model = k < scores.size() ? scores[k] : 0;
        for (std::size_t i = 0; i + 2 < centres.size(); i += 3) {
          double dx = at[0] - centres[i], dy = at[1] - centres[i + 1], dz = at[2] - centres[i + 2];
          pos = pos || std::sqrt(dx * dx + dy * dy + dz * dz) <= ctx.get<double>("radius");
        }
      }
      cand->points.push_back(at);
      cand->label.push_back(pos ? 1 : -1);
      prob->p.push_back(static_cast<float>(model));
      prob->label.push_back(pos ? 1 : -1);
      if (below < 0) below = horiz;  // other rules: the nearest horizontal point is the one beneath
      if (with_extent && rule != "tops") extent = std::log1p(4 * u(rng));  // no information
      float row[kDim] = {static_cast<float>(h),    static_cast<float>(prox),  static_cast<float>(wall),  static_cast<float>(horiz),
                         static_cast<float>(free), static_cast<float>(count), static_cast<float>(below), static_cast<float>(extent)};
      std::size_t at_row = geo->x.size();
      geo->x.resize(at_row + static_cast<std::size_t>(dim));
      for (int j = 0; j < dim; ++j) geo->x[at_row + j] = row[written[j]];
      geo->y.push_back(pos ? 1 : -1);
      geo->scene.push_back(0);
      geo->qpoint.push_back(0);
      geo->candidate.push_back(static_cast<uint32_t>(k));
    }
    auto unreached = static_cast<std::size_t>(ctx.get<int>("unreached"));
    if (unreached > 0) {
      prob->reached.assign(n, 1);
      for (std::size_t k = n - std::min(n, unreached); k < n; ++k) prob->reached[k] = 0;
    }
    ctx.output("candidates", cand);
    ctx.output("probabilities", prob);
    ctx.output("geometry", geo);
    ctx.output("scene", scene);
  }
};

}  // namespace

CTX3D_PLUGIN("test_evaluation", "0.1", KnownWorld)
