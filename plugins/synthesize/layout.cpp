// Placement rules per place category and style (layout.hpp). Furniture stands in a local
// frame (u along the wall, v into the room, z up); small objects sit where people put
// them. Style walls: a mouse to the right of a keyboard, a bin on the floor beside or
// under a desk and beside a counter or toilet, a wiper on the whiteboard's ledge, a tap
// behind a sink. Style open shares none of the target objects' rules: doors, island desks
// and counters, bins by doors and tall furniture and under tables, a mouse on the left.
// Style fixtures shares the rules of neither: bins beside radiators, pilasters, benches,
// water coolers and printer stands, a mouse in front of the keyboard, telephones on side
// tables, the wiper on a credenza under the whiteboard.
// The walls style draws exactly the random numbers it drew before styles existed, so its
// rooms are unchanged byte for byte.
#include "layout.hpp"

#include "ctx3d/data.hpp"  // ctx3d::Error

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace synth {

namespace {

using RGB = std::array<uint8_t, 3>;
const RGB kFloor{{150, 130, 110}}, kWall{{225, 222, 210}}, kCeiling{{240, 240, 240}}, kWood{{165, 120, 75}},
    kLightWood{{200, 170, 120}}, kGreyMetal{{150, 150, 155}}, kSteel{{190, 192, 198}}, kBlack{{35, 35, 38}},
    kWhite{{245, 245, 245}}, kFabric{{60, 80, 130}}, kRed{{170, 40, 40}}, kTowel{{90, 150, 200}}, kCounter{{205, 200, 190}},
    kCeramic{{238, 238, 235}}, kGlass{{170, 190, 200}}, kBin{{60, 60, 60}}, kMug{{200, 60, 50}}, kPhone{{50, 50, 55}};

struct R {
  std::mt19937_64& g;
  double u(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
  bool chance(double p) { return u(0, 1) < p; }
  int i(int a, int b) { return std::uniform_int_distribution<int>(a, b)(g); }
  double normal(double m, double iqr, double lo, double hi) {
    return std::clamp(std::normal_distribution<double>(m, iqr / 1.349)(g), lo, hi);
  }
  RGB jitter(RGB c, int amount = 18) {
    RGB o;
    for (int k = 0; k < 3; ++k) o[k] = static_cast<uint8_t>(std::clamp(c[k] + i(-amount, amount), 0, 255));
    return o;
  }
};

// A wall-aligned frame: world(u, v) = o + u a + v n, with n pointing into the room.
struct Frame {
  double ox, oy, ax, ay, nx, ny;
  void world(double u, double v, double& x, double& y) const {
    x = ox + u * ax + v * nx;
    y = oy + u * ay + v * ny;
  }
};

struct Rect {
  double x0, y0, x1, y1;
  bool overlaps(const Rect& o, double gap) const {
    return x0 < o.x1 + gap && o.x0 < x1 + gap && y0 < o.y1 + gap && o.y0 < y1 + gap;
  }
};

struct Builder {
  Layout& L;
  Room& room;
  R& r;
  const Heights& h;
  std::vector<Rect> used;  // floor footprints taken
  bool open = false;       // Style::Open
  // Open style: where bins may go. Beside a door or a tall piece of furniture (its frame
  // and width along the wall), or under a table or vanity (a frame and a point in it).
  struct Side { Frame f; double w; };
  struct Under { Frame f; double u, v; };
  std::vector<Side> doors, tall;
  std::vector<Under> under;
  bool wiper_on_table = false;  // open style: the whiteboard's wiper lies on the table
  bool fixtures = false;        // Style::Fixtures
  std::vector<Side> fixture_sides;  // fixtures style: what bins stand beside (frame, width along the wall)

  double wall_length(int side) const {
    return side < 2 ? room.hi[0] - room.lo[0] : room.hi[1] - room.lo[1];
  }
  Frame frame(int side, double t) const {
    switch (side) {
      case 0: return {room.lo[0] + t, room.lo[1], 1, 0, 0, 1};   // south wall
      case 1: return {room.hi[0] - t, room.hi[1], -1, 0, 0, -1};  // north
      case 2: return {room.lo[0], room.hi[1] - t, 0, -1, 1, 0};   // west
      default: return {room.hi[0], room.lo[1] + t, 0, 1, -1, 0};  // east
    }
  }
  Frame centre_frame(double cx, double cy) const { return {cx, cy, 1, 0, 0, 1}; }
  void lbox(uint32_t obj, const Frame& f, double u0, double u1, double v0, double v1, double z0, double z1) {
    double xa, ya, xb, yb;
    f.world(u0, v0, xa, ya);
    f.world(u1, v1, xb, yb);
    L.box(obj, {std::min(xa, xb), std::min(ya, yb), z0}, {std::max(xa, xb), std::max(ya, yb), z1});
  }
  // Four square legs of edge `side` from the floor to `top`, their near corners at u0/u1
  // and v0/v1 of the frame (laid u-major: the order the scan draws them in).
  void legs(uint32_t obj, const Frame& f, double u0, double u1, double v0, double v1, double side, double top) {
    for (double u : {u0, u1})
      for (double v : {v0, v1}) lbox(obj, f, u, u + side, v, v + side, 0, top);
  }
  void lcyl(uint32_t obj, const Frame& f, double u, double v, double z0, double rad, double height) {
    double x, y;
    f.world(u, v, x, y);
    L.cylinder(obj, x, y, z0, rad, height);
  }
  Rect footprint(const Frame& f, double u0, double u1, double v0, double v1) const {
    double xa, ya, xb, yb;
    f.world(u0, v0, xa, ya);
    f.world(u1, v1, xb, yb);
    return {std::min(xa, xb), std::min(ya, yb), std::max(xa, xb), std::max(ya, yb)};
  }
  bool inside(const Rect& q) const {
    return q.x0 >= room.lo[0] - 1e-9 && q.y0 >= room.lo[1] - 1e-9 && q.x1 <= room.hi[0] + 1e-9 && q.y1 <= room.hi[1] + 1e-9;
  }
  bool take(const Rect& q, double gap = 0.05) {
    if (!inside(q)) return false;
    for (auto& o : used)
      if (q.overlaps(o, gap)) return false;
    used.push_back(q);
    return true;
  }
  // Finds a free place of width w (along the wall) and depth d on some wall.
  bool against_wall(double w, double d, Frame& f, int tries = 40, int side = -1, double clearance = 0.05) {
    for (int k = 0; k < tries; ++k) {
      int s = side >= 0 ? side : r.i(0, 3);
      double len = wall_length(s);
      if (len < w + 0.2) continue;
      double t = r.u(0.1, len - w - 0.1);
      Frame fr = frame(s, t);
      if (take(footprint(fr, 0, w, 0, d), clearance)) {
        f = fr;
        return true;
      }
    }
    return false;
  }

  // Finds a free place for a w x d island (u 0..w, v 0..d, a walkway of 0.5 behind it) at
  // least `margin` from every wall, facing one of the four axes.
  bool island(double w, double d, Frame& f, double margin = 0.45, int tries = 60) {
    static const double axes[4][4] = {{1, 0, 0, 1}, {-1, 0, 0, -1}, {0, -1, 1, 0}, {0, 1, -1, 0}};
    for (int k = 0; k < tries; ++k) {
      int o = r.i(0, 3);
      double ox = r.u(room.lo[0] + margin, room.hi[0] - margin), oy = r.u(room.lo[1] + margin, room.hi[1] - margin);
      Frame fr{ox, oy, axes[o][0], axes[o][1], axes[o][2], axes[o][3]};
      Rect q = footprint(fr, -0.1, w + 0.1, -0.5, d);
      if (q.x0 < room.lo[0] + margin || q.y0 < room.lo[1] + margin || q.x1 > room.hi[0] - margin || q.y1 > room.hi[1] - margin)
        continue;
      if (take(q, 0.2)) {
        f = fr;
        return true;
      }
    }
    return false;
  }

  // ---- furniture and objects ---------------------------------------------------------
  // A closed door in a wall (open style), with its swing kept free.
  void door(int side = -1) {
    Frame f;
    if (!against_wall(0.9, 0.8, f, 40, side, 0.05)) return;
    auto o = L.add_object("door", r.jitter(kWood, 30));
    lbox(o, f, 0, 0.9, 0, 0.04, 0, 2.05);
    auto fr = L.add_object("door frame", kWhite);
    lbox(fr, f, -0.06, 0, 0, 0.03, 0, 2.1);
    lbox(fr, f, 0.9, 0.96, 0, 0.03, 0, 2.1);
    lbox(fr, f, -0.06, 0.96, 0, 0.03, 2.05, 2.1);
    doors.push_back({f, 0.9});
  }
  // Open style: n bins by doors, beside tall furniture or under tables and vanities.
  int open_bins(int n) {
    int placed = 0;
    for (int k = 0; k < 16 && placed < n; ++k) {
      double pick = r.u(0, 1);
      if (!doors.empty() && pick < 0.4) {
        auto& d = doors[static_cast<std::size_t>(r.i(0, static_cast<int>(doors.size()) - 1))];
        placed += floor_bin(d.f, r.chance(0.5) ? -0.26 : d.w + 0.26, 0.22);
      } else if (!tall.empty() && pick < 0.75) {
        auto& t = tall[static_cast<std::size_t>(r.i(0, static_cast<int>(tall.size()) - 1))];
        placed += floor_bin(t.f, r.chance(0.5) ? -0.22 : t.w + 0.22, 0.2);
      } else if (!under.empty()) {
        std::size_t i = static_cast<std::size_t>(r.i(0, static_cast<int>(under.size()) - 1));
        trash_bin(under[i].f, under[i].u, under[i].v);
        under.erase(under.begin() + static_cast<long>(i));
        ++placed;
      }
    }
    return placed;
  }
  void refrigerator() {
    double w = r.u(0.6, 0.8), d = 0.68, height = r.u(1.7, 2.0);
    Frame f;
    // Fixtures style (an appliance, placed after the bins): not beside a bin, which is the
    // open style's rule.
    if (!against_wall(w, d + 0.1, f, 40, -1, fixtures ? 0.35 : 0.05)) return;
    auto o = L.add_object("refrigerator", r.jitter(kWhite, 12));
    lbox(o, f, 0, w, 0, d, 0, height);
    tall.push_back({f, w});
  }
  void shell(double height) {
    auto floor = L.add_object("floor", r.jitter(kFloor));
    auto wall_c = r.jitter(kWall, 10);
    double t = 0.1;
    V3 lo = room.lo, hi = room.hi;
    L.box(floor, {lo[0] - t, lo[1] - t, -0.05}, {hi[0] + t, hi[1] + t, 0});
    auto ceil = L.add_object("ceiling", kCeiling);
    L.box(ceil, {lo[0] - t, lo[1] - t, height}, {hi[0] + t, hi[1] + t, height + 0.05});
    for (int s = 0; s < 4; ++s) {
      auto w = L.add_object("wall", wall_c);
      if (s == 0) L.box(w, {lo[0] - t, lo[1] - t, 0}, {hi[0] + t, lo[1], height});
      if (s == 1) L.box(w, {lo[0] - t, hi[1], 0}, {hi[0] + t, hi[1] + t, height});
      if (s == 2) L.box(w, {lo[0] - t, lo[1], 0}, {lo[0], hi[1], height});
      if (s == 3) L.box(w, {hi[0], lo[1], 0}, {hi[0] + t, hi[1], height});
    }
  }
  void trash_bin(const Frame& f, double u, double v) {
    auto o = L.add_object("trash bin", r.jitter(kBin, 25));
    double rad = r.u(0.11, 0.16), height = r.u(0.28, 0.42);
    lcyl(o, f, u, v, 0, rad, height);
  }
  bool floor_bin(const Frame& f, double u, double v) {  // a bin at a floor spot if it is free
    double x, y;
    f.world(u, v, x, y);
    Rect q{x - 0.16, y - 0.16, x + 0.16, y + 0.16};
    if (!take(q, 0.01)) return false;
    trash_bin(f, u, v);
    return true;
  }
  void mug(const Frame& f, double u, double v, double z) {
    auto o = L.add_object("mug", r.jitter(kMug, 60));
    lcyl(o, f, u, v, z, 0.04, r.u(0.09, 0.11));
  }
  void telephone(const Frame& f, double u, double v, double z) {
    auto o = L.add_object("telephone", r.jitter(kPhone, 12));
    lbox(o, f, u - 0.1, u + 0.1, v - 0.09, v + 0.09, z, z + 0.06);
    lbox(o, f, u - 0.1, u + 0.1, v - 0.09, v - 0.04, z + 0.06, z + 0.1);  // the handset
  }
  void books(const Frame& f, double u, double v, double z, int n) {
    auto o = L.add_object("books", r.jitter(kRed, 70));
    double zz = z;
    for (int k = 0; k < n; ++k) {
      double th = r.u(0.02, 0.05);
      double du = r.u(-0.02, 0.02);
      lbox(o, f, u - 0.11 + du, u + 0.11 + du, v - 0.15, v + 0.15, zz, zz + th);
      zz += th;
    }
  }
  void chair(double cx, double cy, int facing) {  // facing: 0 +y, 1 -y, 2 +x, 3 -x
    auto o = L.add_object("chair", r.jitter(kFabric, 25));
    double s = 0.22, seat = h.chair * 0.55;
    Frame f = centre_frame(cx, cy);
    lbox(o, f, -s, s, -s, s, seat - 0.05, seat);
    for (int i = 0; i < 4; ++i) {
      double u = (i & 1) ? s - 0.03 : -s, v = (i & 2) ? s - 0.03 : -s;
      lbox(o, f, u, u + 0.03, v, v + 0.03, 0, seat - 0.05);
    }
    double bh = r.normal(h.chair, h.chair_iqr, 0.7, 1.05);
    if (facing == 0) lbox(o, f, -s, s, -s, -s + 0.04, seat, bh);
    if (facing == 1) lbox(o, f, -s, s, s - 0.04, s, seat, bh);
    if (facing == 2) lbox(o, f, -s, -s + 0.04, -s, s, seat, bh);
    if (facing == 3) lbox(o, f, s - 0.04, s, -s, s, seat, bh);
  }
  void desk_with_things(int& bins) {
    double w = r.u(1.2, 1.6), d = r.u(0.65, 0.8);
    Frame f;
    if (open ? !island(w, d + 0.5, f) : !against_wall(w, d + 0.5, f)) return;  // room for the chair in front
    double top = r.normal(h.desk, h.desk_iqr, 0.68, 0.8);
    auto desk = L.add_object("desk", r.jitter(kLightWood));
    lbox(desk, f, 0, w, 0, d, top - 0.03, top);
    lbox(desk, f, 0, 0.03, 0.03, d - 0.02, 0, top - 0.03);
    lbox(desk, f, w - 0.03, w, 0.03, d - 0.02, 0, top - 0.03);
    lbox(desk, f, 0.03, w - 0.03, 0.03, 0.05, 0.3, top - 0.03);
    double c = w / 2 + r.u(-0.15, 0.15);
    if (r.chance(0.9)) {
      auto m = L.add_object("monitor", kBlack);
      lbox(m, f, c - 0.1, c + 0.1, 0.1, 0.28, top, top + 0.02);
      lbox(m, f, c - 0.025, c + 0.025, 0.15, 0.19, top + 0.02, top + 0.14);
      lbox(m, f, c - 0.28, c + 0.28, 0.12, 0.16, top + 0.12, top + 0.47);
    }
    bool kb = r.chance(0.85);
    if (kb) {
      auto k = L.add_object("keyboard", r.jitter(kBlack, 10));
      lbox(k, f, c - 0.22, c + 0.22, 0.36, 0.51, top, top + 0.03);
      if (r.chance(0.85)) {  // walls: to the user's right (they face -v, so -u); open: left
        auto mo = L.add_object("computer mouse", r.jitter(kGreyMetal, 30));
        double gap = r.u(0.07, 0.14);
        double mv = r.u(0.37, 0.45);
        if (open) lbox(mo, f, c + 0.22 + gap, c + 0.22 + gap + 0.06, mv, mv + 0.1, top, top + 0.035);
        else if (fixtures) {  // in front of the keyboard, towards the user (desk depth >= 0.65)
          double du = (gap - 0.105) * 1.5, v0 = 0.52 + (mv - 0.37) * 0.25;
          lbox(mo, f, c - 0.03 + du, c + 0.03 + du, v0, v0 + 0.1, top, top + 0.035);
        } else lbox(mo, f, c - 0.22 - gap - 0.06, c - 0.22 - gap, mv, mv + 0.1, top, top + 0.035);
      }
    }
    bool left_corner = r.chance(0.5);
    if (r.chance(0.55) && !open && !fixtures) telephone(f, left_corner ? 0.18 : w - 0.18, 0.2, top);  // others: on furniture
    if (r.chance(0.5)) mug(f, left_corner ? w - r.u(0.1, 0.3) : r.u(0.1, 0.3), r.u(0.4, 0.6), top);
    if (r.chance(0.35)) books(f, left_corner ? w - 0.2 : 0.2, 0.25, top, r.i(1, 4));
    if (r.chance(0.85)) {
      double x, y;
      f.world(c, d + 0.3, x, y);
      int facing = f.nx > 0.5 ? 3 : f.nx < -0.5 ? 2 : f.ny > 0.5 ? 1 : 0;  // back to the room
      chair(x, y, facing);
    }
    if (open || fixtures) return;  // open: bins by doors and furniture (open_bins); fixtures: fixture_bins
    if (bins == 0 || r.chance(0.6)) {  // beside the desk, or under it
      double choice = r.u(0, 1);
      bool ok = false;
      if (choice < 0.35) ok = floor_bin(f, -0.2, 0.25);
      else if (choice < 0.7) ok = floor_bin(f, w + 0.2, 0.25);
      if (!ok) {
        trash_bin(f, r.chance(0.5) ? 0.25 : w - 0.25, 0.3);  // under the desk, between its panels
        ok = true;
      }
      bins += ok;
    }
  }
  void shelf() {
    double w = r.u(0.7, 1.0), d = 0.35, height = r.normal(h.shelf, h.shelf_iqr, 1.2, 2.2);
    Frame f;
    if (!against_wall(w, d, f)) return;
    auto o = L.add_object("shelf", r.jitter(kWood));
    lbox(o, f, 0, w, 0, 0.02, 0, height);
    lbox(o, f, 0, 0.02, 0, d, 0, height);
    lbox(o, f, w - 0.02, w, 0, d, 0, height);
    int n = std::max(3, static_cast<int>(height / 0.38));
    if (open) tall.push_back({f, w});
    int phone_board = open && r.chance(0.35) ? 1 : -1;  // open style: a telephone on the lowest board
    for (int k = 0; k <= n; ++k) {
      double z = k * (height - 0.02) / n;
      lbox(o, f, 0.02, w - 0.02, 0.02, d, z, z + 0.02);
      if (k == phone_board) {
        telephone(f, w / 2, d / 2, z + 0.02);
        continue;
      }
      if (k < n && k > 0 && r.chance(0.7)) {
        auto b = L.add_object("books", r.jitter(kRed, 80));
        double u = 0.04;
        while (u < w - 0.1) {
          double t = r.u(0.02, 0.06), bh = r.u(0.18, 0.3);
          if (r.chance(0.85)) lbox(b, f, u, u + t, 0.05, r.u(0.22, 0.3), z + 0.02, z + 0.02 + bh);
          u += t + 0.003;
        }
      }
    }
  }
  void cabinet() {
    double w = r.u(0.6, 1.2), d = r.u(0.4, 0.55), height = r.normal(h.cabinet, h.cabinet_iqr, 0.6, 1.3);
    Frame f;
    if (!against_wall(w, d, f)) return;
    auto o = L.add_object("cabinet", r.jitter(kGreyMetal, 20));
    lbox(o, f, 0, w, 0, d, 0, height);
    if (open) tall.push_back({f, w});
    if (r.chance(open ? 0.6 : 0.3) && !fixtures) telephone(f, w / 2, d / 2, height);  // fixtures: on side tables
    if (r.chance(0.3)) books(f, w / 3, d / 2, height, r.i(1, 3));
  }
  void whiteboard(bool wiper_likely) {
    double w = r.u(1.2, 2.4);
    Frame f;
    // Fixtures style: a credenza stands under the board, so its floor is reserved with it.
    if (!against_wall(w, fixtures ? 0.5 : 0.1, f, 40, -1, 0.02)) return;
    auto o = L.add_object("whiteboard", kWhite);
    lbox(o, f, 0, w, 0, 0.02, 0.9, 2.0);
    auto ledge = L.add_object("whiteboard ledge", kSteel);
    lbox(ledge, f, 0.05, w - 0.05, 0, 0.08, 0.86, 0.88);
    if (fixtures) {
      double cw = std::min(w - 0.2, r.u(1.0, 1.8)), top = r.u(0.7, 0.8);
      auto c = L.add_object("credenza", r.jitter(kWood, 20));
      lbox(c, f, 0.1, 0.1 + cw, 0.02, 0.47, 0, top);
      if (r.chance(wiper_likely ? 0.85 : 0.6)) {  // on the credenza, not the ledge
        auto wp = L.add_object("whiteboard wiper", r.jitter(kBlack, 30));
        double u = r.u(0.25, cw - 0.1), v = r.u(0.1, 0.35);
        lbox(wp, f, u, u + 0.13, v, v + 0.05, top, top + 0.04);
      }
      return;
    }
    if (r.chance(wiper_likely ? 0.85 : 0.6)) {
      if (open) {
        wiper_on_table = true;
        return;
      }
      auto wp = L.add_object("whiteboard wiper", r.jitter(kBlack, 30));
      double u = r.u(0.15, w - 0.3);
      lbox(wp, f, u, u + 0.13, 0.025, 0.075, 0.88, 0.92);
    }
  }
  // A floor-standing toilet at a wall frame (no random draws: the styles share it).
  void toilet_at(const Frame& f) {
    auto t = L.add_object("toilet", kCeramic);
    lbox(t, f, 0.05, 0.45, 0, 0.18, 0.38, 0.8);
    lcyl(t, f, 0.25, 0.45, 0, 0.19, 0.4);
  }
  // A floor-standing wash counter with its sink and mirror (no random draws).
  void wash_counter_at(const Frame& g, double len, double top) {
    auto c = L.add_object("counter", kCeramic);
    lbox(c, g, 0, len, 0, 0.5, 0, top);
    sink_and_tap(g, (len - 0.45) / 2, top, 0.5);
    auto m = L.add_object("mirror", kGlass);
    lbox(m, g, 0.05, len - 0.05, 0, 0.015, 1.15, 1.8);
  }
  // A kitchen counter along a wall: body and top (one draw, its colour).
  void kitchen_counter_at(const Frame& f, double len, double top) {
    auto c = L.add_object("counter", r.jitter(kCounter, 12));
    lbox(c, f, 0, len, 0, 0.6, 0, top - 0.04);
    lbox(c, f, 0, len, 0, 0.62, top - 0.04, top);
  }
  void sink_and_tap(const Frame& f, double s, double top, double depth) {
    auto sink = L.add_object("sink", kSteel);
    lbox(sink, f, s, s + 0.45, 0.12, depth - 0.08, top, top + 0.012);
    auto tap = L.add_object("tap", kSteel);
    lcyl(tap, f, s + 0.225, 0.07, top, 0.015, 0.26);
    lbox(tap, f, s + 0.21, s + 0.24, 0.055, 0.2, top + 0.23, top + 0.26);
  }
  void towel_on_wall() {
    Frame f;
    if (!against_wall(0.45, 0.05, f, 40, -1, 0.02)) return;
    auto t = L.add_object("towel", r.jitter(kTowel, 50));
    double z = r.u(0.9, 1.2);
    lbox(t, f, 0, 0.45, 0, 0.04, z, z + 0.55);
  }
  void table_with_chairs(double length, double width, int max_chairs, double p_chair) {
    double cx = (room.lo[0] + room.hi[0]) / 2 + r.u(-0.2, 0.2), cy = (room.lo[1] + room.hi[1]) / 2 + r.u(-0.2, 0.2);
    bool along_x = (room.hi[0] - room.lo[0]) >= (room.hi[1] - room.lo[1]);
    double lx = along_x ? length : width, ly = along_x ? width : length;
    Rect q{cx - lx / 2, cy - ly / 2, cx + lx / 2, cy + ly / 2};
    if (!take({q.x0 - 0.55, q.y0 - 0.55, q.x1 + 0.55, q.y1 + 0.55}, 0.0)) return;
    double top = r.normal(h.table, h.table_iqr, 0.7, 0.78);
    auto t = L.add_object("table", r.jitter(kWood));
    L.box(t, {q.x0, q.y0, top - 0.04}, {q.x1, q.y1, top});
    for (int i = 0; i < 4; ++i) {
      double x = (i & 1) ? q.x1 - 0.12 : q.x0 + 0.07, y = (i & 2) ? q.y1 - 0.12 : q.y0 + 0.07;
      L.box(t, {x, y, 0}, {x + 0.05, y + 0.05, top - 0.04});
    }
    int per_side = std::max(1, static_cast<int>(lx / 0.7));
    int placed = 0;
    for (int s = 0; s < 2 && placed < max_chairs; ++s)
      for (int k = 0; k < per_side && placed < max_chairs; ++k) {
        if (!r.chance(p_chair)) continue;
        double x = q.x0 + (k + 0.5) * lx / per_side;
        double y = s == 0 ? q.y0 - 0.3 : q.y1 + 0.3;
        chair(x, y, s == 0 ? 1 : 0);  // back away from the table
        ++placed;
      }
    Frame tf = centre_frame(cx, cy);
    return_top = top;
    table_frame = tf;
    table_half = {lx / 2, ly / 2};
  }
  double return_top = 0;
  Frame table_frame{0, 0, 1, 0, 0, 1};
  std::array<double, 2> table_half{{0, 0}};
  void on_table(const std::string& what, int n) {
    if (return_top <= 0) return;
    for (int k = 0; k < n; ++k) {
      double u = r.u(-table_half[0] + 0.15, table_half[0] - 0.15), v = r.u(-table_half[1] + 0.15, table_half[1] - 0.15);
      if (what == "mug") mug(table_frame, u, v, return_top);
      if (what == "telephone") telephone(table_frame, u, v, return_top);
      if (what == "books") books(table_frame, u, v, return_top, r.i(1, 3));
      if (what == "whiteboard wiper") {
        auto wp = L.add_object("whiteboard wiper", r.jitter(kBlack, 30));
        lbox(wp, table_frame, u - 0.065, u + 0.065, v - 0.025, v + 0.025, return_top, return_top + 0.04);
      }
    }
  }
  void corner_bin() {
    for (int k = 0; k < 8; ++k) {
      int c = r.i(0, 3);
      double x = (c & 1) ? room.hi[0] - 0.25 : room.lo[0] + 0.25, y = (c & 2) ? room.hi[1] - 0.25 : room.lo[1] + 0.25;
      if (floor_bin(centre_frame(x, y), 0, 0)) return;
    }
  }
  void sofa() {
    double w = r.u(1.5, 2.1), d = 0.85, height = r.normal(h.sofa, h.sofa_iqr, 0.7, 0.95);
    Frame f;
    if (!against_wall(w, d, f)) return;
    auto o = L.add_object("sofa", r.jitter(kFabric, 40));
    lbox(o, f, 0, w, 0, d, 0, 0.42);
    lbox(o, f, 0, w, 0, 0.2, 0.42, height);
    lbox(o, f, 0, 0.15, 0.2, d, 0.42, 0.62);
    lbox(o, f, w - 0.15, w, 0.2, d, 0.42, 0.62);
    if (open) tall.push_back({f, w});
  }

  // ---- fixtures (Style::Fixtures): what that style's bins stand beside -----------------
  // A panel radiator on a wall, raised off the floor on two feet; `towel` makes the taller,
  // narrower bathroom kind.
  void radiator(bool towel = false) {
    double w = towel ? r.u(0.45, 0.6) : r.u(0.8, 1.4), z0 = towel ? r.u(0.25, 0.4) : r.u(0.12, 0.18);
    double z1 = towel ? z0 + r.u(0.7, 1.0) : r.u(0.55, 0.7);
    Frame f;
    if (!against_wall(w, 0.12, f, 40, -1, 0.05)) return;
    auto o = L.add_object("radiator", r.jitter(kWhite, 8));
    lbox(o, f, 0, w, 0.03, 0.11, z0, z1);
    for (double u : {0.05, w - 0.09}) lbox(o, f, u, u + 0.04, 0, 0.06, 0, z0);
    fixture_sides.push_back({f, w});
  }
  // A pilaster: a column standing out of a wall, floor to ceiling.
  void pilaster() {
    double w = r.u(0.3, 0.45), d = r.u(0.25, 0.4);
    Frame f;
    if (!against_wall(w, d, f, 40, -1, 0.3)) return;
    auto o = L.add_object("pillar", r.jitter(kWall, 8));
    lbox(o, f, 0, w, 0, d, 0, room.hi[2]);
    fixture_sides.push_back({f, w});
  }
  // A bench against a wall: a slatted seat on four legs.
  void bench() {
    double w = r.u(1.2, 1.8), d = 0.4, seat = r.u(0.42, 0.48);
    Frame f;
    if (!against_wall(w, d, f)) return;
    auto o = L.add_object("bench", r.jitter(kWood, 25));
    lbox(o, f, 0, w, 0.02, d, seat - 0.04, seat);
    legs(o, f, 0.04, w - 0.08, 0.04, d - 0.06, 0.04, seat - 0.04);
    fixture_sides.push_back({f, w});
  }
  // A water cooler: a cabinet with a bottle upside down on top.
  void water_cooler() {
    Frame f;
    if (!against_wall(0.32, 0.34, f)) return;
    auto o = L.add_object("water cooler", r.jitter(kWhite, 10));
    double h0 = r.u(0.95, 1.05);
    lbox(o, f, 0, 0.32, 0.02, 0.34, 0, h0);
    lcyl(o, f, 0.16, 0.18, h0, 0.13, r.u(0.35, 0.45));
    fixture_sides.push_back({f, 0.32});
  }
  // A printer on a small stand.
  void printer_stand() {
    double w = r.u(0.55, 0.7), d = 0.5, top = r.u(0.6, 0.7);
    Frame f;
    if (!against_wall(w, d, f)) return;
    auto o = L.add_object("printer stand", r.jitter(kGreyMetal, 15));
    lbox(o, f, 0, w, 0, d, top - 0.03, top);
    lbox(o, f, 0, w, 0, d, 0.08, 0.1);  // a lower board
    legs(o, f, 0.0, w - 0.03, 0.0, d - 0.03, 0.03, top - 0.03);
    auto pr = L.add_object("printer", r.jitter(kBlack, 20));
    lbox(pr, f, (w - 0.45) / 2, (w + 0.45) / 2, 0.06, 0.44, top, top + r.u(0.2, 0.3));
    fixture_sides.push_back({f, w});
  }
  // A side table against a wall with a telephone on it (the fixtures style's telephones).
  void side_table(double p_phone) {
    double w = 0.45, top = r.u(0.55, 0.68);
    Frame f;
    if (!against_wall(w, w, f)) return;
    auto o = L.add_object("side table", r.jitter(kLightWood, 20));
    lbox(o, f, 0, w, 0, w, top - 0.03, top);
    legs(o, f, 0.02, w - 0.05, 0.02, w - 0.05, 0.03, top - 0.03);
    if (r.chance(p_phone)) telephone(f, w / 2, w / 2, top);
  }
  // Fixtures style: n bins, each beside a fixture (either end, against the wall), and never
  // within 0.3 m of what the other styles' bins stand beside or under, so a fixture that
  // happens to stand next to a desk or a toilet does not repeat their rules.
  bool near_other_rules(const Frame& f, double u, double v) const {
    static const std::set<std::string> anchors = {"desk",  "counter", "toilet", "cabinet", "shelf", "sofa",
                                                  "table", "refrigerator", "door", "door frame"};
    double x, y;
    f.world(u, v, x, y);
    for (auto& o : L.objects) {
      if (!anchors.count(o.cls)) continue;
      double gx = std::max({o.lo[0] - (x + 0.16), (x - 0.16) - o.hi[0], 0.0});
      double gy = std::max({o.lo[1] - (y + 0.16), (y - 0.16) - o.hi[1], 0.0});
      if (std::hypot(gx, gy) < 0.3) return true;
    }
    return false;
  }
  int fixture_bins(int n) {
    int placed = 0;
    for (int k = 0; k < 16 && placed < n && !fixture_sides.empty(); ++k) {
      auto& s = fixture_sides[static_cast<std::size_t>(r.i(0, static_cast<int>(fixture_sides.size()) - 1))];
      double u = r.chance(0.5) ? -0.22 : s.w + 0.22;
      if (near_other_rules(s.f, u, 0.2)) continue;
      placed += floor_bin(s.f, u, 0.2);
    }
    return placed;
  }

  // ---- appliances (make_room's `appliances`): objects that separate places ------------
  // A free-standing cooker: body, a dark hob with four burners, a back guard.
  void stove() {
    double w = r.u(0.5, 0.65), d = 0.6, top = r.normal(h.counter, h.counter_iqr, 0.85, 0.95);
    Frame f;
    if (!against_wall(w, d + 0.1, f)) return;
    auto o = L.add_object("stove", r.jitter(kWhite, 15));
    lbox(o, f, 0, w, 0, d, 0, top - 0.01);
    lbox(o, f, 0, w, 0, 0.05, top - 0.01, top + 0.14);  // back guard
    lbox(o, f, 0.02, w - 0.02, 0.07, d - 0.02, top - 0.01, top);  // hob
    for (int k = 0; k < 4; ++k) lcyl(o, f, w * (k % 2 ? 0.72 : 0.28), 0.07 + (d - 0.09) * (k / 2 ? 0.72 : 0.28), top, 0.07, 0.015);
  }
  // A bathtub: a basin of rims around a low inner floor.
  void bathtub() {
    double w = r.u(1.4, 1.7), d = r.u(0.7, 0.8), height = r.u(0.5, 0.6), t = 0.07;
    Frame f;
    if (!against_wall(w, d, f, 60)) return;
    auto o = L.add_object("bathtub", kCeramic);
    lbox(o, f, 0, w, 0, d, 0, 0.12);          // floor of the basin
    lbox(o, f, 0, w, 0, t, 0.12, height);      // rims
    lbox(o, f, 0, w, d - t, d, 0.12, height);
    lbox(o, f, 0, t, t, d - t, 0.12, height);
    lbox(o, f, w - t, w, t, d - t, 0.12, height);
  }
  // A coat rack: a pole on a round foot, four pegs near the top.
  void coat_rack() {
    Frame f;
    if (!against_wall(0.45, 0.45, f)) return;
    auto o = L.add_object("coat rack", r.jitter(kWood, 25));
    double height = r.u(1.65, 1.85);
    lcyl(o, f, 0.225, 0.225, 0, 0.2, 0.03);
    lcyl(o, f, 0.225, 0.225, 0.03, 0.022, height - 0.03);
    double z = height - 0.15;
    lbox(o, f, 0.225 - 0.16, 0.225 + 0.16, 0.21, 0.24, z, z + 0.025);
    lbox(o, f, 0.21, 0.24, 0.225 - 0.16, 0.225 + 0.16, z - 0.1, z - 0.075);
  }
  // ---- distractors (make_room's `distractors`): clutter of a trash bin's size ----------
  // Boxes, bags and potted plants on the floor: the size and height of a bin, and a plant
  // pot its shape, but no rule ties them to desks, counters or toilets. Half stand against
  // a wall (where bins stand too), half anywhere free, so neither "low, near a wall" nor
  // "a bin-sized thing on the floor" singles out the bin.
  bool floor_spot(double w, double d, Frame& f) {
    if (r.chance(0.5) && against_wall(w, d, f, 30, -1, 0.02)) return true;
    for (int k = 0; k < 40; ++k) {
      double x = r.u(room.lo[0] + 0.05, room.hi[0] - w - 0.05), y = r.u(room.lo[1] + 0.05, room.hi[1] - d - 0.05);
      Frame fr = centre_frame(x, y);
      if (take(footprint(fr, 0, w, 0, d), 0.05)) {
        f = fr;
        return true;
      }
    }
    return false;
  }
  void cardboard_box() {
    double w = r.u(0.25, 0.45), d = r.u(0.2, 0.4), height = r.u(0.2, 0.45);
    Frame f;
    if (!floor_spot(w, d, f)) return;
    auto o = L.add_object("box", r.jitter(kLightWood, 30));
    lbox(o, f, 0, w, 0, d, 0, height);
    if (r.chance(0.5)) lbox(o, f, 0, w, 0, 0.01, height, height + d * 0.6);  // an open flap
  }
  void bag() {
    double w = r.u(0.3, 0.45), d = r.u(0.15, 0.25), height = r.u(0.28, 0.42);
    Frame f;
    if (!floor_spot(w, d, f)) return;
    auto o = L.add_object("bag", r.jitter(kFabric, 60));
    lbox(o, f, 0, w, 0, d, 0, height - 0.04);
    lbox(o, f, 0.03, w - 0.03, 0.02, d - 0.02, height - 0.04, height);  // the soft top
    for (double u : {0.25 * w, 0.75 * w - 0.02}) lbox(o, f, u, u + 0.02, d / 2 - 0.01, d / 2 + 0.01, height, height + 0.12);
  }
  void plant() {
    double rad = r.u(0.1, 0.16), pot = r.u(0.2, 0.35), top = pot + r.u(0.25, 0.6);
    Frame f;
    if (!floor_spot(2 * rad + 0.1, 2 * rad + 0.1, f)) return;
    auto o = L.add_object("plant", r.jitter(kRed, 30));  // a terracotta pot
    double c = rad + 0.05;
    lcyl(o, f, c, c, 0, rad, pot);
    // Foliage: stacked discs, widest in the middle.
    int n = 4;
    for (int k = 0; k < n; ++k) {
      double z0 = pot + (top - pot) * k / n, t = (k + 0.5) / n;
      lcyl(o, f, c + r.u(-0.03, 0.03), c + r.u(-0.03, 0.03), z0, (rad + 0.05) * (0.6 + 0.8 * t * (1 - t)), (top - pot) / n);
    }
  }
  void distractors(int n) {
    for (int k = 0; k < n; ++k) {
      int kind = r.i(0, 2);
      if (kind == 0) cardboard_box();
      else if (kind == 1) bag();
      else plant();
    }
  }
  // Appliances per place, drawn from their own stream after the room's furniture, so the
  // rest of the room is the same with or without them.
  void appliances(const std::string& place) {
    if (place == "kitchen") {
      if (!open) refrigerator();  // the open style's kitchens have one already
      if (r.chance(0.85)) stove();
    } else if (place == "bathroom") {
      if (r.chance(0.6)) bathtub();
    } else if (place == "corridor") {
      if (r.chance(0.7)) coat_rack();
    } else if (place == "office") {
      if (r.chance(0.2)) coat_rack();
    }
  }
};

}  // namespace

int Heights::read(const std::string& path) {
  std::ifstream in(path);
  if (!in) return 0;
  std::string line;
  std::getline(in, line);  // header
  int got = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) c.push_back(cell);
    if (c.size() < 11) continue;
    double med, iqr;
    try {
      med = std::stod(c[9]);
      iqr = std::stod(c[10]);
    } catch (...) {
      continue;
    }
    if (!(med > 0.1 && med < 3) || !(iqr >= 0 && iqr < 2)) continue;
    const std::string& k = c[0];
    if (k == "table") table = med, table_iqr = iqr, ++got;
    else if (k == "desk") desk = med, desk_iqr = iqr, ++got;
    else if (k == "chair") chair = med, chair_iqr = iqr, ++got;
    else if (k == "counter") counter = med, counter_iqr = iqr, ++got;
    else if (k == "cabinet") cabinet = med, cabinet_iqr = iqr, ++got;
    else if (k == "shelf") shelf = med, shelf_iqr = iqr, ++got;
    else if (k == "sofa") sofa = med, sofa_iqr = iqr, ++got;
  }
  return got;
}

