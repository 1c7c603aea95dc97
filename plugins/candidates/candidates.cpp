// scene.candidates — the thesis's TFP cloud: a regular lattice of candidate object positions
// (OPoints) over the scene's bounding box, kept only in free space. The lattice is aligned
// to multiples of the step in the world frame, so it is the same for training and prediction.
//
// Parallel inside a scene (ctx.threads()), with the same output for any number of threads:
// rows of the lattice and blocks of candidates are computed independently and assembled
// in order.
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "../common/parallel.hpp"
#include "../common/sizes.hpp"
#include "point_grid.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;
using ctx3d::candidates::P3;
using ctx3d::candidates::PointGrid;

namespace {

class Candidates_ : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Out<Candidates> kCandidates{"candidates"};
  static constexpr Par<double> kStep{"step"};
  static constexpr Par<double> kClearance{"clearance"};
  static constexpr Par<double> kMaxSurface{"max_surface_distance"};
  static constexpr Par<bool> kFootprint{"footprint"};
  static constexpr Par<bool> kEnclosed{"enclosed"};
  static constexpr Par<double> kWallGap{"wall_gap"};
  static constexpr Par<std::string> kObjectClass{"object_class"};
  static constexpr Par<double> kPositiveRadius{"positive_radius"};
  static constexpr Par<int> kMaxCandidates{"max_candidates"};

  static StageSpec spec() {
    return StageSpec("scene.candidates",
                     "Candidate object positions: a lattice over the scene's bounding box, free cells only (no scene "
                     "point within the clearance), optionally only near a surface; labelled positive where an object "
                     "point of object_class lies within positive_radius.")
        .input(kScene, "the scene (world frame)")
        .output(kCandidates, "lattice points in free space, with labels when object_class is set")
        .param(sizes::object_size_param())
        .param(sizes::derived_length(kStep.name, sizes::kLatticeStep, "lattice step"))
        .param(Param::Float(kClearance, 0).with_unit("m").range(0, 100).describe("free if no scene point is this close (0: step / 2)"))
        .param(Param::Float(kMaxSurface, 0).with_unit("m").range(0, 100)
                   .describe("keep only candidates with a scene point within this distance (0: keep all)"))
        .param(Param::Bool(kFootprint, false)
                   .describe("keep only cells over the scan's footprint (a scanned point in its lattice column or the 8 "
                             "around it, at any height): drops the free cells outside a room's walls that a bounding box off "
                             "the room's axes, or an L-shaped room, holds"))
        .param(Param::Bool(kEnclosed, false)
                   .describe("keep only cells inside the scan's outline: columns with a scanned point, and unscanned "
                             "columns walled in by them (an outside flood from the lattice's edge cannot pass a gap in the "
                             "scanned walls narrower than wall_gap); drops the cells outside the walls but those within "
                             "about half a column of them"))
        .param(Param::Float(kWallGap, 1.0).with_unit("m").range(0, 100)
                   .describe("with enclosed: unscanned stretches of wall up to this wide (behind a refrigerator, a "
                             "doorway) do not let the outside in"))
        .param(Param::String(kObjectClass, "").describe("class whose points make a candidate positive ('' : unlabelled)"))
        .param(sizes::derived_length(kPositiveRadius.name, sizes::kOPointRadius, "OPoint radius r for the label"))
        .param(Param::Int(kMaxCandidates, 20000000).range(1, 2000000000).describe("refuse lattices larger than this"));
  }

