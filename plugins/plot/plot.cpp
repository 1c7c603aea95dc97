// plot.curves — line plots of a table's columns against its first column, as SVG and PNG
// (cairo renders both). Made for evaluate.context's E curves: the model beside the random
// baseline and the geometric competitors, with E(5%) of each in the legend; and the
// reliability diagram of the model's probabilities.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <cairo-svg.h>
#include <cairo.h>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

struct Series {
  std::string name;
  std::vector<double> x, y;
};

// model, random, then the competitors (proximity, height, height_wall, height_support, geometry, support_band, geometry_bins).
const double kColours[][3] = {{0.85, 0.20, 0.15}, {0.45, 0.45, 0.45}, {0.15, 0.40, 0.80}, {0.20, 0.65, 0.25},
                              {0.60, 0.30, 0.70}, {0.95, 0.60, 0.10}, {0.10, 0.70, 0.75}, {0.55, 0.35, 0.15},
                              {0.90, 0.45, 0.70}, {0.40, 0.50, 0.10}, {0.10, 0.15, 0.45}, {0.00, 0.45, 0.35}};
// Eleven rankings (the model, random, eight competitors and model_plus_bins) each get a colour
// of their own; more wrap around, skipping the model's red.
constexpr std::size_t kNColours = sizeof(kColours) / sizeof(kColours[0]);

double value_at(const Series& s, double x) {  // linear interpolation, for the legend
  for (std::size_t k = 1; k < s.x.size(); ++k)
    if (s.x[k] >= x) {
      double t = (x - s.x[k - 1]) / std::max(1e-12, s.x[k] - s.x[k - 1]);
      return s.y[k - 1] + t * (s.y[k] - s.y[k - 1]);
    }
  return s.y.empty() ? NAN : s.y.back();
}

