// scene.synthesize — scanned rooms with ground truth. Rooms of five place categories are
// laid out by rules (layout.cpp), then scanned by a simulated Kinect: Embree casts one ray
// per pixel (58 x 45 degrees, 0.5-4.5 m) from a trajectory of poses; depth noise grows with
// distance (sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m); returns go missing at grazing angles
// and in the projector's shadow (the IR projector sits 7.5 cm beside the camera); colours
// are per material with noise. The views are registered into one cloud and voxel-averaged
// like an RGBDSLAM map (or one partial view is kept), and the cloud is given in the sensor
// frame of the first pose with that pose in VIEWPOINT, so the transform stage has real work.
// Random numbers come from a hash of (seed, room, view, pixel): the output does not depend
// on the number of threads.
#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include <embree3/rtcore.h>
#include <omp.h>
#include <pcl/io/pcd_io.h>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
#include "export.hpp"
#include "layout.hpp"

using namespace ctx3d;
using synth::V3;

namespace {

// ---- deterministic per-pixel random numbers ---------------------------------------------
uint64_t splitmix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
// A stream of its own for room k of scene `index` (the style draw, appliances, distractors), apart
// from the layout's stream; `salt` tells the streams apart.
uint64_t room_hash(uint64_t seed, uint64_t salt, int index, int k) {
  return splitmix(seed ^ splitmix(salt + static_cast<uint64_t>(index) * 401ull + static_cast<uint64_t>(k)));
}
struct PixelRng {
  uint64_t s;
  double uniform() {  // (0, 1)
    s = splitmix(s);
    return (static_cast<double>(s >> 11) + 0.5) / 9007199254740992.0;
  }
  double normal() { return std::sqrt(-2 * std::log(uniform())) * std::cos(2 * M_PI * uniform()); }
};

// Kinect depth noise (axial), metres.
double sigma_z(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

struct Pose {
  V3 t;
  double R[9];  // world_from_sensor, row-major; columns: right, down, forward
};

Pose make_pose(const V3& p, double yaw, double pitch) {
  double f[3] = {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
  double r[3] = {std::sin(yaw), -std::cos(yaw), 0};
  double d[3] = {f[1] * r[2] - f[2] * r[1], f[2] * r[0] - f[0] * r[2], f[0] * r[1] - f[1] * r[0]};
  Pose P;
  P.t = p;
  for (int i = 0; i < 3; ++i) {
    P.R[i * 3 + 0] = r[i];
    P.R[i * 3 + 1] = d[i];
    P.R[i * 3 + 2] = f[i];
  }
  return P;
}

// ---- Embree scene of a layout -------------------------------------------------------------
struct Rays {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<uint32_t> object_of_geometry;
  std::string error;
  ~Rays() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

void on_embree_error(void* user, RTCError, const char* msg) { static_cast<Rays*>(user)->error = msg ? msg : "unknown"; }

void add_mesh(Rays& rays, const std::vector<float>& v, const std::vector<unsigned>& idx, uint32_t object) {
  RTCGeometry g = rtcNewGeometry(rays.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), v.size() / 3));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), idx.size() / 3));
  std::copy(v.begin(), v.end(), vb);
  std::copy(idx.begin(), idx.end(), ib);
  rtcCommitGeometry(g);
  unsigned id = rtcAttachGeometry(rays.scene, g);
  rtcReleaseGeometry(g);
  if (rays.object_of_geometry.size() <= id) rays.object_of_geometry.resize(id + 1);
  rays.object_of_geometry[id] = object;
}