  void run(Context& ctx) override {
    auto scene = ctx.in(kScene);
    const auto& cloud = *scene->cloud;
    if (cloud.empty()) throw Error("scene '" + scene->id + "' has no points");
    double step = sizes::length(ctx, kStep.name, sizes::kLatticeStep);
    double clearance = ctx.get(kClearance) > 0 ? ctx.get(kClearance) : step / 2;
    double max_surf = ctx.get(kMaxSurface);
    float lo[3] = {cloud[0].x, cloud[0].y, cloud[0].z}, hi[3] = {lo[0], lo[1], lo[2]};
    // Removed objects (scene.remove_objects) still span the box: the lattice is the one the
    // scene had with them, so the cells where they stood exist (on a tabletop scan the objects
    // are the highest points, and without them no cell would lie above the table).
    for (const Cloud* c : {scene->cloud.get(), scene->removed.get()})
      for (auto& p : *c) {
        const float v[3] = {p.x, p.y, p.z};
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], v[k]); hi[k] = std::max(hi[k], v[k]); }
      }
    long long first[3], count[3], total = 1;
    for (int k = 0; k < 3; ++k) {
      first[k] = static_cast<long long>(std::ceil(lo[k] / step));
      count[k] = std::max(0ll, static_cast<long long>(std::floor(hi[k] / step)) - first[k] + 1);
      total *= count[k];
    }
    if (total > ctx.get(kMaxCandidates))
      throw Error("the lattice would hold " + std::to_string(total) + " cells (step " + std::to_string(step) +
                  " m); raise step or max_candidates");
    // Free space and the surface distance: "no scene point within the clearance" and "some
    // scene point within max_surface_distance", decided by point_grid.hpp exactly as the
    // nearest-neighbour search (KdTreeFLANN) it replaces decided them, so the output does
    // not depend on the method nor on the number of threads.
    std::vector<P3> pts(cloud.size());
    parallel_for(ctx, blocks_of(pts.size()), [&](std::size_t b) {
      for (std::size_t k = b * kBlock; k < std::min(pts.size(), (b + 1) * kBlock); ++k) pts[k] = {cloud[k].x, cloud[k].y, cloud[k].z};
    });
    PointGrid occupied(ctx, pts, clearance);
    std::unique_ptr<PointGrid> surface;
    if (max_surf > 0) surface.reset(new PointGrid(ctx, pts, max_surf));
    std::vector<P3>().swap(pts);
    // Column masks (one entry per lattice column, x-major): which columns hold a scanned
    // point, at any height - not only below the cell: under a desk the floor is often
    // unseen, the desk top is not.
    //  footprint: a hit in the 3 x 3 neighbourhood. Cheap, forgiving of holes, but it keeps a
    //    band about one column wide outside each wall (the wall's own points are next door).
    //  enclosed: a hit, or walled in by hits - a flood from the lattice's edge through
    //    unscanned columns marks the outside; what it cannot reach is inside: the shadow
    //    behind a sofa, the floor under a removed object. A scan open to the edge (a single
    //    view's occlusion shadows) loses the unscanned columns the flood reaches.
    std::vector<char> keep;
    const bool use_footprint = ctx.get(kFootprint), use_enclosed = ctx.get(kEnclosed);
    const std::size_t nx = static_cast<std::size_t>(count[0]), ny = static_cast<std::size_t>(count[1]);
    if ((use_footprint || use_enclosed) && nx && ny) {
      std::vector<char> hit(nx * ny, 0);
      auto bin = [&](float v, int a) {
        long long b = std::llround(v / step) - first[a];
        return static_cast<std::size_t>(std::clamp(b, 0ll, count[a] - 1));
      };
      for (auto& p : cloud)
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) hit[bin(p.x, 0) * ny + bin(p.y, 1)] = 1;
      keep.assign(nx * ny, 1);
      if (use_footprint) {
        const std::vector<char> near = dilate(hit, nx, ny, 1);
        for (std::size_t c = 0; c < keep.size(); ++c) keep[c] &= near[c];
      }
      if (use_enclosed) {
        // A morphological closing of the scanned columns, then a flood: the walls (every
        // scanned column grown by g columns) seal gaps up to 2g columns wide - a wall the
        // scan never saw behind a tall refrigerator, a doorway - so the flood from the edge
        // stays out of the room; the flooded region grown back by g is the outside, less
        // the scanned columns. A flood through the bare scan leaked through such gaps and
        // took the shadows inside the room (an island's, a table's) with it.
        // The grid is padded by g + 1 columns of outside all round, so that the flood also
        // reaches around a room's corners where they touch the lattice's edge (there the
        // grown walls fill the box's corner triangles up to its edge).
        const std::size_t g = static_cast<std::size_t>(std::ceil(ctx.get(kWallGap) / (2 * step)));
        const std::size_t pad = g + 1, px = nx + 2 * pad, py = ny + 2 * pad;
        std::vector<char> scanned(px * py, 0);
        for (std::size_t i = 0; i < nx; ++i)
          for (std::size_t j = 0; j < ny; ++j) scanned[(i + pad) * py + j + pad] = hit[i * ny + j];
        auto grow = [&](const std::vector<char>& in) { return dilate(in, px, py, g); };
        const std::vector<char> wall = grow(scanned);
        std::vector<char> flooded(px * py, 0);
        std::vector<std::size_t> stack;
        auto seed = [&](std::size_t c) {
          if (!wall[c] && !flooded[c]) { flooded[c] = 1; stack.push_back(c); }
        };
        for (std::size_t i = 0; i < px; ++i) { seed(i * py); seed(i * py + py - 1); }
        for (std::size_t j = 0; j < py; ++j) { seed(j); seed((px - 1) * py + j); }
        while (!stack.empty()) {  // 4-connected: it cannot slip between the diagonal steps of a wall off the axes
          std::size_t c = stack.back();
          stack.pop_back();
          std::size_t i = c / py, j = c % py;
          if (i > 0) seed(c - py);
          if (i + 1 < px) seed(c + py);
          if (j > 0) seed(c - 1);
          if (j + 1 < py) seed(c + 1);
        }
        const std::vector<char> outside = grow(flooded);
        std::size_t dropped = 0;
        for (std::size_t i = 0; i < nx; ++i)
          for (std::size_t j = 0; j < ny; ++j)
            if (outside[(i + pad) * py + j + pad] && !hit[i * ny + j]) {
              keep[i * ny + j] = 0;
              ++dropped;
            }
        ctx.metric("outside_columns", static_cast<double>(dropped));
      }
    }
    auto out = std::make_shared<Candidates>();
    out->scene_id = scene->id;
    out->step = static_cast<float>(step);
    // One row per x index, concatenated in order: the same candidates in the same order
    // whatever the threads.
    std::vector<std::vector<P3>> rows(static_cast<std::size_t>(count[0]));
    // (A cloud without a finite point: no cell, as the nearest-neighbour search found none.)
    if (!occupied.empty()) parallel_for(ctx, rows.size(), [&](std::size_t i) {
      for (long long j = 0; j < count[1]; ++j)
        for (long long k = 0; k < count[2]; ++k) {
          P3 q{static_cast<float>((first[0] + static_cast<long long>(i)) * step), static_cast<float>((first[1] + j) * step),
               static_cast<float>((first[2] + k) * step)};
          // The column masks first: an array lookup is cheaper than the point-grid query.
          if (!keep.empty() && !keep[i * ny + static_cast<std::size_t>(j)]) continue;  // off the footprint / outside
          if (occupied.any(q, [&](float d2) { return std::sqrt(d2) < clearance; })) continue;  // occupied
          if (surface && !surface->any(q, [&](float d2) { return std::sqrt(d2) <= max_surf; })) continue;  // too far from any surface
          rows[i].push_back(q);
        }
    });
    std::size_t n = 0;
    for (auto& r : rows) n += r.size();
    out->points.reserve(n);
    for (auto& r : rows) {
      out->points.insert(out->points.end(), r.begin(), r.end());
      std::vector<P3>().swap(r);
    }
    auto cls = ctx.get(kObjectClass);
    if (!cls.empty()) label(ctx, *scene, cls, sizes::length(ctx, kPositiveRadius.name, sizes::kOPointRadius), *out);
    ctx.metric("candidates", static_cast<double>(out->points.size()));
    ctx.out(kCandidates, out);
  }

  // A column mask (nx x ny, x-major) grown by g columns every way (a square dilation):
  // rows, then columns.
  static std::vector<char> dilate(const std::vector<char>& in, std::size_t nx, std::size_t ny, std::size_t g) {
    std::vector<char> rows(nx * ny, 0), out(nx * ny, 0);
    for (std::size_t i = 0; i < nx; ++i)
      for (std::size_t j = 0; j < ny; ++j)
        if (in[i * ny + j])
          for (std::size_t b = j > g ? j - g : 0; b <= std::min(ny - 1, j + g); ++b) rows[i * ny + b] = 1;
    for (std::size_t i = 0; i < nx; ++i)
      for (std::size_t j = 0; j < ny; ++j)
        if (rows[i * ny + j])
          for (std::size_t a = i > g ? i - g : 0; a <= std::min(nx - 1, i + g); ++a) out[a * ny + j] = 1;
    return out;
  }

  static constexpr std::size_t kBlock = 1 << 14;
  static std::size_t blocks_of(std::size_t n) { return (n + kBlock - 1) / kBlock; }

  // Positive where an object point lies within r: the nearest object point's float squared
  // distance <= r * r, i.e. some object point's (point_grid.hpp).
  static void label(Context& ctx, const Scene& s, const std::string& cls, double r, Candidates& c) {
    auto ids = s.labels_of(cls);
    // The object is its points in the scan and those scene.remove_objects took out: a
    // removed object's context is labelled by where it stood, exactly as in training.
    std::vector<P3> obj;
    const Cloud* sources[] = {s.cloud.get(), s.removed.get()};
    for (const Cloud* src : sources)
      if (src)
        for (auto& p : *src)
          if (std::find(ids.begin(), ids.end(), p.label) != ids.end()) obj.push_back({p.x, p.y, p.z});
    c.label.assign(c.points.size(), -1);
    if (obj.empty()) {
      ctx.warn("scene '" + s.id + "' has no points of class '" + cls + "' (in the scan or removed): every candidate is negative");
      ctx.metric("positives", 0);
      return;
    }
    PointGrid grid(ctx, obj, r);
    const double r2 = r * r;
    std::vector<std::size_t> block_pos(blocks_of(c.points.size()), 0);
    parallel_for(ctx, block_pos.size(), [&](std::size_t b) {
      for (std::size_t k = b * kBlock; k < std::min(c.points.size(), (b + 1) * kBlock); ++k)
        if (grid.any(c.points[k], [&](float d2) { return d2 <= r2; })) {
          c.label[k] = 1;
          ++block_pos[b];
        }
    });
    std::size_t pos = 0;
    for (auto p : block_pos) pos += p;
    ctx.metric("positives", static_cast<double>(pos));
  }
};

}  // namespace

CTX3D_PLUGIN("candidates", "1.0", Candidates_)