uint32_t Layout::add_object(const std::string& cls, std::array<uint8_t, 3> rgb) {
  objects.push_back({cls, rgb});
  return static_cast<uint32_t>(objects.size() - 1);
}
void Layout::box(uint32_t obj, V3 lo, V3 hi) {
  Part p;
  p.kind = Part::Box;
  p.lo = lo;
  p.hi = hi;
  p.object = obj;
  parts.push_back(p);
  auto& o = objects[obj];
  for (int k = 0; k < 3; ++k) o.lo[k] = std::min(o.lo[k], lo[k]), o.hi[k] = std::max(o.hi[k], hi[k]);
}
void Layout::cylinder(uint32_t obj, double cx, double cy, double z0, double r, double h) {
  box(obj, {cx - r, cy - r, z0}, {cx + r, cy + r, z0 + h});
  parts.back().kind = Part::Cylinder;
}

const std::vector<std::string>& style_names() {
  static const std::vector<std::string> names = {"walls", "open", "fixtures"};
  return names;
}

Style style_from(const std::string& name) {
  if (name == "walls") return Style::Walls;
  if (name == "open") return Style::Open;
  if (name == "fixtures") return Style::Fixtures;
  throw ctx3d::Error("unknown placement style '" + name + "' (walls, open, fixtures)");
}

