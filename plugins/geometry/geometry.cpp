// features.geometry — cheap geometric descriptors of every candidate (height, distances to
// the nearest raised / vertical / horizontal / any surface point, local point count, the gap
// down to the horizontal surface beneath it and that surface's area). The
// evaluator fits geometric competitors of the context model on them, so a context claim
// can be checked against "it is just low and near a wall".
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <unordered_map>
#include <utility>

#include <pcl/kdtree/kdtree_flann.h>

#include "../common/sizes.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

constexpr double kCountRadiusRatio = 1.0;   // count radius = d
constexpr double kMaxDistanceRatio = 10.0;  // distance cap = 10 d
constexpr double kBelowRadiusRatio = 0.5;   // "beneath" = within d / 2 horizontally (the object's footprint)
constexpr double kExtentCellRatio = 0.25;   // surfaces are traced on a grid of d / 4

// Column order is part of the output's contract (the evaluator selects blocks by name).
const char* const kColumns[] = {"height", "proximity", "vertical", "horizontal", "free", "count", "below", "extent"};
constexpr uint32_t kDim = 8;

using XYZ = pcl::PointCloud<pcl::PointXYZ>;

// An integer 3-D cell index and its hash, shared by the chunking and the surface patches.
struct Key {
  long long v[3];
  bool operator==(const Key& o) const { return v[0] == o.v[0] && v[1] == o.v[1] && v[2] == o.v[2]; }
};
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    return static_cast<std::size_t>(k.v[0] * 73856093ll ^ k.v[1] * 19349663ll ^ k.v[2] * 83492791ll);
  }
};

// Per-task scratch, reused across the candidates of a block.
struct Scratch {
  std::vector<int> idx;
  std::vector<float> d2, lb;
  std::vector<std::pair<float, uint32_t>> order;
};

// One point subset, split into cubic chunks of edge `chunk` with one PCL kd-tree each and the
// bounding box of the chunk's points. FLANN prunes by distances to split planes only, so from
// a query in free space a single tree over a whole room visits many leaves; the boxes prune
// whole chunks first (about 2x faster on a NYU frame). Every point is in one chunk and every
// chunk that could hold a nearer point is searched, so the results are exactly those of one
// tree, whatever the chunk size.
class Subset {
 public:
  void add(const pcl::PointXYZ& p) { pts_.push_back(p); }
  std::size_t size() const { return total_; }
  std::size_t chunks() const { return chunks_.size(); }

