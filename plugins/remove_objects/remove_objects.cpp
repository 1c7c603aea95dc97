// scene.remove_objects — the thesis's "context without the object": the points of some
// object instances leave the scan and are kept in Scene::removed (with their labels), so no
// later stage sees the object but candidates near where it stood are still the positives.
// Optionally the hole the object leaves in its support surface (table top, floor) is filled
// with plane points that look like that surface, so the support is not a tell-tale gap.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <sstream>
#include <unordered_set>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>

#include "../common/hash.hpp"
#include "../common/instances.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

// Fill geometry. A band this thick around the support height counts as "the surface":
// Kinect depth noise at 1-2 m and a residual tilt of a degree stay inside it.
constexpr float kFlat = 0.01f;
constexpr float kAbove = 0.02f;     // support points lie below the object's lowest point + this
constexpr float kBelow = 0.05f;     // ... and no more than this below it (an unseen object bottom)
constexpr float kRing = 0.05f;      // support is looked for this far around the footprint (xy)
constexpr std::size_t kMinSupport = 10;
constexpr float kMinSpacing = 0.002f, kMaxSpacing = 0.10f;

std::string with_commas(std::size_t n) {
  std::string s = std::to_string(n);
  for (int k = static_cast<int>(s.size()) - 3; k > 0; k -= 3) s.insert(static_cast<std::size_t>(k), ",");
  return s;
}

std::string join_ids(const std::vector<uint32_t>& v) {
  std::string s;
  for (auto id : v) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s.empty() ? "none" : s;
}