const std::vector<std::string>& place_names() {
  static const std::vector<std::string> names = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  return names;
}

// The open style's rooms: the same furniture kinds and sizes, none of the walls style's
// rules for the target objects.
void make_open_room(Builder& b, Layout& L, const std::string& place, double W, double D, R& r, const Heights& h) {
  if (place == "office") {
    b.door();
    int desks = r.i(1, 3), bins = 0;
    for (int k = 0; k < desks; ++k) b.desk_with_things(bins);
    if (r.chance(0.7)) b.shelf();
    if (r.chance(0.6)) b.cabinet();
    if (r.chance(0.25)) b.whiteboard(false);
    b.open_bins(r.i(1, 2));
  } else if (place == "kitchen") {
    b.door();
    double len = std::min(r.u(1.4, 2.2), std::max(W, D) - 1.8), dep = 0.9;
    double top = r.normal(h.counter, h.counter_iqr, 0.85, 0.95);
    Frame f;
    if (len > 0.9 && b.island(len, dep, f, 0.7)) {
      auto c = L.add_object("counter", r.jitter(kCounter, 12));
      b.lbox(c, f, 0, len, 0, dep, 0, top - 0.04);
      b.lbox(c, f, -0.02, len + 0.02, -0.02, dep + 0.02, top - 0.04, top);
      b.sink_and_tap(f, r.u(0.1, len - 0.55), top, dep);
      if (r.chance(0.6)) b.mug(f, r.u(0.1, len - 0.1), r.u(0.5, dep - 0.1), top);
    }
    b.refrigerator();
    if (r.chance(0.5)) b.cabinet();
    if (r.chance(0.5)) b.shelf();
    if (r.chance(0.9)) b.open_bins(1);
  } else if (place == "bathroom") {
    b.door();
    Frame f;
    if (b.against_wall(0.5, 0.75, f)) {
      b.toilet_at(f);
    }
    double len = r.u(0.7, 1.2), top = r.normal(h.counter, h.counter_iqr, 0.8, 0.92) - 0.05;
    Frame g;
    if (b.against_wall(len, 0.5 + 0.1, g)) {  // a wall-hung vanity: open below
      auto c = L.add_object("counter", kCeramic);
      b.lbox(c, g, 0, len, 0, 0.5, top - 0.15, top);
      b.sink_and_tap(g, (len - 0.45) / 2, top, 0.5);
      auto m = L.add_object("mirror", kGlass);
      b.lbox(m, g, 0.05, len - 0.05, 0, 0.015, 1.15, 1.8);
      b.under.push_back({g, len / 2, 0.24});
    }
    if (r.chance(0.9)) b.towel_on_wall();
    if (r.chance(0.85)) b.open_bins(1);
  } else if (place == "conference_room") {
    b.door();
    b.table_with_chairs(r.u(2.4, std::min(4.0, std::max(W, D) - 1.6)), r.u(1.0, 1.4), 10, 0.8);
    if (b.return_top > 0) b.under.push_back({b.table_frame, r.u(-0.3, 0.3) * b.table_half[0], 0});
    if (r.chance(0.8)) b.cabinet();
    if (r.chance(0.6)) b.on_table("mug", r.i(1, 4));
    if (r.chance(0.9)) b.whiteboard(true);
    if (b.wiper_on_table) b.on_table("whiteboard wiper", 1);
    if (r.chance(0.75)) b.open_bins(1);
  } else {  // corridor: doors on the long walls
    int nd = r.i(1, 2);
    for (int k = 0; k < nd; ++k) b.door(r.chance(0.5) ? 0 : 1);
    if (r.chance(0.35)) b.whiteboard(false);
    if (r.chance(0.6)) b.cabinet();
    if (r.chance(0.4)) b.sofa();
    if (r.chance(0.8)) b.open_bins(r.i(1, 2));
  }
}