  // Groups the points by cell; chunks are ordered by cell, points keep their scene order.
  void partition(double edge) {
    std::unordered_map<Key, uint32_t, KeyHash> cell;
    std::vector<Key> keys;
    std::vector<uint32_t> of(pts_.size());
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      const auto& p = pts_[i];
      Key k{{static_cast<long long>(std::floor(p.x / edge)), static_cast<long long>(std::floor(p.y / edge)),
             static_cast<long long>(std::floor(p.z / edge))}};
      auto it = cell.emplace(k, static_cast<uint32_t>(keys.size())).first;
      if (it->second == keys.size()) keys.push_back(k);
      of[i] = it->second;
    }
    std::vector<uint32_t> rank(keys.size());
    for (uint32_t k = 0; k < rank.size(); ++k) rank[k] = k;
    std::sort(rank.begin(), rank.end(), [&](uint32_t a, uint32_t b) {
      return std::lexicographical_compare(keys[a].v, keys[a].v + 3, keys[b].v, keys[b].v + 3);
    });
    std::vector<uint32_t> slot(keys.size());
    for (uint32_t k = 0; k < rank.size(); ++k) slot[rank[k]] = k;
    chunks_.clear();
    for (std::size_t k = 0; k < keys.size(); ++k) chunks_.emplace_back(new Chunk);
    for (int d = 0; d < 3; ++d) {
      lo_[d].assign(keys.size(), 0.f);
      hi_[d].assign(keys.size(), 0.f);
    }
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      uint32_t c = slot[of[i]];
      const auto& p = pts_[i];
      const float v[3] = {p.x, p.y, p.z};
      auto& cl = *chunks_[c]->cloud;
      for (int d = 0; d < 3; ++d) {
        lo_[d][c] = cl.empty() ? v[d] : std::min(lo_[d][c], v[d]);
        hi_[d][c] = cl.empty() ? v[d] : std::max(hi_[d][c], v[d]);
      }
      cl.push_back(p);
    }
    total_ = pts_.size();
    XYZ().swap(pts_);
  }
  void build_chunk(std::size_t c) {
    auto& cl = *chunks_[c]->cloud;
    cl.width = static_cast<uint32_t>(cl.size());
    cl.height = 1;
    cl.is_dense = true;  // only finite points are added
    chunks_[c]->tree.setInputCloud(chunks_[c]->cloud);
  }

  // Smallest squared distance below `best` (a float, as FLANN's), else `best` unchanged.
  float nearest2(const pcl::PointXYZ& q, float best, Scratch& s) const {
    lower_bounds(q, s);
    s.order.clear();
    for (uint32_t c = 0; c < s.lb.size(); ++c)
      if (s.lb[c] < best) s.order.push_back({s.lb[c], c});
    std::sort(s.order.begin(), s.order.end());
    for (auto& [lb, c] : s.order) {
      if (lb >= best) break;
      // Radius search for one neighbour: the nearest point strictly inside the current best.
      if (chunks_[c]->tree.radiusSearch(q, std::sqrt(static_cast<double>(best)), s.idx, s.d2, 1) > 0 && s.d2[0] < best)
        best = s.d2[0];
    }
    return best;
  }
  // Points within the radius (as FLANN decides it: squared distance < radius^2 in float),
  // counted exactly: no max_nn, which would saturate in dense regions.
  std::size_t count(const pcl::PointXYZ& q, double radius, Scratch& s) const {
    lower_bounds(q, s);
    const float r2 = static_cast<float>(radius * radius);
    std::size_t n = 0;
    for (uint32_t c = 0; c < s.lb.size(); ++c)
      if (s.lb[c] < r2) n += static_cast<std::size_t>(std::max(0, chunks_[c]->tree.radiusSearch(q, radius, s.idx, s.d2, 0)));
    return n;
  }

 private:
  struct Chunk {
    XYZ::Ptr cloud{new XYZ};
    pcl::KdTreeFLANN<pcl::PointXYZ> tree{false};  // unsorted: neither query needs order
  };
  // Squared distance from q to each chunk's box, shrunk slightly so float rounding can never
  // make it exceed FLANN's distance to a point inside (a chunk is skipped only when it
  // certainly holds nothing nearer). Separate arrays so the loop vectorises.
  void lower_bounds(const pcl::PointXYZ& q, Scratch& s) const {
    const std::size_t n = lo_[0].size();
    s.lb.resize(n);
    const float v[3] = {q.x, q.y, q.z};
    const float *lx = lo_[0].data(), *ly = lo_[1].data(), *lz = lo_[2].data();
    const float *hx = hi_[0].data(), *hy = hi_[1].data(), *hz = hi_[2].data();
    float* out = s.lb.data();
    for (std::size_t c = 0; c < n; ++c) {
      float ex = std::max(std::max(lx[c] - v[0], v[0] - hx[c]), 0.f);
      float ey = std::max(std::max(ly[c] - v[1], v[1] - hy[c]), 0.f);
      float ez = std::max(std::max(lz[c] - v[2], v[2] - hz[c]), 0.f);
      out[c] = (ex * ex + ey * ey + ez * ez) * 0.9999f;
    }
  }

  XYZ pts_;  // before partition()
  std::size_t total_ = 0;
  std::vector<std::unique_ptr<Chunk>> chunks_;
  std::vector<float> lo_[3], hi_[3];
};