// with_removed: the removed objects are built too (to scan them apart, into the removed points).
void build(Rays& rays, const synth::Layout& L, bool with_removed = false) {
  rays.device = rtcNewDevice(nullptr);
  if (!rays.device) throw Error("Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(rays.device, on_embree_error, &rays);
  rays.scene = rtcNewScene(rays.device);
  for (auto& p : L.parts) {
    if (L.objects[p.object].removed && !with_removed) continue;
    std::vector<float> v;
    std::vector<unsigned> idx;
    if (p.kind == synth::Part::Box) {
      for (int k = 0; k < 8; ++k) {
        v.push_back(static_cast<float>((k & 1) ? p.hi[0] : p.lo[0]));
        v.push_back(static_cast<float>((k & 2) ? p.hi[1] : p.lo[1]));
        v.push_back(static_cast<float>((k & 4) ? p.hi[2] : p.lo[2]));
      }
      const unsigned faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
      for (auto& f : faces) idx.insert(idx.end(), {f[0], f[1], f[2], f[0], f[2], f[3]});
    } else {  // a vertical cylinder: 24-sided prism with caps
      const int n = 24;
      double cx = (p.lo[0] + p.hi[0]) / 2, cy = (p.lo[1] + p.hi[1]) / 2, r = (p.hi[0] - p.lo[0]) / 2;
      for (int k = 0; k < n; ++k) {
        double a = 2 * M_PI * k / n;
        for (double z : {p.lo[2], p.hi[2]}) {
          v.push_back(static_cast<float>(cx + r * std::cos(a)));
          v.push_back(static_cast<float>(cy + r * std::sin(a)));
          v.push_back(static_cast<float>(z));
        }
      }
      unsigned bottom = 2 * n, top = 2 * n + 1;
      v.insert(v.end(), {static_cast<float>(cx), static_cast<float>(cy), static_cast<float>(p.lo[2]), static_cast<float>(cx),
                         static_cast<float>(cy), static_cast<float>(p.hi[2])});
      for (unsigned k = 0; k < n; ++k) {
        unsigned a0 = 2 * k, a1 = 2 * k + 1, b0 = 2 * ((k + 1) % n), b1 = b0 + 1;
        idx.insert(idx.end(), {a0, b0, b1, a0, b1, a1, bottom, b0, a0, top, a1, b1});
      }
    }
    add_mesh(rays, v, idx, p.object);
  }
  rtcCommitScene(rays.scene);
  if (!rays.error.empty()) throw Error("Embree: " + rays.error);
}

struct Hit {
  float x, y, z;
  uint8_t r, g, b;
  uint32_t label;
};

struct SensorModel {
  int width = 640, height = 480;
  double hfov = 58, vfov = 45, zmin = 0.5, zmax = 4.5, baseline = 0.075;
  double grazing_min = 0.08, grazing_full = 0.25;  // |cos incidence|: none below min, all above full
  double colour_noise = 6;
  bool noise = true;
};

// One view: a ray per pixel, returned in pixel order (deterministic for any thread count).
std::vector<Hit> scan_view(const Rays& rays, const synth::Layout& L, const Pose& P, const SensorModel& S, uint64_t seed,
                           int threads, std::size_t& shadowed, std::size_t& grazing) {
  double fx = (S.width / 2.0) / std::tan(S.hfov / 2 * M_PI / 180), fy = (S.height / 2.0) / std::tan(S.vfov / 2 * M_PI / 180);
  double cx = S.width / 2.0, cy = S.height / 2.0;
  std::vector<Hit> px(static_cast<std::size_t>(S.width) * S.height);
  std::vector<uint8_t> ok(px.size(), 0);
  std::size_t n_shadow = 0, n_grazing = 0;
  V3 proj{P.t[0] + S.baseline * P.R[0], P.t[1] + S.baseline * P.R[3], P.t[2] + S.baseline * P.R[6]};
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8) reduction(+ : n_shadow, n_grazing)
  for (int v = 0; v < S.height; ++v) {
    RTCIntersectContext ictx;
    rtcInitIntersectContext(&ictx);
    for (int u = 0; u < S.width; ++u) {
      std::size_t i = static_cast<std::size_t>(v) * S.width + u;
      double dc[3] = {(u + 0.5 - cx) / fx, (v + 0.5 - cy) / fy, 1.0};
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = P.R[k * 3] * dc[0] + P.R[k * 3 + 1] * dc[1] + P.R[k * 3 + 2] * dc[2];
      RTCRayHit rh;
      rh.ray.org_x = static_cast<float>(P.t[0]);
      rh.ray.org_y = static_cast<float>(P.t[1]);
      rh.ray.org_z = static_cast<float>(P.t[2]);
      rh.ray.dir_x = static_cast<float>(d[0]);
      rh.ray.dir_y = static_cast<float>(d[1]);
      rh.ray.dir_z = static_cast<float>(d[2]);
      rh.ray.tnear = 0.05f;
      rh.ray.tfar = static_cast<float>(S.zmax * 1.2);  // t is the depth z: the direction has z_cam = 1
      rh.ray.mask = 0xffffffffu;
      rh.ray.time = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(rays.scene, &ictx, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      double z = rh.ray.tfar;
      if (z < S.zmin || z > S.zmax) continue;
      PixelRng rng{splitmix(seed ^ (i * 0x9e3779b97f4a7c15ull))};
      double nrm[3] = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
      double nn = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
      double dn = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double cosi = std::fabs(nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2]) / (nn * dn);
      double keep = std::clamp((cosi - S.grazing_min) / (S.grazing_full - S.grazing_min), 0.0, 1.0);
      if (rng.uniform() >= keep) {
        ++n_grazing;
        continue;
      }
      double hit[3] = {P.t[0] + d[0] * z, P.t[1] + d[1] * z, P.t[2] + d[2] * z};
      // The projector must see the point too, or the Kinect has no pattern there.
      double s = (nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2]) > 0 ? -1 : 1;  // normal towards the sensor
      double o[3] = {hit[0] + s * 1e-3 * nrm[0] / nn, hit[1] + s * 1e-3 * nrm[1] / nn, hit[2] + s * 1e-3 * nrm[2] / nn};
      double to[3] = {proj[0] - o[0], proj[1] - o[1], proj[2] - o[2]};
      double len = std::sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
      RTCRay sr;
      sr.org_x = static_cast<float>(o[0]);
      sr.org_y = static_cast<float>(o[1]);
      sr.org_z = static_cast<float>(o[2]);
      sr.dir_x = static_cast<float>(to[0] / len);
      sr.dir_y = static_cast<float>(to[1] / len);
      sr.dir_z = static_cast<float>(to[2] / len);
      sr.tnear = 1e-3f;
      sr.tfar = static_cast<float>(len - 1e-3);
      sr.mask = 0xffffffffu;
      sr.time = 0;
      sr.flags = 0;
      rtcOccluded1(rays.scene, &ictx, &sr);
      if (sr.tfar < 0) {  // occluded: Embree sets tfar to -inf
        ++n_shadow;
        continue;
      }
      double zn = S.noise ? z + sigma_z(z) * rng.normal() : z;
      uint32_t obj = rays.object_of_geometry[rh.hit.geomID];
      const auto& c = L.objects[obj].rgb;
      auto ch = [&](uint8_t x) {
        return static_cast<uint8_t>(std::clamp(x + (S.noise ? S.colour_noise * rng.normal() : 0.0), 0.0, 255.0));
      };
      px[i] = {static_cast<float>(P.t[0] + d[0] * zn), static_cast<float>(P.t[1] + d[1] * zn),
               static_cast<float>(P.t[2] + d[2] * zn), ch(c[0]), ch(c[1]), ch(c[2]), obj + 1};
      ok[i] = 1;
    }
  }
  shadowed += n_shadow;
  grazing += n_grazing;
  std::vector<Hit> out;
  out.reserve(px.size());
  for (std::size_t i = 0; i < px.size(); ++i)
    if (ok[i]) out.push_back(px[i]);
  return out;
}