// The fixtures style's rooms: furniture against the walls as in walls, fixtures neither
// other style has, and the target objects only where the fixtures rules put them.
void make_fixtures_room(Builder& b, Layout& L, const std::string& place, double W, double D, R& r, const Heights& h) {
  if (place == "office") {
    int desks = r.i(1, 3), bins = 0;
    for (int k = 0; k < desks; ++k) b.desk_with_things(bins);
    int rads = r.i(1, 2);
    for (int k = 0; k < rads; ++k) b.radiator();
    if (r.chance(0.7)) b.printer_stand();
    if (r.chance(0.6)) b.side_table(0.8);
    if (r.chance(0.6)) b.shelf();
    if (r.chance(0.5)) b.cabinet();
    if (r.chance(0.35)) b.pilaster();
    if (r.chance(0.25)) b.water_cooler();
    if (r.chance(0.2)) b.whiteboard(false);
    b.fixture_bins(r.i(1, 2));
  } else if (place == "kitchen") {
    double len = std::min(r.u(2, 3.5), std::max(W, D) - 0.4), top = r.normal(h.counter, h.counter_iqr, 0.85, 0.95);
    Frame f;
    int side = W >= D ? (r.chance(0.5) ? 0 : 1) : (r.chance(0.5) ? 2 : 3);
    if (b.against_wall(len, 0.62 + 0.1, f, 40, side)) {
      b.kitchen_counter_at(f, len, top);
      b.sink_and_tap(f, r.u(0.3, len - 0.8), top, 0.62);
      auto up = L.add_object("cabinet", r.jitter(kCounter, 12));
      b.lbox(up, f, 0, len, 0, 0.35, 1.45, 2.15);
      if (r.chance(0.6)) b.mug(f, r.u(0.1, len - 0.1), r.u(0.15, 0.45), top);
    }
    if (r.chance(0.8)) {
      b.table_with_chairs(r.u(1.0, 1.6), r.u(0.7, 0.9), 4, 0.7);
      if (r.chance(0.6)) b.on_table("mug", r.i(1, 3));
    }
    if (r.chance(0.9)) b.radiator();
    if (r.chance(0.35)) b.bench();
    if (r.chance(0.3)) b.pilaster();
    if (r.chance(0.3)) b.side_table(0.5);
    if (r.chance(0.9)) b.fixture_bins(1);
  } else if (place == "bathroom") {
    Frame f;
    if (b.against_wall(0.5, 0.75, f)) {
      b.toilet_at(f);
    }
    double len = r.u(0.6, 1.2), top = r.normal(h.counter, h.counter_iqr, 0.8, 0.92) - 0.05;
    Frame g;
    if (b.against_wall(len, 0.5 + 0.1, g)) {
      b.wash_counter_at(g, len, top);
    }
    b.radiator(true);
    if (r.chance(0.5)) b.radiator();
    if (r.chance(0.85)) b.fixture_bins(1);
  } else if (place == "conference_room") {
    b.table_with_chairs(r.u(2.4, std::min(4.0, std::max(W, D) - 1.6)), r.u(1.0, 1.4), 10, 0.8);
    if (r.chance(0.6)) b.on_table("mug", r.i(1, 4));
    if (r.chance(0.9)) b.whiteboard(true);
    if (r.chance(0.8)) b.side_table(0.85);
    int rads = r.i(1, 2);
    for (int k = 0; k < rads; ++k) b.radiator();
    if (r.chance(0.3)) b.bench();
    if (r.chance(0.3)) b.pilaster();
    if (r.chance(0.75)) b.fixture_bins(1);
  } else {  // corridor
    int benches = r.i(1, 2);
    for (int k = 0; k < benches; ++k) b.bench();
    if (r.chance(0.6)) b.water_cooler();
    if (r.chance(0.7)) b.radiator();
    if (r.chance(0.4)) b.pilaster();
    if (r.chance(0.3)) b.whiteboard(false);
    if (r.chance(0.8)) b.fixture_bins(r.i(1, 2));
  }
}