// Horizontal surfaces as connected patches: horizontal-surface points are binned into cells
// of a grid (edge `cell`) and height steps of `step`; cells that touch (8-neighbours in the
// plane, at most one step apart) are one surface. A patch's area is its number of distinct
// plane cells times cell^2: a cabinet top is a fraction of a desk, the floor the room.
class Patches {
 public:
  Patches(double cell, double step) : cell_(cell), step_(step) {}
  // The id of the point's key (call for every horizontal point, then finish()).
  uint32_t add(const pcl::PointXYZ& p) {
    Key k{{fl(p.x, cell_), fl(p.y, cell_), fl(p.z, step_)}};
    auto it = id_.emplace(k, static_cast<uint32_t>(keys_.size())).first;
    if (it->second == keys_.size()) keys_.push_back(k);
    return it->second;
  }
  // Joins touching keys and measures every patch.
  void finish() {
    std::vector<uint32_t> parent(keys_.size());
    for (uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
    auto find = [&](uint32_t i) {
      while (parent[i] != i) i = parent[i] = parent[parent[i]];
      return i;
    };
    for (uint32_t i = 0; i < keys_.size(); ++i)
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dz = -1; dz <= 1; ++dz) {
            if (dx < 0 || (dx == 0 && (dy < 0 || (dy == 0 && dz <= 0)))) continue;  // each pair once
            auto it = id_.find(Key{{keys_[i].v[0] + dx, keys_[i].v[1] + dy, keys_[i].v[2] + dz}});
            if (it == id_.end()) continue;
            uint32_t a = find(i), b = find(it->second);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
          }
    // Area: distinct plane cells per root (one surface may span two height steps in a cell).
    std::vector<std::array<long long, 3>> cells(keys_.size());
    for (uint32_t i = 0; i < keys_.size(); ++i) cells[i] = {static_cast<long long>(find(i)), keys_[i].v[0], keys_[i].v[1]};
    std::sort(cells.begin(), cells.end());
    std::vector<double> area(keys_.size(), 0.0);
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (i == 0 || cells[i] != cells[i - 1]) area[static_cast<std::size_t>(cells[i][0])] += cell_ * cell_;
    area_.resize(keys_.size());
    roots_ = 0;
    for (uint32_t i = 0; i < keys_.size(); ++i) {
      area_[i] = area[find(i)];
      roots_ += find(i) == i;
    }
  }
  // Area (m^2) of the patch holding key `id`.
  double area(uint32_t id) const { return area_[id]; }
  std::size_t patches() const { return roots_; }

 private:
  static long long fl(float v, double e) { return static_cast<long long>(std::floor(v / e)); }
  double cell_, step_;
  std::unordered_map<Key, uint32_t, KeyHash> id_;
  std::vector<Key> keys_;
  std::vector<double> area_;
  std::size_t roots_ = 0;
};

// Horizontal-surface points in vertical columns: a 2-D grid of cell edge `radius`, each
// cell's points sorted by height. below() is the gap from a query down to the highest such
// point strictly beneath it within `radius` horizontally: what an object there would stand on
// ("the table top under a mug"), which the nearest horizontal point in any direction (the
// "horizontal" column) confuses with a surface above or beside it.
class Beneath {
 public:
  // The disc's radius is the cell edge as a float, so no point inside it lies beyond the 3 x 3 cells.
  explicit Beneath(double radius) : r_(static_cast<float>(radius)), r2_(r_ * r_) {}
  void add(const pcl::PointXYZ& p, uint32_t patch) { cells_[key(cell(p.x), cell(p.y))].push_back({p.z, p.x, p.y, patch}); }
  // Sorts every cell (after the last add); ties in z by patch, so the patch below() reports
  // for two points of one height does not depend on the sort.
  void finish() {
    for (auto& kv : cells_)
      std::sort(kv.second.begin(), kv.second.end(), [](const P& a, const P& b) { return a.z < b.z || (a.z == b.z && a.patch < b.patch); });
  }
  // Gap down to the highest point beneath q, or `cap` when none lies within `cap` of it;
  // `patch` is that point's patch (kNone when there is none within the cap).
  static constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
  float below(const pcl::PointXYZ& q, float cap, uint32_t& patch) const {
    const long long cx = cell(q.x), cy = cell(q.y);
    float top = -std::numeric_limits<float>::infinity();
    patch = kNone;
    for (long long i = cx - 1; i <= cx + 1; ++i)
      for (long long j = cy - 1; j <= cy + 1; ++j) {
        auto it = cells_.find(key(i, j));
        if (it == cells_.end()) continue;
        const auto& v = it->second;
        // Walk down from the first point at or above q: the first one inside the disc is
        // this cell's highest beneath q; one no higher than the best so far ends the walk.
        auto k = std::lower_bound(v.begin(), v.end(), q.z, [](const P& a, float z) { return a.z < z; });
        while (k != v.begin()) {
          --k;
          if (k->z <= top) break;
          const float dx = k->x - q.x, dy = k->y - q.y;
          if (dx * dx + dy * dy <= r2_) {
            top = k->z;
            patch = k->patch;
            break;
          }
        }
      }
    const float gap = q.z - top;
    if (!(gap < cap)) patch = kNone;
    return gap < cap ? gap : cap;
  }

 private:
  struct P {
    float z, x, y;
    uint32_t patch;
  };
  long long cell(float v) const { return static_cast<long long>(std::floor(v / r_)); }
  // Unique while |i|, |j| < 2^31 cells (over 5,000 km at a 2.5 mm radius).
  static uint64_t key(long long i, long long j) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(i)) << 32) | static_cast<uint32_t>(j);
  }
  float r_, r2_;
  std::unordered_map<uint64_t, std::vector<P>> cells_;
};