// Voxel averaging (an RGBDSLAM-like map): mean position and colour; the majority label.
std::vector<Hit> voxelise(const std::vector<Hit>& in, double leaf) {
  if (leaf <= 0) return in;
  struct Key {
    int64_t k;
    uint32_t label;
    uint32_t i;
  };
  std::vector<Key> keys(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    int64_t x = static_cast<int64_t>(std::floor(in[i].x / leaf)) + (1 << 20), y = static_cast<int64_t>(std::floor(in[i].y / leaf)) + (1 << 20),
            z = static_cast<int64_t>(std::floor(in[i].z / leaf)) + (1 << 20);
    keys[i] = {(x << 42) | (y << 21) | z, in[i].label, static_cast<uint32_t>(i)};
  }
  std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
    return a.k != b.k ? a.k < b.k : a.label != b.label ? a.label < b.label : a.i < b.i;
  });
  std::vector<Hit> out;
  for (std::size_t a = 0; a < keys.size();) {
    std::size_t b = a;
    while (b < keys.size() && keys[b].k == keys[a].k) ++b;
    double s[6] = {0, 0, 0, 0, 0, 0};
    uint32_t best = 0;
    std::size_t best_n = 0;
    for (std::size_t j = a; j < b;) {
      std::size_t e = j;
      while (e < b && keys[e].label == keys[j].label) ++e;
      if (e - j > best_n) best_n = e - j, best = keys[j].label;
      j = e;
    }
    for (std::size_t j = a; j < b; ++j) {
      const Hit& h = in[keys[j].i];
      s[0] += h.x, s[1] += h.y, s[2] += h.z, s[3] += h.r, s[4] += h.g, s[5] += h.b;
    }
    double n = static_cast<double>(b - a);
    out.push_back({static_cast<float>(s[0] / n), static_cast<float>(s[1] / n), static_cast<float>(s[2] / n),
                   static_cast<uint8_t>(std::lround(s[3] / n)), static_cast<uint8_t>(std::lround(s[4] / n)),
                   static_cast<uint8_t>(std::lround(s[5] / n)), best});
    a = b;
  }
  return out;
}

std::string fmt(double v) {
  std::ostringstream o;
  o << std::setprecision(7) << v;
  return o.str();
}