void make_room(Layout& L, const std::string& place, double x0, double y0, std::mt19937_64& rng, const Heights& h,
               Style style, uint64_t appliance_seed, int distractors, uint64_t distractor_seed, bool shared_sizes) {
  R r{rng};
  double W, D;
  // Shared sizes: one range for every place, drawn with the same two draws, so the room's
  // size and shape say nothing about its place and the rest of its stream is unchanged.
  // W >= 4 keeps a conference table's length range (2.4 m up to W - 1.6) non-empty.
  if (shared_sizes) {
    if (std::find(place_names().begin(), place_names().end(), place) == place_names().end())
      throw ctx3d::Error("unknown place category '" + place + "'");
    W = r.u(4.0, 6.5), D = r.u(3.0, 5.0);
  } else if (place == "office") W = r.u(3.8, 6), D = r.u(3.2, 5);
  else if (place == "kitchen") W = r.u(3.5, 5), D = r.u(3, 4.5);
  else if (place == "bathroom") W = r.u(2.2, 3.2), D = r.u(1.9, 3);
  else if (place == "conference_room") W = r.u(5, 7.5), D = r.u(4, 5.5);
  else if (place == "corridor") W = r.u(6, 9), D = r.u(1.8, 2.4);
  else throw ctx3d::Error("unknown place category '" + place + "'");
  double H = r.u(2.6, 3.0);
  Room room;
  room.place = place;
  room.lo = {x0, y0, 0};
  room.hi = {x0 + W, y0 + D, H};
  L.rooms.push_back(room);
  Builder b{L, L.rooms.back(), r, h, {}};
  b.open = style == Style::Open;
  b.fixtures = style == Style::Fixtures;
  b.shell(H);
  int bins = 0;
  if (b.open) {
    make_open_room(b, L, place, W, D, r, h);
  } else if (b.fixtures) {
    make_fixtures_room(b, L, place, W, D, r, h);
  } else if (place == "office") {
    int desks = r.i(1, 3);
    for (int k = 0; k < desks; ++k) b.desk_with_things(bins);
    if (r.chance(0.7)) b.shelf();
    if (r.chance(0.6)) b.cabinet();
    if (r.chance(0.25)) b.whiteboard(false);
  } else if (place == "kitchen") {
    double len = std::min(r.u(2, 3.5), std::max(W, D) - 0.4), top = r.normal(h.counter, h.counter_iqr, 0.85, 0.95);
    Frame f;
    int side = W >= D ? (r.chance(0.5) ? 0 : 1) : (r.chance(0.5) ? 2 : 3);
    if (b.against_wall(len, 0.62 + 0.1, f, 40, side)) {
      b.kitchen_counter_at(f, len, top);
      double s = r.u(0.3, len - 0.8);
      b.sink_and_tap(f, s, top, 0.62);
      auto up = L.add_object("cabinet", r.jitter(kCounter, 12));
      b.lbox(up, f, 0, len, 0, 0.35, 1.45, 2.15);
      if (r.chance(0.7)) {
        auto t = L.add_object("towel", r.jitter(kTowel, 50));
        double u = s + r.u(-0.2, 0.5);
        b.lbox(t, f, u, u + 0.3, 0.62, 0.64, top - 0.45, top - 0.06);
      }
      if (r.chance(0.9)) {
        bool ok = b.floor_bin(f, r.chance(0.5) ? -0.22 : len + 0.22, 0.3);
        if (!ok) ok = b.floor_bin(f, len + 0.22, 0.3) || b.floor_bin(f, -0.22, 0.3);
        bins += ok;
      }
      if (r.chance(0.6)) b.mug(f, r.u(0.1, len - 0.1), r.u(0.15, 0.45), top);
      if (r.chance(0.15)) b.telephone(f, r.u(0.2, len - 0.2), 0.3, top);
    }
    if (r.chance(0.8)) {
      b.table_with_chairs(r.u(1.0, 1.6), r.u(0.7, 0.9), 4, 0.7);
      if (r.chance(0.6)) b.on_table("mug", r.i(1, 3));
      if (r.chance(0.2)) b.on_table("books", 1);
    }
    if (r.chance(0.4)) b.cabinet();
  } else if (place == "bathroom") {
    Frame f;
    if (b.against_wall(0.5, 0.75, f)) {
      b.toilet_at(f);
      if (r.chance(0.85)) bins += b.floor_bin(f, r.chance(0.5) ? -0.22 : 0.72, 0.25);
    }
    double len = r.u(0.6, 1.2), top = r.normal(h.counter, h.counter_iqr, 0.8, 0.92) - 0.05;
    Frame g;
    if (b.against_wall(len, 0.5 + 0.1, g)) {
      b.wash_counter_at(g, len, top);
      if (bins == 0 && r.chance(0.7)) bins += b.floor_bin(g, r.chance(0.5) ? -0.22 : len + 0.22, 0.25);
    }
    if (r.chance(0.9)) b.towel_on_wall();
  } else if (place == "conference_room") {
    b.table_with_chairs(r.u(2.4, std::min(4.0, std::max(W, D) - 1.6)), r.u(1.0, 1.4), 10, 0.8);
    if (r.chance(0.8)) b.on_table("telephone", 1);
    if (r.chance(0.6)) b.on_table("mug", r.i(1, 4));
    if (r.chance(0.9)) b.whiteboard(true);
    if (r.chance(0.75)) b.corner_bin();
    if (r.chance(0.4)) b.cabinet();
  } else {  // corridor
    int n = r.chance(0.8) ? r.i(1, 2) : 0;
    for (int k = 0; k < n; ++k) {
      Frame f;
      if (b.against_wall(0.35, 0.35, f, 40, r.chance(0.5) ? 0 : 1)) b.trash_bin(f, 0.175, 0.2);
    }
    if (r.chance(0.35)) b.whiteboard(false);
    if (r.chance(0.5)) b.cabinet();
    if (r.chance(0.3)) b.sofa();
  }
  // Where the scanning person stands: the middle, or along a corridor.
  auto& rm = L.rooms.back();
  double cx = (rm.lo[0] + rm.hi[0]) / 2, cy = (rm.lo[1] + rm.hi[1]) / 2;
  if (place == "corridor") {
    rm.viewpoints.push_back({rm.lo[0] + W / 3, cy, r.u(1.1, 1.5)});
    rm.viewpoints.push_back({rm.lo[0] + 2 * W / 3, cy, r.u(1.1, 1.5)});
  } else {
    rm.viewpoints.push_back({cx + r.u(-0.2, 0.2), cy + r.u(-0.2, 0.2), r.u(1.1, 1.5)});
  }
  // Appliances, then distractors, each from a stream of its own and after what came before,
  // so adding either leaves the rest of the room where it was.
  std::vector<Rect> used = b.used;
  if (appliance_seed) {
    std::mt19937_64 g2(appliance_seed);
    R r2{g2};
    Builder a{L, rm, r2, h, used};
    a.open = b.open;
    a.fixtures = b.fixtures;
    a.appliances(place);
    used = a.used;
  }
  if (distractors > 0) {
    // A door's reserved floor spans its leaf; its frame juts 6 cm beyond on either side,
    // more than a distractor's 2 cm clearance by a wall, so it is reserved here too.
    for (const auto& d : b.doors) used.push_back(b.footprint(d.f, -0.06, d.w + 0.06, 0, 0.03));
    std::mt19937_64 g3(distractor_seed);
    R r3{g3};
    Builder d{L, rm, r3, h, used};
    d.open = b.open;
    d.fixtures = b.fixtures;
    d.distractors(distractors);
  }
}

}  // namespace synth