void draw(cairo_t* cr, int W, int H, const std::vector<Series>& series, const std::string& title, const std::string& xlabel,
          const std::string& ylabel, double mark) {
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  double L = 70, R = 20, T = 40, B = 55;
  double pw = W - L - R, ph = H - T - B;
  auto X = [&](double x) { return L + x * pw; };
  auto Y = [&](double y) { return T + (1 - y) * ph; };
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  // Grid and ticks.
  cairo_set_line_width(cr, 1);
  cairo_set_font_size(cr, 12);
  for (int k = 0; k <= 10; ++k) {
    double f = k / 10.0;
    cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
    cairo_move_to(cr, X(f), T);
    cairo_line_to(cr, X(f), T + ph);
    cairo_move_to(cr, L, Y(f));
    cairo_line_to(cr, L + pw, Y(f));
    cairo_stroke(cr);
    if (k % 2 == 0) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%.1f", f);
      cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
      cairo_move_to(cr, X(f) - 9, T + ph + 16);
      cairo_show_text(cr, buf);
      cairo_move_to(cr, L - 28, Y(f) + 4);
      cairo_show_text(cr, buf);
    }
  }
  if (mark > 0 && mark < 1) {  // the operating point the thesis reports (5%)
    double dash[] = {4, 4};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_source_rgb(cr, 0.5, 0.5, 0.5);
    cairo_move_to(cr, X(mark), T);
    cairo_line_to(cr, X(mark), T + ph);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_rectangle(cr, L, T, pw, ph);
  cairo_stroke(cr);
  // Series.
  for (std::size_t s = 0; s < series.size(); ++s) {
    auto& c = kColours[s == 0 ? 0 : 1 + (s - 1) % (kNColours - 1)];  // the model's red is its alone
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_set_line_width(cr, s == 0 ? 2.5 : 1.8);
    if (s == 1) {
      double dash[] = {6, 4};
      cairo_set_dash(cr, dash, 2, 0);
    }
    bool started = false;
    for (std::size_t k = 0; k < series[s].x.size(); ++k) {
      double x = series[s].x[k], y = series[s].y[k];
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      x = std::clamp(x, 0.0, 1.0);
      y = std::clamp(y, 0.0, 1.0);
      if (!started) cairo_move_to(cr, X(x), Y(y));
      else cairo_line_to(cr, X(x), Y(y));
      started = true;
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  // Legend, bottom right, as wide as its longest entry (long competitor names fit).
  cairo_set_font_size(cr, 13);
  std::vector<std::string> labels;
  double text_w = 0;
  for (auto& sr : series) {
    char buf[160];
    if (mark > 0) std::snprintf(buf, sizeof buf, "%s (at %.0f%%: %.3f)", sr.name.c_str(), mark * 100, value_at(sr, mark));
    else std::snprintf(buf, sizeof buf, "%s", sr.name.c_str());
    labels.push_back(buf);
    cairo_text_extents_t e;
    cairo_text_extents(cr, buf, &e);
    text_w = std::max(text_w, e.x_advance);
  }
  const double lx = std::max(L + 4.0, L + pw - text_w - 40);
  for (std::size_t s = 0; s < series.size(); ++s) {
    auto& c = kColours[s == 0 ? 0 : 1 + (s - 1) % (kNColours - 1)];  // the model's red is its alone
    double ly = T + ph - 18.0 * (series.size() - s) - 4;
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_set_line_width(cr, 2.5);
    cairo_move_to(cr, lx, ly - 4);
    cairo_line_to(cr, lx + 25, ly - 4);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_move_to(cr, lx + 32, ly);
    cairo_show_text(cr, labels[s].c_str());
  }
  cairo_set_font_size(cr, 15);
  cairo_move_to(cr, L, 25);
  cairo_show_text(cr, title.c_str());
  cairo_set_font_size(cr, 13);
  cairo_move_to(cr, L + pw / 2 - 60, H - 14);
  cairo_show_text(cr, xlabel.c_str());
  cairo_save(cr);
  cairo_move_to(cr, 20, T + ph / 2 + 60);
  cairo_rotate(cr, -M_PI / 2);
  cairo_show_text(cr, ylabel.c_str());
  cairo_restore(cr);
}

// The ports and parameters both plot stages have (write_plot reads the parameters).
constexpr In<Table> kTable{"table"};
constexpr Par<std::string> kFile{"file"};
constexpr Par<std::string> kTitle{"title"};
constexpr Par<std::string> kXLabel{"xlabel"};
constexpr Par<std::string> kYLabel{"ylabel"};
constexpr Par<int> kWidth{"width"};
constexpr Par<int> kHeight{"height"};

// Both files, SVG and PNG, from the stage's file/title/axis parameters.
void write_plot(Context& ctx, const std::vector<Series>& series, double mark) {
  int W = ctx.get(kWidth), H = ctx.get(kHeight);
  auto base = ctx.get(kFile);
  auto title = ctx.get(kTitle), xl = ctx.get(kXLabel), yl = ctx.get(kYLabel);
  {
    auto path = ctx.output_file(base + ".svg");
    cairo_surface_t* s = cairo_svg_surface_create(path.c_str(), W, H);
    cairo_t* cr = cairo_create(s);
    draw(cr, W, H, series, title, xl, yl, mark);
    cairo_destroy(cr);
    cairo_surface_finish(s);
    auto st = cairo_surface_status(s);
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS) throw Error("writing " + path + ": " + cairo_status_to_string(st));
  }
  {
    auto path = ctx.output_file(base + ".png");
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
    cairo_t* cr = cairo_create(s);
    draw(cr, W, H, series, title, xl, yl, mark);
    auto st = cairo_surface_write_to_png(s, path.c_str());
    cairo_destroy(cr);
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS) throw Error("writing " + path + ": " + cairo_status_to_string(st));
  }
}

class PlotCurves : public Stage {
 public:
  static constexpr Par<double> kMark{"mark"};

