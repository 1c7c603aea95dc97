// render.heatmap — PNG pictures of context probability over a scene, headless: a top-down
// view and a perspective view. Scene points are drawn in grey with a z-buffer; candidates
// are drawn over them coloured by probability (turbo), highest probability last, so the
// most likely context is never hidden (by default only the top 10% of the scene's
// candidates, so the scene stays visible); each instance of the class is outlined (convex
// hull of its projected points; plugins/common/instances.hpp, so three bins are three
// outlines), the removed ones too in another colour; search.proposals' places are numbered
// markers. cairo draws the overlays and encodes the PNG.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include <cairo.h>

#include "../common/cloud_io.hpp"
#include "../common/instances.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

struct Vec3 {
  double x, y, z;
};
Vec3 sub(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 unit(Vec3 a) {
  double n = std::sqrt(dot(a, a));
  return {a.x / n, a.y / n, a.z / n};
}

// A camera maps a world point to pixel (u, v) and a depth (smaller = nearer).
struct Camera {
  bool ortho = true;
  Vec3 eye{0, 0, 0}, right{1, 0, 0}, up{0, 1, 0}, fwd{0, 0, -1};
  double scale = 1, cu = 0, cv = 0;  // ortho: pixels per metre; perspective: focal length in pixels
  bool project(const Vec3& p, double& u, double& v, double& depth) const {
    Vec3 d = sub(p, eye);
    double x = dot(d, right), y = dot(d, up), z = dot(d, fwd);
    if (ortho) {
      u = cu + scale * x;
      v = cv - scale * y;
      depth = z;
      return true;
    }
    if (z <= 0.05) return false;
    u = cu + scale * x / z;
    v = cv - scale * y / z;
    depth = z;
    return true;
  }
};

struct Bounds {
  Vec3 lo{1e30, 1e30, 1e30}, hi{-1e30, -1e30, -1e30};
  void add(const Vec3& p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
};

// 2D convex hull (Andrew's monotone chain) of projected object points.
std::vector<std::pair<double, double>> hull(std::vector<std::pair<double, double>> p) {
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<std::pair<double, double>> h(2 * p.size());
  auto turn = [](auto& o, auto& a, auto& b) {
    return (a.first - o.first) * (b.second - o.second) - (a.second - o.second) * (b.first - o.first);
  };
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && turn(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && turn(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

struct Picture {
  int w, h;
  std::vector<uint32_t> px;   // cairo ARGB32 (premultiplied; we keep alpha = 255)
  std::vector<float> depth;
  Picture(int w_, int h_) : w(w_), h(h_), px(std::size_t(w_) * h_, 0xff202020u), depth(px.size(), std::numeric_limits<float>::infinity()) {}
  void splat(double u, double v, int r, uint32_t rgb, double d, bool ztest) {
    int cx = static_cast<int>(std::lround(u)), cy = static_cast<int>(std::lround(v));
    for (int y = cy - r; y <= cy + r; ++y) {
      if (y < 0 || y >= h) continue;
      for (int x = cx - r; x <= cx + r; ++x) {
        if (x < 0 || x >= w) continue;
        std::size_t i = std::size_t(y) * w + x;
        if (ztest && d >= depth[i]) continue;
        if (ztest) depth[i] = static_cast<float>(d);
        px[i] = 0xff000000u | rgb;
      }
    }
  }
};

uint32_t grey_of(uint32_t rgb, double shade) {
  double g = (0.3 * ((rgb >> 16) & 0xff) + 0.59 * ((rgb >> 8) & 0xff) + 0.11 * (rgb & 0xff)) / 255.0;
  int v = static_cast<int>(std::clamp(40 + 150 * (0.35 + 0.65 * g) * shade, 0.0, 255.0));
  return (uint32_t(v) << 16) | (uint32_t(v) << 8) | uint32_t(v);
}

// The bar's ticks read lo..hi: the probabilities the colours span.
void colour_bar(cairo_t* cr, int x, int y, int w, int h, const std::string& title, double lo = 0, double hi = 1) {
  for (int k = 0; k < h; ++k) {
    uint32_t c = cloudio::turbo(1.0 - static_cast<double>(k) / (h - 1));
    cairo_set_source_rgb(cr, ((c >> 16) & 0xff) / 255.0, ((c >> 8) & 0xff) / 255.0, (c & 0xff) / 255.0);
    cairo_rectangle(cr, x, y + k, w, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, x + 0.5, y + 0.5, w - 1, h - 1);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 13);
  for (int t = 0; t <= 4; ++t) {
    double f = t / 4.0;
    double yy = y + (1 - f) * (h - 1);
    cairo_move_to(cr, x + w, yy + 0.5);
    cairo_line_to(cr, x + w + 5, yy + 0.5);
    cairo_stroke(cr);
    char buf[16];
    std::snprintf(buf, sizeof buf, hi - lo < 0.04 ? "%.3f" : "%.2f", lo + f * (hi - lo));
    cairo_move_to(cr, x + w + 8, yy + 4.5);
    cairo_show_text(cr, buf);
  }
  cairo_save(cr);
  cairo_move_to(cr, x - 8, y + h / 2.0 + 40);
  cairo_rotate(cr, -M_PI / 2);
  cairo_show_text(cr, title.c_str());
  cairo_restore(cr);
}

// One proposal of search.proposals' table.
struct Marker {
  int rank;
  Vec3 at;
};

std::vector<Marker> markers_of(const Table& t) {
  auto col = [&](const std::string& name) {
    auto it = std::find(t.columns.begin(), t.columns.end(), name);
    if (it == t.columns.end())
      throw Error("input 'proposals' has no column '" + name + "' (expected search.proposals' table)");
    return static_cast<std::size_t>(it - t.columns.begin());
  };
  std::size_t cr = col("rank"), cx = col("x"), cy = col("y"), cz = col("z");
  std::vector<Marker> out;
  for (auto& row : t.rows) {
    try {
      out.push_back({std::stoi(row.at(cr)), {std::stod(row.at(cx)), std::stod(row.at(cy)), std::stod(row.at(cz))}});
    } catch (const std::exception&) {
      throw Error("input 'proposals': a row is not a rank and a position");
    }
  }
  return out;
}

// A numbered disc, dark ring on white so it reads over every turbo colour and over grey.
void draw_marker(cairo_t* cr, double u, double v, int rank) {
  const double r = 11;
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_new_path(cr);  // no line from the last text's end to the disc
  cairo_arc(cr, u, v, r, 0, 2 * M_PI);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_fill_preserve(cr);
  cairo_set_line_width(cr, 2.5);
  cairo_set_source_rgb(cr, 0.05, 0.05, 0.05);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, rank >= 10 ? 11 : 13);
  std::string txt = std::to_string(rank);
  cairo_text_extents_t e;
  cairo_text_extents(cr, txt.c_str(), &e);
  cairo_move_to(cr, u - e.width / 2 - e.x_bearing, v - e.height / 2 - e.y_bearing);
  cairo_show_text(cr, txt.c_str());
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
}

// An outline's look: present objects dashed magenta on white, removed ones dashed cyan on black.
void outline_style(cairo_t* cr, bool removed, bool under) {
  static const double dash[] = {5, 4}, long_dash[] = {9, 5};
  if (under) {
    cairo_set_dash(cr, nullptr, 0, 0);
    if (removed) cairo_set_source_rgb(cr, 0, 0, 0);
    else cairo_set_source_rgb(cr, 1, 1, 1);
  } else if (removed) {
    cairo_set_source_rgb(cr, 0.1, 0.85, 1.0);
    cairo_set_dash(cr, long_dash, 2, 0);
  } else {
    cairo_set_source_rgb(cr, 0.9, 0.1, 0.6);
    cairo_set_dash(cr, dash, 2, 0);
  }
}

std::string expand(std::string pattern, const std::string& scene, const std::string& view) {
  for (std::size_t p; (p = pattern.find("{scene}")) != std::string::npos;) pattern.replace(p, 7, scene);
  for (std::size_t p; (p = pattern.find("{view}")) != std::string::npos;) pattern.replace(p, 6, view);
  return pattern;
}

class RenderHeatmap : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr In<Candidates> kCandidates{"candidates"};
  static constexpr In<Probabilities> kProbabilities{"probabilities"};
  static constexpr In<Table> kProposals{"proposals"};
  static constexpr Par<std::string> kFile{"file"};
  static constexpr Par<std::vector<std::string>> kViews{"views"};
  static constexpr Par<int> kWidth{"width"};
  static constexpr Par<int> kHeight{"height"};
  static constexpr Par<double> kMinProbability{"min_probability"};
  static constexpr Par<double> kTopFraction{"top_fraction"};
  static constexpr Par<std::string> kOutlineClass{"outline_class"};
  static constexpr Par<std::string> kScale{"scale"};

  static StageSpec spec() {
    auto s = StageSpec("render.heatmap",
                     "PNG heat maps of context probability over the scene (top-down and perspective), with a colour "
                     "bar, each annotated object instance outlined (removed ones too) and, when given, the search "
                     "proposals as numbered markers. Headless (cairo).")
        .input(kScene, "the scene in the world frame (z up)")
        .input(kCandidates, "candidate positions")
        .input(kProbabilities, "per-candidate probability")
        .optional_input(kProposals, "optional: search.proposals' table, drawn as numbered markers")
        .param(Param::String(kFile, "pictures/{scene}_{view}.png").describe("path in the run folder; {scene} and {view} are replaced"))
        .param(Param::List(kViews, "top,perspective").elements_from({"top", "perspective"}).describe("views to render: top, perspective"))
        .param(Param::Int(kWidth, 900).range(64, 8192).with_unit("px").describe("picture width"))
        .param(Param::Int(kHeight, 700).range(64, 8192).with_unit("px").describe("picture height"))
        .param(Param::Float(kMinProbability, 0.02).range(0, 1).describe("candidates below this are not drawn"))
        .param(Param::Float(kTopFraction, 0.1).range(0, 1).describe("draw only the scene's most likely candidates (this share; 1: all)"))
        .param(Param::String(kOutlineClass, "").describe("class whose objects are outlined (default: the probabilities' class)"))
        .param(Param::Enum(kScale, "fixed", {"fixed", "room"})
                   .describe("fixed: colours span p 0..1; room: the drawn candidates' own range, so a saturated map shows its order"))
        .with_version("3");  // 3: scale; the title says when the drawn probabilities saturate
    return s;
  }

  void run(Context& ctx) override {
    auto scene = ctx.in(kScene);
    auto cand = ctx.in(kCandidates);
    auto prob = ctx.in(kProbabilities);
    if (prob->p.size() != cand->points.size())
      throw Error("scene '" + scene->id + "': " + std::to_string(prob->p.size()) + " probabilities for " +
                  std::to_string(cand->points.size()) + " candidates");
    if (scene->cloud->empty()) throw Error("scene '" + scene->id + "' has no points to render");
    Bounds b;
    for (auto& p : *scene->cloud)
      if (std::isfinite(p.x)) b.add({p.x, p.y, p.z});
    auto outline = ctx.get(kOutlineClass);
    if (outline.empty()) outline = prob->object_class;
    // One outline per object instance, not per label (a label may span several objects).
    auto objects = instances::of_class(*scene, outline);
    std::size_t n_removed = 0;
    for (auto& in : objects) n_removed += in.removed;
    ctx.metric("instances", static_cast<double>(objects.size()));
    ctx.metric("instances_removed", static_cast<double>(n_removed));
    std::vector<Marker> markers;
    if (auto t = ctx.in(kProposals)) markers = markers_of(*t);
    // Removed objects are part of the picture's extent: they are where the object stood.
    for (auto& in : objects)
      if (in.removed) {
        b.add({in.lo[0], in.lo[1], in.lo[2]});
        b.add({in.hi[0], in.hi[1], in.hi[2]});
      }
    int W = ctx.get(kWidth), H = ctx.get(kHeight);
    int plot_w = W - 90;  // room for the colour bar
    // A band at the top for the title and legend, so they never cover the scene or a marker.
    const int header = std::min(50, H / 4), plot_h = H - header;
    for (auto& view : ctx.get(kViews)) {
      if (view != "top" && view != "perspective") throw Error("unknown view '" + view + "' (top, perspective)");
      Camera cam;
      Vec3 c{(b.lo.x + b.hi.x) / 2, (b.lo.y + b.hi.y) / 2, (b.lo.z + b.hi.z) / 2};
      double ex = b.hi.x - b.lo.x, ey = b.hi.y - b.lo.y, ez = b.hi.z - b.lo.z;
      double metres_per_px;
      if (view == "top") {
        cam.ortho = true;
        cam.eye = {c.x, c.y, b.hi.z + 1};
        cam.right = {1, 0, 0};
        cam.up = {0, 1, 0};
        cam.fwd = {0, 0, -1};
        // and a band at the bottom for the scale bar
        const int footer = std::min(26, H / 8), top_h = plot_h - footer;
        cam.scale = 0.94 * std::min(plot_w / std::max(ex, 1e-3), top_h / std::max(ey, 1e-3));
        cam.cu = plot_w / 2.0;
        cam.cv = header + top_h / 2.0;
        metres_per_px = 1 / cam.scale;
      } else {
        // From a raised corner, looking at the centre: 45 degrees around, 35 down.
        double radius = 0.5 * std::sqrt(ex * ex + ey * ey + ez * ez);
        double dist = radius / std::tan(0.5 * 50 * M_PI / 180) * 1.05;
        Vec3 dir = unit({std::cos(-M_PI / 4) * std::cos(0.6), std::sin(-M_PI / 4) * std::cos(0.6), std::sin(0.6)});
        cam.ortho = false;
        cam.eye = {c.x - dir.x * dist, c.y - dir.y * dist, c.z + dir.z * dist};
        cam.fwd = unit(sub(c, cam.eye));
        cam.right = unit(cross(cam.fwd, {0, 0, 1}));
        cam.up = cross(cam.right, cam.fwd);
        cam.scale = 0.5 * std::min(plot_w, plot_h) / std::tan(0.5 * 50 * M_PI / 180);
        cam.cu = plot_w / 2.0;
        cam.cv = header + plot_h / 2.0;
        metres_per_px = dist / cam.scale;
      }
      Picture pic(W, H);
      // Scene points: grey, shaded by height so surfaces separate.
      int r_scene = std::clamp(static_cast<int>(std::ceil(0.006 / metres_per_px)) - 1, 0, 3);
      for (auto& p : *scene->cloud) {
        if (!std::isfinite(p.x)) continue;
        double u, v, d;
        if (!cam.project({p.x, p.y, p.z}, u, v, d) || u >= plot_w || v < header) continue;
        double shade = 0.55 + 0.45 * (ez > 0 ? (p.z - b.lo.z) / ez : 1);
        pic.splat(u, v, r_scene, grey_of(p.rgba & 0xffffff, shade), d, true);
      }
      // Candidates: by probability, ascending, so the highest ends on top.
      std::vector<std::size_t> order(cand->points.size());
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](auto a, auto c2) { return prob->p[a] < prob->p[c2]; });
      double step = cand->step > 0 ? cand->step : 0.02;
      double pmin = ctx.get(kMinProbability);
      double top = ctx.get(kTopFraction);
      if (top < 1 && !order.empty()) {  // order is ascending: the cut is that far from the end
        std::size_t keep = static_cast<std::size_t>(std::ceil(top * static_cast<double>(order.size())));
        if (keep > 0) pmin = std::max<double>(pmin, prob->p[order[order.size() - std::min(keep, order.size())]]);
        else pmin = 2;
      }
      // The drawn candidates' range (scale=room) and how many of them saturate.
      double lo = 1, hi = 0;
      std::size_t shown = 0, saturated = 0;
      for (auto k : order)
        if (prob->p[k] >= pmin) {
          lo = std::min<double>(lo, prob->p[k]);
          hi = std::max<double>(hi, prob->p[k]);
          ++shown;
          saturated += prob->p[k] >= 0.9;
        }
      const bool room_scale = ctx.get(kScale) == "room" && shown > 0 && hi > lo;
      if (!room_scale) lo = 0, hi = 1;
      const double sat_share = shown ? static_cast<double>(saturated) / static_cast<double>(shown) : 0;
      ctx.metric("drawn_share_ge_0.9", sat_share);
      std::size_t drawn = 0;
      for (auto k : order) {
        double p = prob->p[k];
        if (p < pmin) continue;
        auto& q = cand->points[k];
        double u, v, d;
        if (!cam.project({q[0], q[1], q[2]}, u, v, d) || u >= plot_w || v < header) continue;
        double mpp = cam.ortho ? metres_per_px : d / cam.scale;
        int r = std::clamp(static_cast<int>(std::lround(0.25 * step / mpp)), 0, 10);
        pic.splat(u, v, r, cloudio::turbo((p - lo) / (hi - lo)), d, false);
        ++drawn;
      }
      cairo_surface_t* surf = cairo_image_surface_create_for_data(reinterpret_cast<unsigned char*>(pic.px.data()),
                                                                  CAIRO_FORMAT_ARGB32, W, H, W * 4);
      cairo_t* cr = cairo_create(surf);
      // Outlines of the object instances of the class.
      cairo_set_line_width(cr, 2);
      std::size_t outlined = 0;
      for (auto& in : objects) {
        // Each point as a small square: the outline clears the object's edge, and an object
        // seen edge-on (its points on one line) still gets one.
        std::vector<std::pair<double, double>> pts;
        const double pad = 3;
        for (auto& p : in.points) {
          double u, v, d;
          if (!cam.project({p[0], p[1], p[2]}, u, v, d)) continue;
          for (double du : {-pad, pad})
            for (double dv : {-pad, pad}) pts.emplace_back(u + du, v + dv);
        }
        auto hl = hull(pts);
        if (hl.size() < 3) continue;
        ++outlined;
        cairo_move_to(cr, hl[0].first, hl[0].second);
        for (auto& q : hl) cairo_line_to(cr, q.first, q.second);
        cairo_close_path(cr);
        outline_style(cr, in.removed, true);
        cairo_stroke_preserve(cr);
        outline_style(cr, in.removed, false);
        cairo_stroke(cr);
      }
      cairo_set_dash(cr, nullptr, 0, 0);
      // Proposals, rank 1 drawn last so it is never covered by a neighbour.
      std::size_t marked = 0;
      for (auto it = markers.rbegin(); it != markers.rend(); ++it) {
        double u, v, d;
        if (!cam.project(it->at, u, v, d) || u >= plot_w) continue;
        draw_marker(cr, u, v, it->rank);
        ++marked;
      }
      colour_bar(cr, W - 70, 40, 18, H - 80, "p(context of " + prob->object_class + ")" + (room_scale ? " - this room's range" : ""), lo, hi);
      cairo_set_source_rgb(cr, 1, 1, 1);
      cairo_set_font_size(cr, 15);
      cairo_move_to(cr, 10, 22);
      char share[32];
      std::snprintf(share, sizeof share, "%.0f%%", 100 * std::min(1.0, top));
      std::string title = scene->id + " - " + view + " - top " + share + " of candidates - " + std::to_string(objects.size()) +
                          " '" + outline + "' instance(s) outlined";
      if (n_removed) title += " (" + std::to_string(n_removed) + " removed)";
      if (sat_share > 0.5) {  // a map of equally red cells ranks nothing: say so
        char sat[64];
        std::snprintf(sat, sizeof sat, " - saturated: %.0f%% of drawn p >= 0.9", 100 * sat_share);
        title += sat;
      }
      {  // shrink the title to fit beside the colour bar
        cairo_text_extents_t e;
        cairo_text_extents(cr, title.c_str(), &e);
        if (e.x_advance > plot_w - 20) cairo_set_font_size(cr, std::max(9.0, 15 * (plot_w - 20) / e.x_advance));
      }
      cairo_show_text(cr, title.c_str());
      // Legend of what the outlines and markers mean, only for what the picture shows.
      double lx = 10;
      auto legend_line = [&](bool removed, const std::string& text) {
        cairo_set_line_width(cr, 2);
        cairo_new_path(cr);
        cairo_move_to(cr, lx, 38);
        cairo_line_to(cr, lx + 26, 38);
        outline_style(cr, removed, true);
        cairo_stroke_preserve(cr);
        outline_style(cr, removed, false);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_set_font_size(cr, 13);
        cairo_move_to(cr, lx + 32, 42);
        cairo_show_text(cr, text.c_str());
        cairo_text_extents_t e;
        cairo_text_extents(cr, text.c_str(), &e);
        lx += 32 + e.x_advance + 18;
      };
      if (objects.size() > n_removed) legend_line(false, "'" + outline + "'");
      if (n_removed) legend_line(true, "'" + outline + "' removed");
      if (!markers.empty()) {
        draw_marker(cr, lx + 11, 38, 1);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_set_font_size(cr, 13);
        cairo_move_to(cr, lx + 28, 42);
        cairo_show_text(cr, "proposal, by rank");
      }
      cairo_set_font_size(cr, 15);
      if (view == "top") {  // a 1 m scale bar
        double px = 1.0 / metres_per_px;
        cairo_set_line_width(cr, 3);
        cairo_move_to(cr, 12, H - 14);
        cairo_line_to(cr, 12 + px, H - 14);
        cairo_stroke(cr);
        cairo_move_to(cr, 16 + px, H - 9);
        cairo_show_text(cr, "1 m");
      }
      cairo_surface_flush(surf);
      auto path = ctx.output_file(expand(ctx.get(kFile), scene->id, view));
      auto status = cairo_surface_write_to_png(surf, path.c_str());
      cairo_destroy(cr);
      cairo_surface_destroy(surf);
      if (status != CAIRO_STATUS_SUCCESS)
        throw Error("scene '" + scene->id + "': writing " + path + ": " + cairo_status_to_string(status));
      ctx.metric("candidates_drawn." + view, static_cast<double>(drawn));
      ctx.metric("instances_outlined." + view, static_cast<double>(outlined));
      if (!markers.empty()) ctx.metric("proposals_drawn." + view, static_cast<double>(marked));
    }
  }
};

}  // namespace

CTX3D_PLUGIN("render", "1.0", RenderHeatmap)