class Geometry : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr In<Normals> kNormals{"normals"};
  static constexpr In<Candidates> kCandidates{"candidates"};
  static constexpr Out<Samples> kGeometry{"geometry"};
  static constexpr Par<double> kOffSurface{"off_surface"};
  static constexpr Par<double> kVerticalMaxNz{"vertical_max_nz"};
  static constexpr Par<double> kHorizontalMinNz{"horizontal_min_nz"};
  static constexpr Par<double> kCountRadius{"count_radius"};
  static constexpr Par<double> kMaxDistance{"max_distance"};
  static constexpr Par<double> kChunk{"chunk"};
  static constexpr Par<double> kBelowRadius{"below_radius"};
  static constexpr Par<double> kExtentCell{"extent_cell"};
  static constexpr Par<double> kExtentStep{"extent_step"};

  static StageSpec spec() {
    return StageSpec("features.geometry",
                     "Geometric descriptors of every candidate: height, distances to the nearest scene point above "
                     "the reference surface, on a vertical surface, on a horizontal surface and of any kind, "
                     "log(1 + points within count_radius), the gap down to the highest horizontal-surface point "
                     "beneath it, and log(1 + area in m^2) of the horizontal surface that point lies on. One row per "
                     "candidate, for geometric baselines.")
        .input(kScene, "the scene (world frame: z up, reference surface at z = 0)")
        .input(kNormals, "normals index-aligned with the scene cloud (NaN normals are skipped)")
        .input(kCandidates, "candidate positions, labelled or not")
        .output(kGeometry,
                "one row per candidate in candidate order: height, proximity, vertical, horizontal, free, count, below, extent")
        .param(sizes::object_size_param())
        .param(Param::Float(kOffSurface, 0.02).with_unit("m").range(0, 100)
                   .describe("proximity counts only points more than this above z = 0"))
        .param(Param::Float(kVerticalMaxNz, 0.3).with_unit("1").range(0, 1)
                   .describe("a point is on a vertical surface when |n_z| < this"))
        .param(Param::Float(kHorizontalMinNz, 0.9).with_unit("1").range(0, 1)
                   .describe("a point is on a horizontal surface when |n_z| > this"))
        .param(sizes::derived_length(kCountRadius, kCountRadiusRatio, "radius of the exact point count"))
        .param(sizes::derived_length(kMaxDistance, kMaxDistanceRatio, "cap of every distance, and its value when no point qualifies"))
        .param(sizes::derived_length(kBelowRadius, kBelowRadiusRatio,
                                     "'below' looks for horizontal-surface points within this horizontal distance"))
        .param(sizes::derived_length(kExtentCell, kExtentCellRatio,
                                     "'extent' traces horizontal surfaces on a grid of this edge (their area counts its cells)"))
        .param(Param::Float(kExtentStep, 0.03).with_unit("m").range(0.001, 10)
                   .describe("'extent': touching cells in the same or adjacent height steps of this size are one surface"))
        .param(Param::Float(kChunk, 0.5).with_unit("m").range(0.01, 1000)
                   .describe("edge of the cubes the search trees are split into (speed only: results do not depend on it)"))
        .with_version("4");  // 2: samples carry their provenance; 3: the 'below' column; 4: 'extent'
  }

  void run(Context& ctx) override {
    auto scene = ctx.in(kScene);
    auto normals = ctx.in(kNormals);
    auto cand = ctx.in(kCandidates);
    const Cloud& cloud = *scene->cloud;
    const auto& nrm = *normals->normals;
    const std::string name = "scene '" + scene->id + "'";
    if (cloud.empty()) throw Error(name + " has no points");
    if (!scene->world_frame)
      throw Error(name + " is not in the world frame (z up, reference surface at z = 0); run scene.transform first");
    if (nrm.size() != cloud.size())
      throw Error(name + ": " + std::to_string(nrm.size()) + " normals for " + std::to_string(cloud.size()) +
                  " points (normals of another scene?)");
    if (!cand->label.empty() && cand->label.size() != cand->points.size())
      throw Error(name + ": " + std::to_string(cand->label.size()) + " labels for " + std::to_string(cand->points.size()) +
                  " candidates");
    for (auto& c : cand->points)
      if (!std::isfinite(c[0]) || !std::isfinite(c[1]) || !std::isfinite(c[2]))
        throw Error(name + ": a candidate position is not finite");
    if (!cand->scene_id.empty() && cand->scene_id != scene->id)
      ctx.warn("candidates of scene '" + cand->scene_id + "' used with " + name);

    const double off = ctx.get(kOffSurface);
    const double vmax = ctx.get(kVerticalMaxNz), hmin = ctx.get(kHorizontalMinNz);
    const double radius = sizes::length(ctx, kCountRadius, kCountRadiusRatio);
    const double cap = sizes::length(ctx, kMaxDistance, kMaxDistanceRatio);
    const float cap2 = static_cast<float>(cap * cap);
    const double below_radius = sizes::length(ctx, kBelowRadius, kBelowRadiusRatio);
    Beneath beneath(below_radius);
    const double extent_cell = sizes::length(ctx, kExtentCell, kExtentCellRatio);
    Patches patches(extent_cell, ctx.get(kExtentStep));
    // A cell under twice the point spacing leaves a surface's cells apart at one missing
    // point, so one top would count as many small ones.
    if (auto sm = scene->info.find("spacing_measured"); sm != scene->info.end()) {
      char* end = nullptr;
      const double spacing = std::strtod(sm->second.c_str(), &end);
      if (end != sm->second.c_str() && spacing > 0 && extent_cell < 2 * spacing)
        ctx.warn(name + ": extent_cell " + Param::format_number(extent_cell) + " m is under twice the measured point spacing (" +
                 sm->second + " m): 'extent' may split one surface into many");
    }

    // Raised (off) and low points partition the scene: the free radius is the smaller of
    // their two distances and the count their sum, so no tree over all points is needed
    // (and the low points, a thin slab, are cheap to search).
    enum { kOff, kLow, kVert, kHorz, kSubsets };
    Subset sub[kSubsets];
    std::size_t skipped_normals = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto& p = cloud[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      pcl::PointXYZ q(p.x, p.y, p.z);
      sub[p.z > off ? kOff : kLow].add(q);
      const auto& n = nrm[i];
      if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) {
        ++skipped_normals;
        continue;
      }
      double nz = std::fabs(n.normal_z);
      if (nz < vmax) sub[kVert].add(q);
      if (nz > hmin) {
        sub[kHorz].add(q);
        beneath.add(q, patches.add(q));
      }
    }
    beneath.finish();
    patches.finish();
    const double edge = ctx.get(kChunk);