class Synthesize : public Stage {
 public:
  static constexpr Out<Scene> kScenes{"scenes"};
  static constexpr Par<int> kRooms{"rooms"};
  static constexpr Par<std::vector<std::string>> kPlaces{"places"};
  static constexpr Par<std::vector<std::string>> kStyles{"styles"};
  static constexpr Par<int> kRoomsPerScene{"rooms_per_scene"};
  static constexpr Par<long long> kSeed{"seed"};
  static constexpr Par<int> kFirst{"first"};
  static constexpr Par<int> kViews{"views"};
  static constexpr Par<int> kWidth{"width"};
  static constexpr Par<int> kHeight{"height"};
  static constexpr Par<double> kLeaf{"leaf"};
  static constexpr Par<bool> kRegister{"register"};
  static constexpr Par<bool> kNoise{"noise"};
  static constexpr Par<std::vector<std::string>> kRemove{"remove"};
  static constexpr Par<bool> kRemovedPoints{"removed_points"};
  static constexpr Par<bool> kAppliances{"appliances"};
  static constexpr Par<std::string> kRoomSizes{"room_sizes"};
  static constexpr Par<int> kDistractors{"distractors"};
  static constexpr Par<std::string> kKb{"kb"};
  static constexpr Par<std::string> kIdPrefix{"id_prefix"};
  static constexpr Par<bool> kWrite{"write"};
  static constexpr Par<std::string> kListFile{"list_file"};
  static constexpr Par<std::string> kExport{"export"};

  static StageSpec spec() {
    return StageSpec("scene.synthesize",
                     "Synthetic scanned rooms with per-point ground truth: rooms of five place categories with furniture "
                     "and objects, scanned by a simulated Kinect (Embree ray casting, depth noise, grazing and shadow "
                     "dropouts), registered and voxel-averaged; written as PCD files and a scene list too.")
        .many_output(kScenes, "one scene per room (or per multi-room floor), in the first pose's sensor frame")
        .param(Param::Int(kRooms, 5).range(1, 100000).describe("scenes to make"))
        .param(Param::List(kPlaces, "office,kitchen,bathroom,conference_room,corridor")
                   .elements_from(synth::place_names())
                   .describe("place categories, cycled over the scenes"))
        .param(Param::List(kStyles, "walls")
                   .elements_from(synth::style_names())
                   .describe("placement styles (walls, open, fixtures: rule families that share no rule for the target objects), one drawn per room"))
        .param(Param::Int(kRoomsPerScene, 1).range(1, 400).describe("rooms side by side in one scene (a multi-room floor)"))
        .param(Param::Int(kSeed, 1).range(0, 1e15).describe("the same seed gives the same scenes, byte for byte"))
        .param(Param::Int(kFirst, 0).range(0, 1e9).describe("index of the first scene (so sets made apart never repeat)"))
        .param(Param::Int(kViews, 12).range(1, 1000).describe("sensor poses per room"))
        .param(Param::Int(kWidth, 640).range(8, 4096).with_unit("px").describe("depth image width"))
        .param(Param::Int(kHeight, 480).range(8, 4096).with_unit("px").describe("depth image height"))
        .param(Param::Float(kLeaf, 0.02).with_unit("m").range(0, 1).describe("voxel of the registered map (0: keep every return)"))
        .param(Param::Bool(kRegister, true).describe("register every view into one map; false: the first view only, unaveraged"))
        .param(Param::Bool(kNoise, true).describe("depth and colour noise (false: exact returns, for tests)"))
        .param(Param::List(kRemove, "").describe("object classes left out of the scan; their centres go to an annotations file"))
        .param(Param::Bool(kRemovedPoints, false)
                   .describe("scan the removed objects too, apart, into the scene's removed points (labels kept), as "
                             "scene.remove_objects leaves them, but with nothing under or behind them missing from the scan"))
        .param(Param::Bool(kAppliances, false)
                   .describe("also place the objects that separate places (refrigerator, stove, bathtub, coat rack), "
                             "from their own random stream: every other object stays where it was"))
        .param(Param::Enum(kRoomSizes, "place", {"place", "shared"})
                   .describe("room width and depth: place (each place its own range: bathrooms small, corridors "
                             "long and narrow) or shared (one range, 4-6.5 m by 3-5 m, for every place: size and "
                             "shape then say nothing about the place)"))
        .param(Param::Int(kDistractors, 0).range(0, 50).with_unit("per room")
                   .describe("tries at clutter of a trash bin's size on the floor (box, bag, potted plant), half "
                             "against a wall, from their own random stream: every other object stays where it was"))
        .param(Param::Path(kKb, "").describe("SUN RGB-D statistics folder: furniture heights from spatial_summary.csv"))
        .param(Param::String(kIdPrefix, "room").describe("scene ids are <prefix>_<index>_<place>"))
        .param(Param::Bool(kWrite, true).describe("write scenes/<id>.pcd, sidecars and the scene list into the run folder"))
        .param(Param::String(kListFile, "scenes.txt").describe("name of the scene list in the run folder"))
        .param(Param::Enum(kExport, "none", {"none", "scannet", "s3dis"})
                   .describe("also write each room in a dataset's layout under export/ (scannet: a mesh of the room's "
                             "parts, scene%04d_00/; s3dis: the scan, Area_1/ROOM_N/), with the dataset's own names"));
  }