float median(std::vector<float> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct CellHash {
  std::size_t operator()(const std::pair<long long, long long>& c) const {
    return static_cast<std::size_t>(c.first * 73856093ll ^ c.second * 19349663ll);
  }
};
using CellSet = std::unordered_set<std::pair<long long, long long>, CellHash>;

class RemoveObjects : public Stage {
 public:
  static constexpr In<Scene> kIn{"scene"};
  static constexpr Out<Scene> kOut{"scene"};
  static constexpr Par<std::string> kClass{"object_class"}, kInstances{"instances"};
  static constexpr Par<double> kTolerance{"tolerance"};
  static constexpr Par<bool> kFill{"fill"}, kJitter{"fill_jitter"};

  static StageSpec spec() {
    return StageSpec("scene.remove_objects",
                     "Takes the points of object instances out of the scene into its removed points (labels kept), "
                     "so candidates near them stay positive; optionally fills the hole in the support surface.")
        .input(kIn, "the scene")
        .output(kOut, "the scene without the objects (unorganised); the objects in its removed points")
        .param(Param::String(kClass, "").describe("class whose instances are removed ('': pass the scene through)"))
        .param(Param::String(kInstances, "")
                   .describe("comma-separated instance ids (1-based, as the scene's instances are numbered) ('': all)"))
        .param(Param::Float(kTolerance, 0.05).with_unit("m").range(0.001, 10)
                   .describe("points of the class closer than this are one instance"))
        .param(Param::Bool(kFill, false)
                   .describe("fill the support surface under each removed instance (world frame needed)"))
        .param(Param::Bool(kJitter, false)
                   .describe("fill points jittered like the surface around them: x, y within their cell, z with the support's "
                             "own spread (1.4826 MAD), so the patch is not a noise-free grid"));
  }

  void run(Context& ctx) override {
    auto in = ctx.in(kIn);
    const std::string cls = ctx.get(kClass);
    auto pass = [&] {
      ctx.metric("removed_instances", 0);
      ctx.metric("removed_points", 0);
      ctx.metric("fill_points", 0);
      ctx.out(kOut, in);
    };
    if (cls.empty()) return pass();
    const Cloud& cloud = *in->cloud;
    const bool fill = ctx.get(kFill);
    if (fill && !in->world_frame)
      throw Error("scene '" + in->id + "' is not in the world frame: fill needs z up with the support at z = 0 "
                  "(put scene.transform before scene.remove_objects, or set fill=false)");
    if (!in->instance.empty() && in->instance.size() != cloud.size())
      throw Error("scene '" + in->id + "' has " + std::to_string(in->instance.size()) + " instance ids for " +
                  std::to_string(cloud.size()) + " points");
    if (!in->removed_instance.empty() && in->removed_instance.size() != in->removed->size())
      throw Error("scene '" + in->id + "' has " + std::to_string(in->removed_instance.size()) +
                  " removed instance ids for " + std::to_string(in->removed->size()) + " removed points");

    const auto labels = in->labels_of(cls);
    auto is_cls = [&](uint32_t l) { return std::find(labels.begin(), labels.end(), l) != labels.end(); };
    std::size_t cls_points = 0;
    for (auto& p : cloud) cls_points += is_cls(p.label);
    if (cls_points == 0) {
      // Removed already (an earlier removal, or rooms scanned without it): what was asked
      // holds, so only a log line; a class the scene never had is worth a warning.
      const std::size_t gone = labels.empty() ? 0 : removed_of(*in, labels);
      const std::string msg = "scene '" + in->id + "' has no points of class '" + cls + "'" +
                              (gone ? " left (its removed points hold " + std::to_string(gone) + ")" : "") + ": passed through";
      if (gone) ctx.log(msg);
      else ctx.warn(msg);
      return pass();
    }

    instances::Options opt;
    opt.tolerance = ctx.get(kTolerance);
    auto all = instances::of_class(*in, cls, opt);
    std::vector<const instances::Instance*> present;
    std::vector<uint32_t> present_ids, gone_ids;
    for (auto& i : all) {
      (i.removed ? gone_ids : present_ids).push_back(i.id);
      if (!i.removed) present.push_back(&i);
    }

    // Which instances go.
    const std::string want = ctx.get(kInstances);
    std::vector<const instances::Instance*> sel;
    const bool everything = want.find_first_not_of(" \t,") == std::string::npos;
    if (everything) {
      sel = present;
    } else {
      std::set<uint32_t> ids;
      std::istringstream ss(want);
      std::string tok;
      while (std::getline(ss, tok, ',')) {
        auto b = tok.find_first_not_of(" \t"), e = tok.find_last_not_of(" \t");
        if (b == std::string::npos) continue;
        tok = tok.substr(b, e - b + 1);
        if (tok.find_first_not_of("0123456789") != std::string::npos || tok.size() > 9)
          throw Error("instances: '" + tok + "' is not an instance id (give 1-based ids like 1,3)");
        ids.insert(static_cast<uint32_t>(std::stoul(tok)));
      }
      std::vector<uint32_t> unknown;
      for (auto id : ids) {
        auto it = std::find_if(all.begin(), all.end(), [&](auto& i) { return i.id == id; });
        if (it == all.end()) unknown.push_back(id);
        else if (it->removed) ctx.warn("scene '" + in->id + "': instance " + std::to_string(id) + " of class '" + cls + "' was removed already");
        else sel.push_back(&*it);
      }
      if (!unknown.empty())
        throw Error("scene '" + in->id + "' has no instance " + join_ids(unknown) + " of class '" + cls +
                    "'; its instances are " + join_ids(present_ids) +
                    (gone_ids.empty() ? "" : " (already removed: " + join_ids(gone_ids) + ")"));
    }

    // Per cloud point: 0 = stays, else the id of the instance it leaves with.
    std::vector<uint32_t> leaves(cloud.size(), 0);
    for (auto* i : sel)
      for (auto k : i->index) leaves[k] = i->id;
    if (everything) {
      // Fragments too small to be instances still belong to the class: with every instance
      // going, none of its points may stay. Each goes with the instance whose centre is nearest.
      for (uint32_t k = 0; k < cloud.size(); ++k) {
        if (leaves[k] || !is_cls(cloud[k].label)) continue;
        double best = 1e300;
        for (auto* i : sel) {
          double ex = cloud[k].x - i->centre[0], ey = cloud[k].y - i->centre[1], ez = cloud[k].z - i->centre[2];
          double d = ex * ex + ey * ey + ez * ez;
          if (d < best) { best = d; leaves[k] = i->id; }
        }
      }
    }

    auto out = std::make_shared<Scene>(*in);
    const bool has_ids = !in->instance.empty();
    Cloud::Ptr kept(new Cloud), removed(new Cloud(*in->removed));
    kept->header = cloud.header;
    kept->sensor_origin_ = cloud.sensor_origin_;
    kept->sensor_orientation_ = cloud.sensor_orientation_;
    kept->reserve(cloud.size());
    std::vector<uint32_t> kept_ids, removed_ids = in->removed_instance;
    // removed_instance: the scan's ids when it has them; otherwise only when earlier entries
    // exist, numbered above them so a new object never merges with an old one.
    const bool track_removed = has_ids || !removed_ids.empty();
    if (has_ids && removed_ids.empty()) removed_ids.assign(in->removed->size(), 0);
    uint32_t base = 0;
    if (!has_ids)
      for (auto v : removed_ids) base = std::max(base, v);
    std::size_t n_removed = 0;
    for (uint32_t k = 0; k < cloud.size(); ++k) {
      if (!leaves[k]) {
        kept->push_back(cloud[k]);
        if (has_ids) kept_ids.push_back(in->instance[k]);
        continue;
      }
      removed->push_back(cloud[k]);
      ++n_removed;
      if (track_removed) removed_ids.push_back(has_ids ? in->instance[k] : base + leaves[k]);
    }

    std::size_t n_fill = 0;
    if (fill) {
      Cloud filled;
      const bool jitter = ctx.get(kJitter);
      for (auto* i : sel) fill_under(ctx, *in, *i, is_cls, *kept, jitter, filled);
      n_fill = filled.size();
      for (auto& p : filled) {
        kept->push_back(p);
        if (has_ids) kept_ids.push_back(0);
      }
    }
    kept->width = static_cast<uint32_t>(kept->size());
    kept->height = 1;
    kept->is_dense = cloud.is_dense;
    removed->width = static_cast<uint32_t>(removed->size());
    removed->height = 1;
    removed->is_dense = false;
    out->cloud = kept;
    out->instance = std::move(kept_ids);
    out->removed = removed;
    out->removed_instance = track_removed ? std::move(removed_ids) : std::vector<uint32_t>{};
    out->info.erase("organised");  // the kept points no longer form the sensor's image

    std::string note = cls + ": " + std::to_string(sel.size()) + (sel.size() == 1 ? " instance, " : " instances, ") +
                       with_commas(n_removed) + " points";
    if (!everything) note += " (ids " + join_ids([&] { std::vector<uint32_t> v; for (auto* i : sel) v.push_back(i->id); return v; }()) + ")";
    if (fill) note += "; fill " + with_commas(n_fill) + " points";
    auto& rec = out->info["removed_objects"];
    rec = rec.empty() ? note : rec + " | " + note;  // a second removal adds to the first
    ctx.info("removed_objects", note);
    ctx.metric("removed_instances", static_cast<double>(sel.size()));
    ctx.metric("removed_points", static_cast<double>(n_removed));
    ctx.metric("fill_points", static_cast<double>(n_fill));
    ctx.log("scene '" + in->id + "': removed " + note);
    ctx.out(kOut, out);
  }

 private:
  static std::size_t removed_of(const Scene& s, const std::vector<uint32_t>& labels) {
    std::size_t n = 0;
    for (auto& p : *s.removed) n += std::find(labels.begin(), labels.end(), p.label) != labels.end();
    return n;
  }

  // Plane points over the instance's footprint at the height of the surface it stood on,
  // appended to `filled`. `kept` is the scene without the removed objects.
  template <class IsCls>
  static void fill_under(Context& ctx, const Scene& s, const instances::Instance& obj, const IsCls& is_cls,
                         const Cloud& kept, bool jitter, Cloud& filled) {
    const float zmin = obj.lo[2];
    const std::string who = "scene '" + s.id + "': instance " + std::to_string(obj.id) + " of class '" + obj.cls + "'";
    // The footprint: the object's points seen from above.
    pcl::PointCloud<pcl::PointXYZ>::Ptr foot(new pcl::PointCloud<pcl::PointXYZ>);
    for (auto& p : obj.points) foot->push_back({p[0], p[1], 0.f});
    pcl::KdTreeFLANN<pcl::PointXYZ> foot_tree;
    foot_tree.setInputCloud(foot);
    auto near_xy = [&](float x, float y, float lo_x, float lo_y, float hi_x, float hi_y) {
      return x >= lo_x && x <= hi_x && y >= lo_y && y <= hi_y;
    };
    const float bx0 = obj.lo[0] - kRing, by0 = obj.lo[1] - kRing, bx1 = obj.hi[0] + kRing, by1 = obj.hi[1] + kRing;

    // The ring: remaining points beside the footprint and not above the object's bottom,
    // never of the removed class (another, kept instance of it is not a support).
    std::vector<uint32_t> ring;
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (uint32_t k = 0; k < kept.size(); ++k) {
      const auto& p = kept[k];
      if (!near_xy(p.x, p.y, bx0, by0, bx1, by1) || p.z >= zmin + kAbove || p.z < zmin - kBelow || is_cls(p.label))
        continue;
      if (foot_tree.nearestKSearch(pcl::PointXYZ(p.x, p.y, 0.f), 1, idx, d2) > 0 && d2[0] <= kRing * kRing)
        ring.push_back(k);
    }
    if (ring.size() < kMinSupport) {
      ctx.warn(who + " has no support surface below it (" + std::to_string(ring.size()) +
               " points within " + std::to_string(kBelow) + " m below its lowest point): not filled");
      return;
    }
    // Support height: the median z of the ring, then the median of the ring points within
    // kFlat of it. Medians, because the ring also holds stray points (mixed pixels at the
    // object's edge, a neighbour's base, a lower surface seen past an edge); a thin band that
    // spans the whole ring is a horizontal surface, anything else falls out of it.
    std::vector<float> z;
    for (auto k : ring) z.push_back(kept[k].z);
    const float h0 = median(z);
    pcl::PointCloud<pcl::PointXYZ>::Ptr sup(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<uint32_t> sup_at;
    z.clear();
    for (auto k : ring)
      if (std::fabs(kept[k].z - h0) <= kFlat) {
        sup->push_back({kept[k].x, kept[k].y, kept[k].z});
        sup_at.push_back(k);
        z.push_back(kept[k].z);
      }
    if (sup->size() < kMinSupport) {
      ctx.warn(who + ": the points below it do not form a horizontal surface: not filled");
      return;
    }
    const float h = median(z);
    // The support's own spread about h (sensor noise, a rough surface): 1.4826 MAD.
    std::vector<float> dev;
    for (float v : z) dev.push_back(std::fabs(v - h));
    const float spread = 1.4826f * median(dev);
    pcl::KdTreeFLANN<pcl::PointXYZ> sup_tree;
    sup_tree.setInputCloud(sup);
    // Local spacing: the median distance from a support point to its nearest neighbour.
    std::vector<float> nn;
    std::vector<int> idx2(2);
    std::vector<float> d22(2);
    std::size_t stride = std::max<std::size_t>(1, sup->size() / 4000);
    for (std::size_t k = 0; k < sup->size(); k += stride)
      if (sup_tree.nearestKSearch((*sup)[k], 2, idx2, d22) == 2) nn.push_back(std::sqrt(d22[1]));
    float step = nn.empty() ? 0.01f : std::clamp(median(nn), kMinSpacing, kMaxSpacing);

    // Footprint cells at that spacing, on a grid aligned to multiples of it, dilated by one
    // cell so the hole's rim (where the object's side met the support) is covered too.
    auto cell = [&](float x, float y) {
      return std::make_pair(static_cast<long long>(std::llround(x / step)), static_cast<long long>(std::llround(y / step)));
    };
    CellSet cells, covered;
    for (auto& p : obj.points) {
      auto c = cell(p[0], p[1]);
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy) cells.insert({c.first + dx, c.second + dy});
    }
    const Cloud* near_clouds[] = {&kept, &filled};
    for (const Cloud* c : near_clouds)
      for (auto& p : *c)
        if (near_xy(p.x, p.y, bx0, by0, bx1, by1) && std::fabs(p.z - h) <= kFlat) covered.insert(cell(p.x, p.y));
    std::vector<std::pair<long long, long long>> todo;
    for (auto& c : cells)
      if (!covered.count(c)) todo.push_back(c);
    std::sort(todo.begin(), todo.end());  // the set's order is not the same on every build
    std::size_t before = filled.size();
    for (auto& c : todo) {
      pcl::PointXYZRGBL q;
      q.x = static_cast<float>(c.first * step);
      q.y = static_cast<float>(c.second * step);
      q.z = h;
      if (jitter) {
        // From a hash of the cell and the instance: the same points on every run, no seed.
        uint64_t u = fmix64(static_cast<uint64_t>(c.first) * 0x9e3779b97f4a7c15ull ^ static_cast<uint64_t>(c.second) * 0xc2b2ae3d27d4eb4full ^ obj.id);
        auto unit = [&u] { u = fmix64(u + 0x9e3779b97f4a7c15ull); return (static_cast<double>(u >> 11) + 0.5) / 9007199254740992.0; };
        q.x += static_cast<float>((unit() - 0.5) * step);
        q.y += static_cast<float>((unit() - 0.5) * step);
        const double r = std::sqrt(-2 * std::log(unit())), t = 2 * M_PI * unit();  // Box-Muller
        q.z += static_cast<float>(spread * r * std::cos(t));
      }
      // Colour and label of the nearest support point: fill looks like the surface it patches.
      if (sup_tree.nearestKSearch(pcl::PointXYZ(q.x, q.y, q.z), 1, idx, d2) < 1) continue;
      const auto& src = kept[sup_at[static_cast<std::size_t>(idx[0])]];
      q.rgba = src.rgba;
      q.label = src.label;
      filled.push_back(q);
    }
    std::ostringstream m;
    m.precision(3);
    m << who << ": support at z = " << h << " m from " << sup->size() << " points (spread " << spread << " m), spacing "
      << step << " m, " << filled.size() - before << (jitter ? " jittered" : "") << " fill points";
    ctx.log(m.str());
  }
};

}  // namespace

CTX3D_PLUGIN("remove_objects", "1.0", RemoveObjects)