#pragma omp parallel for schedule(dynamic) num_threads(std::min(ctx.threads(), static_cast<int>(kSubsets)))
    for (int s = 0; s < kSubsets; ++s) sub[s].partition(edge);
    if (sub[kOff].size() + sub[kLow].size() == 0) throw Error(name + " has no finite points");
    std::vector<std::pair<int, std::size_t>> jobs;
    for (int s = 0; s < kSubsets; ++s)
      for (std::size_t c = 0; c < sub[s].chunks(); ++c) jobs.push_back({s, c});
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
    for (std::size_t j = 0; j < jobs.size(); ++j) sub[jobs[j].first].build_chunk(jobs[j].second);

    const std::size_t rows = cand->points.size();
    auto out = std::make_shared<Samples>();
    out->dim = kDim;
    for (uint32_t k = 0; k < kDim; ++k) out->blocks.push_back({kColumns[k], k, 1});
    out->scene_ids = {cand->scene_id.empty() ? scene->id : cand->scene_id};
    // How the rows were made (the competitors are fitted on training rows, used on test rows).
    provenance::add_preprocessing(out->provenance, *scene, *normals);
    provenance::add_features(out->provenance, "geometry", "features.geometry", ctx.get(sizes::kObjectSize), out->blocks);
    out->provenance["off_surface"] = provenance::num(off);
    out->provenance["vertical_max_nz"] = provenance::num(vmax);
    out->provenance["horizontal_min_nz"] = provenance::num(hmin);
    out->provenance["count_radius"] = provenance::num(radius);
    out->provenance["max_distance"] = provenance::num(cap);
    out->provenance["below_radius"] = provenance::num(below_radius);
    out->provenance["extent_cell"] = provenance::num(extent_cell);
    out->provenance["extent_step"] = provenance::num(ctx.get(kExtentStep));
    out->x.resize(rows * kDim);  // every element is written below
    out->y.resize(rows);
    out->scene.assign(rows, 0);
    out->qpoint.assign(rows, 0);
    out->candidate.resize(rows);
    std::vector<uint8_t> none(rows * 4);  // per candidate: no raised / vertical / horizontal point within the cap, none beneath
    std::vector<std::size_t> counts(rows);

    // Capped distance from a squared distance (cap2 when nothing was nearer than the cap).
    auto dist = [&](float d2, uint8_t& nothing) {
      double d = std::sqrt(static_cast<double>(d2));
      nothing = !(d2 < cap2) || d >= cap;
      return nothing ? static_cast<float>(cap) : static_cast<float>(d);
    };
    // Blocks of candidates per task (scratch reused within a block); progress between
    // rounds, outside the parallel loop, so a cancelled run stops within one round.
    constexpr long long kBlock = 256, kRound = kBlock * 256;
    for (long long c0 = 0; c0 < static_cast<long long>(rows); c0 += kRound) {
      const long long c1 = std::min<long long>(rows, c0 + kRound);
      const long long nblocks = (c1 - c0 + kBlock - 1) / kBlock;
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
      for (long long b = 0; b < nblocks; ++b) {
        Scratch s;
        const long long r1 = std::min(c1, c0 + (b + 1) * kBlock);
        for (long long r = c0 + b * kBlock; r < r1; ++r) {
          const std::size_t i = static_cast<std::size_t>(r);
          const auto& c = cand->points[i];
          pcl::PointXYZ q(c[0], c[1], c[2]);
          float* x = out->x.data() + i * kDim;
          uint8_t* nn = none.data() + i * 4;
          const float off2 = sub[kOff].nearest2(q, cap2, s);
          uint8_t unused = 0;
          x[0] = c[2];
          x[1] = dist(off2, nn[0]);
          x[2] = dist(sub[kVert].nearest2(q, cap2, s), nn[1]);
          x[3] = dist(sub[kHorz].nearest2(q, cap2, s), nn[2]);
          x[4] = dist(sub[kLow].nearest2(q, off2, s), unused);  // only low points nearer than the raised one
          // Exact count; its cost grows with the points inside the radius.
          counts[i] = sub[kOff].count(q, radius, s) + sub[kLow].count(q, radius, s);
          x[5] = static_cast<float>(std::log1p(static_cast<double>(counts[i])));
          uint32_t patch = Beneath::kNone;
          x[6] = beneath.below(q, static_cast<float>(cap), patch);
          nn[3] = !(x[6] < static_cast<float>(cap));
          x[7] = patch == Beneath::kNone ? 0.f : static_cast<float>(std::log1p(patches.area(patch)));
          out->y[i] = cand->label.empty() ? 0 : cand->label[i];
          out->candidate[i] = static_cast<uint32_t>(r);
        }
      }
      ctx.progress(static_cast<double>(c1), static_cast<double>(rows));
    }

    std::size_t no[4] = {0, 0, 0, 0};
    double sum_count = 0;
    for (std::size_t r = 0; r < rows; ++r) {
      for (int k = 0; k < 4; ++k) no[k] += none[r * 4 + k];
      sum_count += static_cast<double>(counts[r]);
    }
    const double share = rows ? 1.0 / static_cast<double>(rows) : 0.0;
    std::size_t nchunks = 0;
    for (auto& s : sub) nchunks += s.chunks();
    ctx.metric("candidates", static_cast<double>(rows));
    ctx.metric("points", static_cast<double>(sub[kOff].size() + sub[kLow].size()));
    ctx.metric("off_surface_points", static_cast<double>(sub[kOff].size()));
    ctx.metric("vertical_points", static_cast<double>(sub[kVert].size()));
    ctx.metric("horizontal_points", static_cast<double>(sub[kHorz].size()));
    ctx.metric("invalid_normals_skipped", static_cast<double>(skipped_normals));
    ctx.metric("search_chunks", static_cast<double>(nchunks));
    ctx.metric("horizontal_patches", static_cast<double>(patches.patches()));
    ctx.metric("share_no_off_surface", static_cast<double>(no[0]) * share);
    ctx.metric("share_no_vertical", static_cast<double>(no[1]) * share);
    ctx.metric("share_no_horizontal", static_cast<double>(no[2]) * share);
    ctx.metric("share_nothing_below", static_cast<double>(no[3]) * share);
    ctx.metric("mean_count", sum_count * share);
    if (sub[kVert].size() == 0) ctx.warn(name + " has no point on a vertical surface: every 'vertical' is max_distance");
    if (rows == 0) ctx.warn(name + " has no candidates");
    ctx.out(kGeometry, out);
  }
};

}  // namespace

CTX3D_PLUGIN("geometry", "1.0", Geometry)