  // One room (or floor) from its index alone, with every setting copied in: a room can
  // then be made after run() has returned (Context::emit_later) just as inside it.
  struct Recipe {
    synth::Heights heights;
    std::vector<std::string> places, style_list, remove, files;
    std::vector<synth::Style> styles;
    SensorModel S;
    int n_scenes = 0, per = 1, views = 0, first = 0;
    bool reg = true;
    double leaf = 0;
    bool removed_points = false, appliances = false, shared_sizes = false;
    int distractors = 0;
    uint64_t seed = 0;
    std::string id_prefix;
    std::string id(int s) const {
      int index = first + s;
      std::ostringstream id;
      id << id_prefix << "_" << std::setw(3) << std::setfill('0') << index << "_"
         << (per == 1 ? places[index % places.size()] : "floor");
      return id.str();
    }
  };
  struct Room {
    std::shared_ptr<Scene> scene;
    synth::Layout L;
    std::vector<Hit> pts;
    Pose P0;
    std::string place, style_text, objects, removed;
    int index = 0, n_removed = 0;
    std::size_t returns = 0, shadowed = 0, grazing = 0, views = 0;
    double seconds = 0;
  };
  static Room make(const Recipe& R, int s, int threads, const std::function<void(double, double)>& progress) {
    const auto& heights = R.heights;
    const auto& places = R.places;
    const auto& style_list = R.style_list;
    const auto& styles = R.styles;
    const auto& remove = R.remove;
    const SensorModel& S = R.S;
    const int n_scenes = R.n_scenes, per = R.per, views = R.views, first = R.first;
    const bool reg = R.reg;
    const double leaf = R.leaf;
    const uint64_t seed = R.seed;
    auto t0 = std::chrono::steady_clock::now();
    int index = first + s;
    std::mt19937_64 rng(splitmix(seed * 1000003ull + static_cast<uint64_t>(index)));
    synth::Layout L;
    std::string place = places[index % places.size()];
    const std::string id = R.id(s);
    std::string style_text;
    for (int k = 0; k < per; ++k) {
      std::string pk = per == 1 ? place : places[(index * per + k) % places.size()];
      // The style comes from its own hash of (seed, scene, room), not from the layout's
      // stream, so a walls room is the same room whatever else the list holds.
      std::size_t si = styles.size() == 1 ? 0 : room_hash(seed, 0x57e1e5ull, index, k) % styles.size();
      // Appliances too draw from their own stream, so the room's other objects stay put.
      const uint64_t app = R.appliances ? room_hash(seed, 0xa991ull, index, k) | 1 : 0;
      const uint64_t dis = room_hash(seed, 0xd157ull, index, k) | 1;
      synth::make_room(L, pk, (k % 4) * 10.5, (k / 4) * 10.5, rng, heights, styles[si], app, R.distractors, dis,
                         R.shared_sizes);
      style_text += (k ? "," : "") + style_list[si];
    }
    for (auto& o : L.objects)
      if (std::find(remove.begin(), remove.end(), o.cls) != remove.end()) o.removed = true;
    Rays rays;
    build(rays, L);
    // The trajectory: turning on the spot at each standing point, looking down a little.
    std::vector<Pose> poses;
    for (auto& room : L.rooms) {
      int nv = std::max(1, views / static_cast<int>(room.viewpoints.size()));
      for (auto& vp : room.viewpoints)
        for (int k = 0; k < nv; ++k) {
          double yaw = 2 * M_PI * (k + 0.5 * std::uniform_real_distribution<double>(0, 1)(rng)) / nv;
          double pitch = -(k % 2 ? 40.0 : 18.0) * M_PI / 180;
          poses.push_back(make_pose({vp[0], vp[1], vp[2]}, yaw, pitch));
        }
    }
    if (!reg) poses.resize(1);
    std::vector<Hit> all;
    std::size_t shadowed = 0, grazing = 0;
    for (std::size_t v = 0; v < poses.size(); ++v) {
      if (progress) progress(static_cast<double>(s * poses.size() + v), static_cast<double>(n_scenes * poses.size()));
      auto h = scan_view(rays, L, poses[v], S, splitmix(seed ^ splitmix(index * 7919ull + v)), threads, shadowed, grazing);
      all.insert(all.end(), h.begin(), h.end());
    }
    std::size_t returns = all.size();
    auto pts = reg ? voxelise(all, leaf) : all;
    if (pts.empty()) throw Error("scene '" + id + "': the sensor saw nothing");
    // The removed objects as the same views would have seen them: the rooms scanned again
    // with them in (same poses, same per-pixel noise), keeping only the hits on them. They
    // are voxelised on their own, like the points scene.remove_objects would have cut out.
    std::vector<Hit> gone;
    if (R.removed_points && std::any_of(L.objects.begin(), L.objects.end(), [](auto& o) { return o.removed; })) {
      Rays with;
      build(with, L, true);
      std::size_t shadowed_with = 0, grazing_with = 0;
      for (std::size_t v = 0; v < poses.size(); ++v)
        for (auto& h : scan_view(with, L, poses[v], S, splitmix(seed ^ splitmix(index * 7919ull + v)), threads,
                                 shadowed_with, grazing_with))
          if (L.objects[h.label - 1].removed) gone.push_back(h);
      if (reg) gone = voxelise(gone, leaf);
    }
    // Into the first pose's sensor frame: p_s = R^T (p_w - t).
    const Pose& P0 = poses[0];
    auto scene = std::make_shared<Scene>();
    scene->id = id;
    scene->source = "scene.synthesize seed " + std::to_string(seed) + " index " + std::to_string(index);
    scene->room_type = per == 1 ? place : "";
    auto into_sensor = [&](const std::vector<Hit>& hits, Cloud& c) {
      c.reserve(hits.size());
      for (auto& h : hits) {
        double w[3] = {h.x - P0.t[0], h.y - P0.t[1], h.z - P0.t[2]};
        pcl::PointXYZRGBL q;
        q.x = static_cast<float>(P0.R[0] * w[0] + P0.R[3] * w[1] + P0.R[6] * w[2]);
        q.y = static_cast<float>(P0.R[1] * w[0] + P0.R[4] * w[1] + P0.R[7] * w[2]);
        q.z = static_cast<float>(P0.R[2] * w[0] + P0.R[5] * w[1] + P0.R[8] * w[2]);
        q.r = h.r, q.g = h.g, q.b = h.b, q.a = 255;
        q.label = h.label;
        c.push_back(q);
      }
      c.width = static_cast<uint32_t>(c.size());
      c.height = 1;
    };
    into_sensor(pts, *scene->cloud);
    into_sensor(gone, *scene->removed);
    scene->removed->is_dense = false;
    std::set<uint32_t> present;
    for (auto* c : {scene->cloud.get(), scene->removed.get()})
      for (auto& p : *c) present.insert(p.label);
    for (uint32_t k = 0; k < L.objects.size(); ++k)
      if (present.count(k + 1)) scene->classes[k + 1] = L.objects[k].cls;
    Mat4 vp = identity4();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) vp[r * 4 + c] = static_cast<float>(P0.R[r * 3 + c]);
      vp[r * 4 + 3] = static_cast<float>(P0.t[r]);
    }
    std::ostringstream vps;
    for (int k = 0; k < 16; ++k) vps << (k ? " " : "") << vp[k];
    scene->info["viewpoint"] = vps.str();
    scene->info["label_scheme"] = "synthetic";
    scene->info["style"] = style_text;
    scene->info["room_sizes"] = R.shared_sizes ? "shared" : "place";
    scene->info["views"] = std::to_string(poses.size());
    // Removed objects: their centres in the file frame, for scene.annotate.
    std::ostringstream removed;
    int n_removed = 0;
    auto to_sensor = [&](const V3& w) {
      double d[3] = {w[0] - P0.t[0], w[1] - P0.t[1], w[2] - P0.t[2]};
      return V3{P0.R[0] * d[0] + P0.R[3] * d[1] + P0.R[6] * d[2], P0.R[1] * d[0] + P0.R[4] * d[1] + P0.R[7] * d[2],
                P0.R[2] * d[0] + P0.R[5] * d[1] + P0.R[8] * d[2]};
    };
    std::ostringstream objects;
    // Centres in the file (sensor) frame; sizes, world centres and parts in the world frame.
    objects << "label,class,removed,x,y,z,size_x,size_y,size_z,world_x,world_y,world_z,points\n";
    std::map<uint32_t, std::size_t> count;
    for (auto& p : *scene->cloud) ++count[p.label];
    for (uint32_t k = 0; k < L.objects.size(); ++k) {
      auto& o = L.objects[k];
      auto c = to_sensor(o.centre());
      objects << k + 1 << "," << o.cls << "," << (o.removed ? 1 : 0) << "," << fmt(c[0]) << "," << fmt(c[1]) << "," << fmt(c[2])
              << "," << fmt(o.hi[0] - o.lo[0]) << "," << fmt(o.hi[1] - o.lo[1]) << "," << fmt(o.hi[2] - o.lo[2]) << ","
              << fmt(o.centre()[0]) << "," << fmt(o.centre()[1]) << "," << fmt(o.centre()[2]) << "," << count[k + 1] << "\n";
      if (o.removed) {
        double r = 0.5 * std::sqrt(std::pow(o.hi[0] - o.lo[0], 2) + std::pow(o.hi[1] - o.lo[1], 2) + std::pow(o.hi[2] - o.lo[2], 2)) + 0.02;
        removed << fmt(c[0]) << " " << fmt(c[1]) << " " << fmt(c[2]) << " " << o.cls << " " << fmt(r) << "\n";
        ++n_removed;
      }
    }
    if (n_removed) scene->info["annotations_text"] = removed.str();
    Room room;
    room.P0 = P0;
    room.scene = scene;
    room.L = std::move(L);
    room.pts = std::move(pts);
    room.place = place;
    room.style_text = style_text;
    room.objects = objects.str();
    room.removed = removed.str();
    room.index = index;
    room.n_removed = n_removed;
    room.returns = returns;
    room.shadowed = shadowed;
    room.grazing = grazing;
    room.views = poses.size();
    room.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return room;
  }

  void run(Context& ctx) override {
    synth::Heights heights;
    auto kb = ctx.get(kKb);
    if (!kb.empty()) {
      auto path = kb + "/spatial_summary.csv";
      if (!std::filesystem::exists(path)) throw Error("kb: no " + path);
      ctx.read_file(path);
      ctx.info("heights", std::to_string(heights.read(path)) + " furniture heights from " + path);
    }
    auto places = ctx.get(kPlaces);
    std::vector<synth::Style> styles;
    const auto style_list = ctx.get(kStyles);
    for (auto& n : style_list) {
      try {
        styles.push_back(synth::style_from(n));
      } catch (const std::exception& e) {
        throw Error(std::string("styles: ") + e.what());
      }
    }
    if (styles.empty()) throw Error("styles is empty: name walls, open or both");
    if (places.empty()) throw Error("places is empty");
    for (auto& p : places)
      if (std::find(synth::place_names().begin(), synth::place_names().end(), p) == synth::place_names().end())
        throw Error("unknown place category '" + p + "' (known: office, kitchen, bathroom, conference_room, corridor)");
    auto remove = ctx.get(kRemove);
    SensorModel S;
    S.width = ctx.get(kWidth);
    S.height = ctx.get(kHeight);
    S.noise = ctx.get(kNoise);
    int n_scenes = ctx.get(kRooms), per = ctx.get(kRoomsPerScene), views = ctx.get(kViews);
    int first = ctx.get(kFirst);
    bool reg = ctx.get(kRegister), write = ctx.get(kWrite);
    double leaf = ctx.get(kLeaf);
    uint64_t seed = static_cast<uint64_t>(ctx.get(kSeed));
    std::ostringstream list;
    list << "# scenes made by scene.synthesize (seed " << seed << ")\n";
    auto R = std::make_shared<Recipe>();
    R->heights = heights;
    R->places = places;
    R->style_list = style_list;
    R->styles = styles;
    R->remove = remove;
    R->S = S;
    R->n_scenes = n_scenes, R->per = per, R->views = views, R->first = first;
    R->reg = reg, R->leaf = leaf, R->seed = seed;
    R->removed_points = ctx.get(kRemovedPoints);
    R->appliances = ctx.get(kAppliances);
    R->shared_sizes = ctx.get(kRoomSizes) == "shared";
    R->distractors = ctx.get(kDistractors);
    R->id_prefix = ctx.get(kIdPrefix);
    if (!kb.empty()) R->files.push_back(kb + "/spatial_summary.csv");
    // Nothing to write: where every reader takes the rooms one at a time, each is made when
    // its first reader needs it (on one thread: two readers make two rooms at once).
    const bool later = !write && ctx.get(kExport) == "none" && ctx.emits_later(kScenes);
    for (int s = 0; s < n_scenes; ++s) {
      const std::string id = R->id(s);
      // Another shard's room (a --shard run): not made here. Each room has its own random
      // streams, so the others come out the same without it.
      if (!ctx.wanted(id)) continue;
      if (later) {
        ctx.emit_later(kScenes, id, [R, s]() -> DataPtr { return make(*R, s, 1, nullptr).scene; },
                       id + " (made when first read)", R->files, "index " + std::to_string(first + s));
        continue;
      }
      auto room = make(*R, s, ctx.threads(), [&](double done, double total) { ctx.progress(done, total); });
      auto& scene = room.scene;
      const auto& L = room.L;
      const auto& pts = room.pts;
      const Pose& P0 = room.P0;
      const std::string& place = room.place;
      const std::string& style_text = room.style_text;
      const int index = room.index, n_removed = room.n_removed;
      if (write) {
        std::string base = "scenes/" + scene->id;
        pcl::PointCloud<pcl::PointXYZRGBL> out = *scene->cloud;
        out.sensor_origin_ = Eigen::Vector4f(static_cast<float>(P0.t[0]), static_cast<float>(P0.t[1]), static_cast<float>(P0.t[2]), 0);
        Eigen::Matrix3f R;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = static_cast<float>(P0.R[r * 3 + c]);
        out.sensor_orientation_ = Eigen::Quaternionf(R).normalized();
        if (pcl::io::savePCDFileBinary(ctx.output_file(base + ".pcd"), out) != 0) throw Error("cannot write " + base + ".pcd");
        std::ofstream side(ctx.output_file(base + ".txt"));
        side << "scene_type " << (per == 1 ? place : "floor") << "\nsource scene.synthesize seed " << seed << " index " << index << "\n";
        side << "style " << style_text << "\n";
        for (auto& [label, cls] : scene->classes) side << "label " << label << " " << cls << "\n";
        std::ofstream(ctx.output_file(base + ".objects.csv")) << room.objects;
        std::ofstream parts(ctx.output_file(base + ".parts.csv"));  // the exact geometry, world frame
        parts << "label,kind,x0,y0,z0,x1,y1,z1\n";
        for (auto& p : L.parts)
          parts << p.object + 1 << "," << (p.kind == synth::Part::Box ? "box" : "cylinder") << "," << fmt(p.lo[0]) << ","
                << fmt(p.lo[1]) << "," << fmt(p.lo[2]) << "," << fmt(p.hi[0]) << "," << fmt(p.hi[1]) << "," << fmt(p.hi[2]) << "\n";
        list << base << ".pcd room=" << (per == 1 ? place : "floor");
        if (n_removed) {
          std::ofstream(ctx.output_file(base + ".removed.txt")) << "# x y z class radius (sensor frame): objects left out\n" << room.removed;
          list << " annotations=" << base << ".removed.txt";
        }
        list << "\n";
      }
      if (auto ex = ctx.get(kExport); ex != "none") {
        std::string dir = "export";
        auto path_for = [&](const std::string& rel) { return ctx.output_file(rel); };
        std::vector<std::string> written;
        if (ex == "scannet") {
          // A pose off the room's axes, undone by the files' axisAlignment (as in ScanNet).
          std::mt19937_64 erng(splitmix(seed ^ (0x5ca77e7ull + static_cast<uint64_t>(index))));
          std::uniform_real_distribution<double> U(-1, 1);
          char name[32];
          std::snprintf(name, sizeof name, "scene%04d_00", index);
          written = synth::export_scannet(path_for, dir, name, L, place, M_PI * U(erng), 3 * U(erng), 3 * U(erng));
          scene->info["exported"] = std::string("scannet ") + name;
        } else {
          std::vector<synth::ExportPoint> ep;
          ep.reserve(pts.size());
          for (auto& h : pts) ep.push_back({h.x, h.y, h.z, h.r, h.g, h.b, h.label});
          std::string room = synth::s3dis_room(place) + "_" + std::to_string(index + 1);
          written = synth::export_s3dis(path_for, dir + "/Area_1", room, L, ep, 0.8);
          scene->info["exported"] = "s3dis Area_1/" + room;
        }
        ctx.log(scene->id + ": exported " + std::to_string(written.size()) + " files (" + ex + ")");
      }
      ctx.metric(scene->id + ".points", static_cast<double>(scene->cloud->size()));
      if (R->removed_points) ctx.metric(scene->id + ".removed_points", static_cast<double>(scene->removed->size()));
      ctx.metric(scene->id + ".returns", static_cast<double>(room.returns));
      ctx.metric(scene->id + ".shadowed", static_cast<double>(room.shadowed));
      ctx.metric(scene->id + ".grazing_dropped", static_cast<double>(room.grazing));
      ctx.metric(scene->id + ".seconds", room.seconds);
      ctx.log(scene->id + ": " + std::to_string(scene->cloud->size()) + " points from " + std::to_string(room.views) + " views in " + fmt(room.seconds) + " s");
      ctx.out(kScenes, scene->id, scene);
    }
    if (write) std::ofstream(ctx.output_file(ctx.get(kListFile))) << list.str();
  }
};

}  // namespace

CTX3D_PLUGIN("synthesize", "1.0", Synthesize)
