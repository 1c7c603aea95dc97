// Room layouts for scene.synthesize: furniture and small objects as boxes and vertical
// cylinders in a world frame (z up, floor at z = 0, metres), placed by rules per place
// category with randomness. Every part carries its object instance and class.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace synth {

using V3 = std::array<double, 3>;

struct Part {
  enum Kind { Box, Cylinder } kind = Box;
  V3 lo{}, hi{};  // box: axis-aligned bounds; cylinder: bounding box of a vertical cylinder
  uint32_t object = 0;  // index into Layout::objects
};

struct Object {
  std::string cls;       // "trash bin", "desk", "wall", ...
  std::array<uint8_t, 3> rgb{{128, 128, 128}};
  bool removed = false;  // its context stays, the object does not (not scanned)
  V3 lo{{1e30, 1e30, 1e30}}, hi{{-1e30, -1e30, -1e30}};  // bounds of its parts
  V3 centre() const { return {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2}; }
};

struct Room {
  std::string place;
  V3 lo{}, hi{};  // interior bounds (floor at lo[2] = 0)
  std::vector<V3> viewpoints;  // where the scanning person stands (x, y; z = sensor height)
};

// Heights of furniture (metres), informed by the SUN RGB-D spatial statistics.
struct Heights {
  double table = 0.732, table_iqr = 0.109;   // table median_height_m, iqr
  double desk = 0.74, desk_iqr = 0.08;
  double chair = 0.827, chair_iqr = 0.127;   // whole chair
  double counter = 0.90, counter_iqr = 0.06;
  double cabinet = 0.90, cabinet_iqr = 0.25;
  double shelf = 1.80, shelf_iqr = 0.40;
  double sofa = 0.80, sofa_iqr = 0.10;
  // Read median_height_m / iqr_height_m per class from spatial_summary.csv; classes it
  // lacks keep the defaults above. Returns how many were read.
  int read(const std::string& spatial_csv);
};

struct Layout {
  std::vector<Room> rooms;
  std::vector<Object> objects;
  std::vector<Part> parts;
  uint32_t add_object(const std::string& cls, std::array<uint8_t, 3> rgb);
  void box(uint32_t obj, V3 lo, V3 hi);
  void cylinder(uint32_t obj, double cx, double cy, double z0, double r, double h);
};

// The place categories this generator knows.
const std::vector<std::string>& place_names();

// Placement styles: rule families that share no rule, so a model trained on one can be
// tested on rooms the generator never made for it (docs/synthetic.md).
//   walls: furniture against the walls; bins beside or under desks, beside counters and
//          toilets, in a conference room's corner, along a corridor's long walls; a mouse
//          right of the keyboard; a wiper on the whiteboard's ledge; no doors.
//   open:  doors; desks as islands in the room, a kitchen island with the sink, a
//          refrigerator, a wall-hung bathroom vanity; bins by doors, beside cabinets,
//          shelves, refrigerators and sofas, under tables and vanities; a mouse left of
//          the keyboard; telephones on cabinets and shelves; the wiper on the table.
//   fixtures: furniture against the walls as in walls, and fixtures neither other style has
//          (radiators, pilasters, benches, water coolers, printer stands, side tables, a
//          credenza under the whiteboard); bins only beside those fixtures; a mouse in front
//          of the keyboard; telephones on side tables; the wiper on the credenza.
enum class Style { Walls, Open, Fixtures };
const std::vector<std::string>& style_names();
Style style_from(const std::string& name);  // throws on an unknown name

// Adds one room of the given place with its interior at x0, y0 (walls around it). With an
// appliance_seed (not 0) the room also gets, from a stream of that seed, the objects that
// separate places: a refrigerator and a stove in a kitchen, a bathtub in a bathroom, a
// coat rack in a corridor or (sometimes) an office; everything else is the same room.
// With distractors > 0 it then gets that many tries at clutter of a trash bin's size (a
// box, a bag or a potted plant on the floor), from a stream of distractor_seed.
// shared_sizes: the room's width and depth come from one range for every place (4-6.5 m by
// 3-5 m) instead of its place's own, so size and shape no longer tell the place.
void make_room(Layout& L, const std::string& place, double x0, double y0, std::mt19937_64& rng, const Heights& h,
               Style style = Style::Walls, uint64_t appliance_seed = 0, int distractors = 0,
               uint64_t distractor_seed = 0, bool shared_sizes = false);

}  // namespace synth