  static StageSpec spec() {
    return StageSpec("plot.curves",
                     "Plots a table's columns against its first column (values in [0, 1]) as SVG and PNG; made for "
                     "evaluate.context's E curves beside the baselines.")
        .input(kTable, "first column x, every other column a series")
        .param(Param::String(kFile, "plots/e_curve").describe("path in the run folder without extension (.svg and .png are written)"))
        .param(Param::String(kTitle, "E curve: share of labelled-positive candidates in the top f").describe("plot title"))
        .param(Param::String(kXLabel, "f, top fraction of candidates").describe("x-axis label"))
        .param(Param::String(kYLabel, "E(f)").describe("y-axis label"))
        .param(Param::Float(kMark, 0.05).range(0, 1).describe("x of a dashed marker; the legend gives each series there (0: none)"))
        .param(Param::Int(kWidth, 720).range(100, 8192).with_unit("px").describe("width"))
        .param(Param::Int(kHeight, 540).range(100, 8192).with_unit("px").describe("height"));
  }
  void run(Context& ctx) override {
    auto t = ctx.in(kTable);
    if (t->columns.size() < 2 || t->rows.empty()) throw Error("the table needs an x column, a series and rows to plot");
    std::vector<Series> series(t->columns.size() - 1);
    for (std::size_t c = 1; c < t->columns.size(); ++c) series[c - 1].name = t->columns[c];
    for (auto& row : t->rows) {
      if (row.size() != t->columns.size()) throw Error("a table row has " + std::to_string(row.size()) + " cells for " + std::to_string(t->columns.size()) + " columns");
      double x = std::strtod(row[0].c_str(), nullptr);
      for (std::size_t c = 1; c < row.size(); ++c) {
        series[c - 1].x.push_back(x);
        series[c - 1].y.push_back(row[c] == "nan" ? NAN : std::strtod(row[c].c_str(), nullptr));
      }
    }
    write_plot(ctx, series, ctx.get(kMark));
  }
};

// Observed positive rate against mean predicted probability per bin, beside the diagonal
// of perfect calibration: evaluate.context's reliability table.
class PlotReliability : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("plot.reliability",
                     "Reliability diagram (observed positive rate per bin of predicted probability, and the diagonal) "
                     "as SVG and PNG, from evaluate.context's reliability table.")
        .input(kTable, "columns bin_low, bin_high, candidates, mean_probability, observed_rate")
        .param(Param::String(kFile, "plots/reliability").describe("path in the run folder without extension"))
        .param(Param::String(kTitle, "Reliability of the context probabilities").describe("plot title"))
        .param(Param::String(kXLabel, "mean predicted probability").describe("x-axis label"))
        .param(Param::String(kYLabel, "observed share of positives").describe("y-axis label"))
        .param(Param::Int(kWidth, 720).range(100, 8192).with_unit("px").describe("width"))
        .param(Param::Int(kHeight, 540).range(100, 8192).with_unit("px").describe("height"));
  }
  void run(Context& ctx) override {
    auto t = ctx.in(kTable);
    auto col = [&](const std::string& name) {
      for (std::size_t c = 0; c < t->columns.size(); ++c)
        if (t->columns[c] == name) return c;
      throw Error("the reliability table has no column '" + name + "'");
    };
    auto cp = col("mean_probability"), co = col("observed_rate");
    Series model{"model (bins with candidates)", {}, {}}, diagonal{"perfect calibration", {0, 1}, {0, 1}};
    for (auto& row : t->rows) {
      if (row.size() != t->columns.size()) throw Error("a table row has " + std::to_string(row.size()) + " cells for " + std::to_string(t->columns.size()) + " columns");
      if (row[cp].empty() || row[co].empty()) continue;  // an empty bin
      model.x.push_back(std::strtod(row[cp].c_str(), nullptr));
      model.y.push_back(std::strtod(row[co].c_str(), nullptr));
    }
    write_plot(ctx, {model, diagonal}, 0);
  }
};

}  // namespace

CTX3D_PLUGIN("plot", "1.1", PlotCurves, PlotReliability)
