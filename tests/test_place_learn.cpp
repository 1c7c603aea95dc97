// plugins/place_learn: learned place classification (issue #16).
//   - the mathematics directly (logistic.hpp, room_features.hpp): separable classes, a
//     two-class fit checked against an independent binary solver and the optimality
//     conditions, deterministic stratified folds, the Wilson interval, class statistics
//     and room geometry on hand-made inputs;
//   - place.features through graphs on hand-made probabilities (against place.score's Sc);
//   - place.features -> place.train -> place.classify end to end on synthetic rooms, train
//     and test rooms apart (first = 0 / 1000), geometry only: well above chance, and
//     present.* equal to the generator's objects (also after scene.remove_objects);
//   - the errors a user meets;
//   - place.compare (paired.hpp): McNemar's exact test and the paired-bootstrap interval
//     on hand-computed cases, the stage run directly on hand-made places tables;
//   - place.train's select=log_loss on a hand-made cross-validation result and in a run.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "../plugins/place_learn/logistic.hpp"
#include "../plugins/place_learn/paired.hpp"
#include "../plugins/place_learn/room_features.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;
namespace lr = ctx3d::place_lr;
namespace pf = ctx3d::place_features;
namespace pp = ctx3d::place_paired;

namespace {

std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }

std::string cell(const Table& t, const std::string& scene, const std::string& col) {
  for (std::size_t c = 0; c < t.columns.size(); ++c)
    if (t.columns[c] == col)
      for (auto& r : t.rows)
        if (r[0] == scene) return r[c];
  return "?";
}
double num(const Table& t, const std::string& scene, const std::string& col) {
  auto s = cell(t, scene, col);
  INFO("scene " << scene << ", column " << col << ": '" << s << "'");
  REQUIRE(s != "?");
  return std::stod(s);
}

// Three well-separated clusters in two columns, plus a constant column.
void three_clusters(lr::Matrix& X, std::vector<int>& y, int per_class, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0, 0.5);
  const double centre[3][2] = {{0, 0}, {5, 0}, {0, 5}};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < per_class; ++i) {
      X.push_back({centre[k][0] + N(rng), centre[k][1] + N(rng), 7.0});
      y.push_back(k);
    }
}

pcl::PointXYZRGBL point(double x, double y, double z, uint32_t label = 0) {
  pcl::PointXYZRGBL q;
  q.x = static_cast<float>(x), q.y = static_cast<float>(y), q.z = static_cast<float>(z);
  q.rgba = 0xff808080u;
  q.label = label;
  return q;
}

// A 4 m x 2 m room (floor at 5 cm spacing, offset so no point sits on a cell border), a
// 1 m x 0.5 m table top at 0.75 m and a ceiling at 2.5 m (10 cm spacing), rotated by
// angle about z.
Cloud box_room(double angle) {
  Cloud c;
  double ca = std::cos(angle), sa = std::sin(angle);
  auto add = [&](double x, double y, double z, uint32_t l) { c.push_back(point(ca * x - sa * y, sa * x + ca * y, z, l)); };
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 40; ++j) add(0.025 + 0.05 * i, 0.025 + 0.05 * j, 0.0, 1);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 10; ++j) add(1.025 + 0.05 * i, 0.525 + 0.05 * j, 0.75, 2);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 20; ++j) add(0.05 + 0.1 * i, 0.05 + 0.1 * j, 2.5, 3);
  return c;
}

// objects.csv of a synthetic room: class -> points in the scan (objects not left out).
std::map<std::string, std::size_t> generator_points(const std::string& path) {
  std::map<std::string, std::size_t> n;
  std::ifstream in(path);
  REQUIRE(in);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    auto c = split_csv_line(line);
    REQUIRE(c.size() == 13);
    if (c[2] == "0") n[c[1]] += std::stoul(c[12]);
  }
  return n;
}

std::string synth(const std::string& id, int rooms, int first, const std::string& places = "",
                  const std::string& extra = "") {
  return "<node id=\"" + id + "\" stage=\"scene.synthesize\">" + p("rooms", std::to_string(rooms)) +
         p("first", std::to_string(first)) + p("seed", "4") + p("views", "6") + p("width", "160") + p("height", "120") +
         p("id_prefix", id) + p("list_file", id + "_scenes.txt") + (places.empty() ? "" : p("places", places)) + extra + "</node>\n";
}
std::string node(const std::string& id, const std::string& stage, const std::string& params,
                 const std::vector<std::pair<std::string, std::string>>& inputs) {
  std::string s = "<node id=\"" + id + "\" stage=\"" + stage + "\">" + params;
  for (auto& [port, from] : inputs) s += "<input port=\"" + port + "\" from=\"" + from + "\"/>";
  return s + "</node>\n";
}

}  // namespace

// ---- the mathematics ----------------------------------------------------------------------

TEST_CASE("place_learn: separable three classes are learned exactly, constant columns dropped", "[place_learn]") {
  lr::Matrix X;
  std::vector<int> y;
  three_clusters(X, y, 10, 1);
  std::vector<std::string> names = {"a", "b", "constant"}, places = {"p0", "p1", "p2"};
  auto m = lr::fit(X, names, y, places, 0.01);
  CHECK(m.converged);
  CHECK(m.gradient_max < 1e-8);
  REQUIRE(m.columns == std::vector<std::string>{"a", "b"});
  CHECK(m.dropped == std::vector<std::string>{"constant"});
  for (std::size_t i = 0; i < X.size(); ++i) {
    auto pr = lr::predict_row(m, X[i]);
    double s = 0;
    for (double v : pr) {
      s += v;
      CHECK(v >= 0);
    }
    CHECK(s == Approx(1.0).epsilon(1e-12));
    CHECK(lr::argmax(pr) == y[i]);
    CHECK(pr[static_cast<std::size_t>(y[i])] > 0.8);
  }
  // Σ b = 0 (the symmetric parametrisation's normalisation).
  double bsum = 0;
  for (auto& w : m.weights) bsum += w[0];
  CHECK(std::fabs(bsum) < 1e-9);
  // Held-out points of the same clusters, and cross-validation: all right.
  lr::Matrix Xt;
  std::vector<int> yt;
  three_clusters(Xt, yt, 5, 99);
  for (std::size_t i = 0; i < Xt.size(); ++i) CHECK(lr::argmax(lr::predict_row(m, Xt[i])) == yt[i]);
  auto cv = lr::cross_validate(X, names, y, places, {0.001, 0.01, 0.1, 1}, 5, 42);
  for (double a : cv.accuracy) CHECK(a == 1.0);
  CHECK(cv.lambdas[cv.best] == 1.0);  // every lambda ties: the largest wins
  // A serialised model predicts the same.
  auto back = lr::from_payload(lr::to_payload(m));
  CHECK(back.columns == m.columns);
  for (std::size_t i = 0; i < X.size(); ++i) {
    std::vector<double> x = {X[i][0], X[i][1]};
    auto a = lr::predict(back, x), b = lr::predict_row(m, X[i]);
    for (std::size_t k = 0; k < 3; ++k) CHECK(a[k] == Approx(b[k]).epsilon(1e-14));
  }
  CHECK_THROWS_WITH(lr::from_payload("{\"format\":\"other\"}"), Catch::Contains("not in the format ctx3d-place-lr/1"));
}

TEST_CASE("place_learn: two classes equal penalised binary logistic regression, optimality conditions hold", "[place_learn]") {
  // Overlapping classes on one column: A around 0, B around 1.
  lr::Matrix X;
  std::vector<int> y;
  const double xa[] = {-0.5, 0.1, 0.3, 0.9, 0.2, -0.1, 1.2}, xb[] = {0.4, 1.1, 1.6, 0.8, 2.0};
  for (double v : xa) X.push_back({v}), y.push_back(0);
  for (double v : xb) X.push_back({v}), y.push_back(1);
  const double lambda = 0.3;
  auto m = lr::fit(X, {"x"}, y, {"A", "B"}, lambda);
  REQUIRE(m.converged);
  REQUIRE(m.dim() == 1);
  // The symmetric solution: w_A = -w_B, b_A = -b_B.
  CHECK(m.weights[0][1] == Approx(-m.weights[1][1]).epsilon(1e-10));
  CHECK(m.weights[0][0] == Approx(-m.weights[1][0]).epsilon(1e-10));
  // An independent solver of the equivalent binary problem on z = (x - mean) / sd:
  // p_A = σ(β0 + β1 z), minimise mean log-loss + (λ/4) β1² (since w_A = -w_B = β1 / 2).
  const std::size_t n = X.size();
  std::vector<double> z(n);
  double mu = 0, ss = 0;
  for (auto& r : X) mu += r[0];
  mu /= n;
  for (auto& r : X) ss += (r[0] - mu) * (r[0] - mu);
  double sd = std::sqrt(ss / n);
  for (std::size_t i = 0; i < n; ++i) z[i] = (X[i][0] - mu) / sd;
  double b0 = 0, b1 = 0;
  for (int it = 0; it < 100; ++it) {  // Newton in two unknowns, by hand
    double g0 = 0, g1 = 0, h00 = 0, h01 = 0, h11 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      double pa = 1 / (1 + std::exp(-(b0 + b1 * z[i]))), t = y[i] == 0 ? 1 : 0, w = pa * (1 - pa);
      g0 += (pa - t) / n, g1 += (pa - t) * z[i] / n;
      h00 += w / n, h01 += w * z[i] / n, h11 += w * z[i] * z[i] / n;
    }
    g1 += lambda / 2 * b1;
    h11 += lambda / 2;
    double det = h00 * h11 - h01 * h01;
    b0 -= (h11 * g0 - h01 * g1) / det;
    b1 -= (h00 * g1 - h01 * g0) / det;
  }
  CHECK(m.weights[0][0] - m.weights[1][0] == Approx(b0).epsilon(1e-8));
  CHECK(m.weights[0][1] - m.weights[1][1] == Approx(b1).epsilon(1e-8));
  // Optimality: with an unpenalised intercept the mean predicted p(A) is A's share, and
  // the penalised slope condition (1/n) Σ (p_A - [y=A]) z + λ w_A = 0 holds.
  double mean_pa = 0, slope = 0;
  for (std::size_t i = 0; i < n; ++i) {
    auto pr = lr::predict_row(m, X[i]);
    CHECK(pr[0] + pr[1] == Approx(1.0).epsilon(1e-14));
    mean_pa += pr[0] / n;
    slope += (pr[0] - (y[i] == 0 ? 1.0 : 0.0)) * z[i] / n;
  }
  CHECK(mean_pa == Approx(7.0 / 12).epsilon(1e-10));
  CHECK(slope + lambda * m.weights[0][1] == Approx(0.0).margin(1e-10));
  // Every small move of the parameters raises the objective.
  lr::Matrix Z = lr::standardise(X, m);
  lr::Problem pb{&Z, &y, 2, 1, lambda};
  auto theta = lr::theta_of(m);
  double J = pb.objective(theta);
  CHECK(J == Approx(m.objective).epsilon(1e-12));
  for (std::size_t q = 0; q < theta.size(); ++q)
    for (double d : {-1e-4, 1e-4}) {
      auto t2 = theta;
      t2[q] += d;
      CHECK(pb.objective(t2) > J);
    }
  auto t2 = theta;  // the same shift of every intercept: J does not change
  t2[0] += 0.5, t2[2] += 0.5;
  CHECK(pb.objective(t2) == Approx(J).epsilon(1e-12));
  // Only the intercepts: p = the class shares (3 : 1), closed form.
  lr::Matrix C = {{1.0}, {1.0}, {1.0}, {1.0}};
  auto c = lr::fit(C, {"const"}, {0, 0, 0, 1}, {"A", "B"}, 1.0);
  CHECK(c.dim() == 0);
  CHECK(lr::predict(c, {})[0] == Approx(0.75).epsilon(1e-10));
  CHECK(c.weights[0][0] == Approx(0.5 * std::log(3.0)).epsilon(1e-10));
}

TEST_CASE("place_learn: clip clamps standardised values in fit and prediction, and survives the payload", "[place_learn]") {
  // Column x separates the classes; a new room 100 training sds out.
  lr::Matrix X = {{0.0}, {0.1}, {0.2}, {0.9}, {1.0}, {1.1}};
  std::vector<int> y = {0, 0, 0, 1, 1, 1};
  lr::Options opt;
  opt.clip = 1.0;
  auto m = lr::fit(X, {"x"}, y, {"A", "B"}, 0.1, opt);
  auto free = lr::fit(X, {"x"}, y, {"A", "B"}, 0.1);
  REQUIRE(m.converged);
  CHECK(m.clip == 1.0);
  const double mu = m.mean[0], sd = m.sd[0];
  // Clamped: any value beyond mean + sd predicts what mean + sd predicts.
  CHECK(lr::predict(m, {mu + 100 * sd})[1] == Approx(lr::predict(m, {mu + sd})[1]).epsilon(1e-12));
  CHECK(lr::predict(m, {mu - 100 * sd})[0] == Approx(lr::predict(m, {mu - sd})[0]).epsilon(1e-12));
  CHECK(lr::predict(m, {mu + 100 * sd})[1] < 0.99);
  CHECK(lr::predict(free, {mu + 100 * sd})[1] > 1 - 1e-9);  // without it: certain
  // The fit saw clamped rows: its objective is the one on clamped standardised values.
  lr::Matrix Z = lr::standardise(X, m);
  for (auto& r : Z) CHECK(std::abs(r[0]) <= 1.0);
  lr::Problem pb{&Z, &y, 2, 1, 0.1};
  CHECK(pb.objective(lr::theta_of(m)) == Approx(m.objective).epsilon(1e-12));
  auto back = lr::from_payload(lr::to_payload(m));
  CHECK(back.clip == 1.0);
  CHECK(lr::predict(back, {mu + 100 * sd})[1] == Approx(lr::predict(m, {mu + 100 * sd})[1]).epsilon(1e-12));
  CHECK(lr::from_payload(lr::to_payload(free)).clip == 0);
  auto bad = nlohmann::json::parse(lr::to_payload(m));
  bad["clip"] = -1;
  CHECK_THROWS_WITH(lr::from_payload(bad.dump()), Catch::Contains("clip is negative"));
}

TEST_CASE("place_learn: stratified folds are balanced and depend on the seed only", "[place_learn]") {
  std::vector<int> y;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 7 + k; ++i) y.push_back(k);
  auto a = lr::stratified_folds(y, 3, 5, 11), b = lr::stratified_folds(y, 3, 5, 11), c = lr::stratified_folds(y, 3, 5, 12);
  CHECK(a == b);
  CHECK(a != c);
  std::map<int, std::map<int, int>> count;  // fold -> class -> rows
  for (std::size_t i = 0; i < y.size(); ++i) ++count[a[i]][y[i]];
  REQUIRE(count.size() == 5);
  for (int k = 0; k < 3; ++k) {
    int lo = 1 << 30, hi = 0;
    for (auto& [f, per] : count) lo = std::min(lo, per[k]), hi = std::max(hi, per[k]);
    CHECK(hi - lo <= 1);
  }
  // Cross-validation is deterministic for a seed.
  lr::Matrix X;
  std::vector<int> yy;
  three_clusters(X, yy, 6, 5);
  for (std::size_t i = 0; i < X.size(); i += 2) X[i][0] += 2.5;  // some overlap, so lambdas differ
  auto cv1 = lr::cross_validate(X, {"a", "b", "c"}, yy, {"p0", "p1", "p2"}, {0.01, 1, 100}, 4, 3);
  auto cv2 = lr::cross_validate(X, {"a", "b", "c"}, yy, {"p0", "p1", "p2"}, {0.01, 1, 100}, 4, 3);
  CHECK(cv1.accuracy == cv2.accuracy);
  CHECK(cv1.log_loss == cv2.log_loss);
  CHECK(cv1.fold == cv2.fold);
}

TEST_CASE("place_learn: Wilson interval, globs, tokens", "[place_learn]") {
  auto w = lr::wilson(8, 10);
  CHECK(w.first == Approx(0.490162).epsilon(1e-5));
  CHECK(w.second == Approx(0.943318).epsilon(1e-5));
  CHECK(lr::wilson(0, 5).first == 0.0);
  CHECK(lr::wilson(0, 5).second == Approx(0.434482).epsilon(1e-5));
  CHECK(lr::glob_match("ctx.*", "ctx.trash_bin.sc"));
  CHECK(lr::glob_match("ctx.*.sc", "ctx.trash_bin.sc"));
  CHECK_FALSE(lr::glob_match("ctx.*.sc", "ctx.trash_bin.cov50"));
  CHECK(lr::glob_match("geom.?idth", "geom.width"));
  CHECK_FALSE(lr::glob_match("geom.*", "present.desk"));
  CHECK(pf::token("trash bin") == "trash_bin");
  CHECK(pf::token("  Computer-Mouse ") == "computer_mouse");
  CHECK(pf::token("a / b") == "a_b");
}

TEST_CASE("place_learn: class statistics by hand, over reached candidates only", "[place_learn]") {
  // Reached: 0.95, 0.8, 0.6, 0.3, 0.1; the unreached 0.99 is a fill value and must not count.
  std::vector<float> pr = {0.95f, 0.8f, 0.99f, 0.6f, 0.3f, 0.1f};
  std::vector<uint8_t> reached = {1, 1, 0, 1, 1, 1};
  auto s = pf::class_stats(pr, reached);
  CHECK(s.reached == 5);
  CHECK(s.sc == Approx((0.95 + 0.8 + 0.6) / 5).epsilon(1e-6));  // mean 0.7833 x share 3/5
  CHECK(s.cov50 == Approx(0.6));
  CHECK(s.cov70 == Approx(0.4));
  CHECK(s.cov90 == Approx(0.2));
  CHECK(s.top10 == Approx(0.55).epsilon(1e-6));  // fewer than 10: all of them
  CHECK(s.max == Approx(0.95).epsilon(1e-6));
  CHECK(s.mean == Approx(0.55).epsilon(1e-6));
  // 120 candidates 0.00, 0.01, ...: top10 = mean of the 10 highest, top100 of 100.
  std::vector<float> many;
  for (int k = 0; k < 120; ++k) many.push_back(static_cast<float>(k) / 100);
  auto t = pf::class_stats(many, {});
  CHECK(t.top10 == Approx(1.145).epsilon(1e-5));     // 1.10 .. 1.19
  CHECK(t.top100 == Approx(0.695).epsilon(1e-5));    // 0.20 .. 1.19
  CHECK(pf::class_stats(pr, std::vector<uint8_t>(6, 0)).reached == 0);
}

TEST_CASE("place_learn: room geometry of a hand-made room, axis-aligned and rotated", "[place_learn]") {
  auto g = pf::room_geometry(box_room(0));
  CHECK(g.floor_area == Approx(8.0));       // 40 x 20 cells of 10 cm
  CHECK(g.footprint_area == Approx(8.0));
  CHECK(g.free_floor == Approx(750.0 / 800));  // the table covers 10 x 5 cells
  CHECK(g.ceiling == Approx(2.5));
  CHECK(g.length == Approx(3.9).epsilon(1e-6));  // cell centres 0.05 .. 3.95 (2nd-98th percentile)
  CHECK(g.width == Approx(1.9).epsilon(1e-6));
  CHECK(g.aspect == Approx(3.9 / 1.9).epsilon(1e-6));
  // Rotated by 30°: the grid sees it differently, the principal axes follow the room.
  auto r = pf::room_geometry(box_room(M_PI / 6));
  CHECK(r.floor_area == Approx(8.0).epsilon(0.15));
  CHECK(r.length == Approx(3.9).epsilon(0.05));
  CHECK(r.width == Approx(1.9).epsilon(0.08));
  CHECK(r.aspect == Approx(3.9 / 1.9).epsilon(0.1));
  CHECK(r.ceiling == Approx(2.5));
  // Presence counts labelled points in the cloud and in the removed points together.
  Scene s;
  s.classes = {{1, "trash bin"}, {2, "desk"}, {3, "trash bin"}};
  for (int k = 0; k < 20; ++k) s.cloud->push_back(point(0, 0, 0.1, 1));
  for (int k = 0; k < 15; ++k) s.removed->push_back(point(0, 0, 0.1, 3));
  CHECK(pf::labelled_points(s, s.labels_of("trash bin")) == 35);
  CHECK(pf::labelled_points(s, s.labels_of("desk")) == 0);
}

// ---- place.features through graphs ----------------------------------------------------------

TEST_CASE("place.features: context columns from hand-made probabilities equal place.score's Sc", "[place_learn]") {
  TempDir t;
  auto kb = t.file("kb.csv", "object,place,weight\ntrash bin,office,1\ncomputer mouse,office,1\n");
  auto probs = [](const std::string& id, const std::string& scene, const std::string& cls, const std::string& scores) {
    std::string labels;
    for (std::size_t i = 0, n = split(scores, ',').size(); i < n; ++i) labels += (i ? ",-1" : "-1");
    return node(id, "test.probabilities", p("scene", scene) + p("object_class", cls) + p("scores", scores) + p("labels", labels), {});
  };
  std::string g = "<graph>\n" + probs("a", "r1", "trash bin", "0.9,0.7,0.2,0.1") +
                  probs("b", "r1", "computer mouse", "0.6,0.1,0.1,0.1,0.1") + probs("c", "r2", "trash bin", "0.4,0.3") +
                  probs("d", "r2", "computer mouse", "0.95,0.9");
  std::string all = "a.probabilities b.probabilities c.probabilities d.probabilities";
  auto text = g + node("f", "place.features", p("prefix", "x_"), {{"probabilities", all}}) +
              node("s", "place.score", p("kb_file", kb), {{"probabilities", all}}) + "</graph>\n";
  auto r = run_graph_with(full_registry(), t, text, "features.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto f = r.get<Table>("f", "features");
  REQUIRE(f);
  CHECK(f->columns[0] == "scene");
  CHECK(f->columns[1] == "place");
  CHECK(f->columns.size() == 2 + 2 * 8);  // classes sorted: computer mouse, trash bin
  CHECK(f->columns[2] == "ctx.computer_mouse.sc");
  CHECK(f->rows.size() == 2);
  auto sc = r.get<Table>("s", "places");
  for (std::string room : {"r1", "r2"})
    for (std::string c : {"trash_bin", "computer_mouse"}) {
      std::string raw = c == "trash_bin" ? "trash bin" : "computer mouse";
      CHECK(num(*f, room, "ctx." + c + ".sc") == Approx(num(*sc, room, "Sc." + raw)).epsilon(1e-6));
    }
  CHECK(num(*f, "r1", "ctx.trash_bin.sc") == Approx(0.4).epsilon(1e-6));  // 0.8 x 2/4
  CHECK(num(*f, "r1", "ctx.trash_bin.cov70") == Approx(0.5));
  CHECK(num(*f, "r1", "ctx.trash_bin.cov90") == Approx(0.25));
  CHECK(num(*f, "r1", "ctx.trash_bin.top10") == Approx(0.475).epsilon(1e-6));
  CHECK(num(*f, "r1", "ctx.trash_bin.max") == Approx(0.9).epsilon(1e-6));
  CHECK(num(*f, "r2", "ctx.computer_mouse.cov90") == Approx(1.0));
  CHECK(num(*f, "r2", "ctx.trash_bin.sc") == 0.0);
  CHECK(cell(*f, "r1", "place").empty());
  CHECK(fs::exists(r.res.out_dir + "/x_room_features.csv"));
  CHECK(read_text_file(r.res.out_dir + "/x_room_features.csv") == f->to_csv());

  // classes restricts and orders.
  TempDir u;
  auto only = run_graph_with(full_registry(), u,
                             g + node("f", "place.features", p("classes", "trash bin"), {{"probabilities", all}}) + "</graph>\n",
                             "only.xml");
  REQUIRE(only.res.ok);
  CHECK(only.get<Table>("f", "features")->columns.size() == 2 + 8);
  CHECK(only.get<Table>("f", "features")->columns[2] == "ctx.trash_bin.sc");

  SECTION("a listed class without probabilities") {
    auto e = run_graph_with(full_registry(), u,
                            g + node("f", "place.features", p("classes", "trash bin,mug"), {{"probabilities", all}}) + "</graph>\n",
                            "mug.xml");
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("no probabilities for class 'mug'"));
  }
  SECTION("a room missing a class") {
    auto e = run_graph_with(full_registry(), u,
                            g + node("f", "place.features", "", {{"probabilities", "a.probabilities b.probabilities c.probabilities"}}) +
                                "</graph>\n",
                            "missing.xml");
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("room 'r2' has no probabilities for class 'computer mouse'"));
  }
  SECTION("nothing connected") {
    auto e = run_graph_with(full_registry(), u, g + node("f", "place.features", "", {}) + "</graph>\n", "none.xml");
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("nothing to describe"));
  }
  SECTION("train: a pattern that matches nothing names the columns; too few places") {
    auto e = run_graph_with(full_registry(), u,
                            g + node("f", "place.features", "", {{"probabilities", all}}) +
                                node("tr", "place.train", p("columns", "ctx.*,geom.*"), {{"features", "f.features"}}) + "</graph>\n",
                            "pattern.xml");
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("the pattern 'geom.*' matches no column (available: ctx.computer_mouse.sc, "));
    auto e2 = run_graph_with(full_registry(), u,
                             g + node("f", "place.features", "", {{"probabilities", all}}) +
                                 node("tr", "place.train", "", {{"features", "f.features"}}) + "</graph>\n",
                             "places.xml");
    CHECK_FALSE(e2.res.ok);
    CHECK_THAT(e2.res.error, Catch::Contains("needs rooms of at least 2 places"));
  }
}

// ---- end to end on synthetic rooms -------------------------------------------------------------

TEST_CASE("place.features -> place.train -> place.classify on synthetic rooms: geometry alone beats chance", "[place_learn]") {
  // 15 training rooms (3 per place) and 10 test rooms (2 per place) made apart.
  TempDir t;
  std::string g = "<graph seed=\"3\">\n" + synth("train", 15, 0) + synth("test", 10, 1000) +
                  node("train_world", "scene.transform", "", {{"scene", "train.scenes"}}) +
                  node("test_world", "scene.transform", "", {{"scene", "test.scenes"}}) +
                  node("rm", "scene.remove_objects", p("object_class", "trash bin"), {{"scene", "test_world.scene"}}) +
                  node("train_features", "place.features", p("prefix", "train_"), {{"scenes", "train_world.scene"}}) +
                  node("test_features", "place.features", p("prefix", "test_"), {{"scenes", "test_world.scene"}}) +
                  node("rm_features", "place.features", p("prefix", "rm_"), {{"scenes", "rm.scene"}}) +
                  node("fit", "place.train", p("columns", "geom.*") + p("folds", "3"), {{"features", "train_features.features"}}) +
                  node("classify", "place.classify", p("prefix", "test_"),
                       {{"model", "fit.model"}, {"features", "test_features.features"}}) +
                  "</graph>\n";
  auto r = run_graph(t, g);
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);

  // The model.
  auto model = r.get<Model>("fit", "model");
  REQUIRE(model);
  CHECK(model->format == "ctx3d-place-lr/1");
  CHECK(model->meta.at("places") == "bathroom,conference_room,corridor,kitchen,office");
  CHECK(model->meta.at("columns").find("geom.floor_area") != std::string::npos);
  CHECK(model->meta.at("columns").find("present.") == std::string::npos);
  auto manifest = read_json(r.res.out_dir + "/manifest.json");
  auto fit = node_of(manifest, "fit")["metrics"]["_"];
  INFO(fit.dump());
  CHECK(fit["rooms"].get<double>() == 15);
  CHECK(fit["places"].get<double>() == 5);
  CHECK(fit["columns"].get<double>() == 7);
  CHECK(fit["cv_accuracy"].get<double>() >= 0.5);
  CHECK(std::stod(model->meta.at("cv_accuracy")) == Approx(fit["cv_accuracy"].get<double>()));
  CHECK(fs::exists(r.res.out_dir + "/place_cv.csv"));

  // The held-out rooms: well above the chance of always answering one place (0.2).
  auto m = r.get<Metrics>("classify", "metrics");
  REQUIRE(m);
  INFO(read_text_file(r.res.out_dir + "/test_places.csv") << read_text_file(r.res.out_dir + "/test_confusion.csv"));
  CHECK(m->at("rooms") == 10);
  CHECK(m->at("rooms_with_truth") == 10);
  CHECK(m->at("chance_most_frequent_place") == Approx(0.2));
  CHECK(m->at("accuracy") >= 0.5);  // measured 0.7 (7 of 10; Wilson 0.40-0.89)
  CHECK(m->at("accuracy_lo") > 0.2);
  CHECK(m->at("accuracy_lo") <= m->at("accuracy"));
  CHECK(m->at("accuracy_hi") >= m->at("accuracy"));
  CHECK(m->at("recall.bathroom") == 1.0);  // the smallest rooms
  CHECK(m->at("recall.corridor") == 1.0);  // the longest
  auto places = r.get<Table>("classify", "places");
  REQUIRE(places->rows.size() == 10);
  REQUIRE(places->columns.size() == 3 + 5);
  for (auto& row : places->rows) {
    double s = 0;
    for (std::size_t k = 3; k < row.size(); ++k) s += std::stod(row[k]);
    CHECK(s == Approx(1.0).epsilon(1e-9));
  }
  auto js = read_json(r.res.out_dir + "/test_places.json");
  CHECK(js["chance"]["kind"].get<std::string>().find("most frequent true place") != std::string::npos);
  CHECK(js["accuracy"]["value"].get<double>() == Approx(m->at("accuracy")));
  auto conf = read_text_file(r.res.out_dir + "/test_confusion.csv");
  CHECK(conf.rfind("true\\predicted,bathroom,conference_room,corridor,kitchen,office\n", 0) == 0);

  // present.* equals the generator's objects (objects.csv, points >= 30), in both sets;
  // and after scene.remove_objects the removed bins are still present, the geometry not
  // far off.
  auto check_present = [&](const std::string& set, std::size_t rooms) {
    auto f = r.get<Table>(set + "_features", "features");
    REQUIRE(f);
    REQUIRE(f->rows.size() == rooms);
    std::size_t checked = 0, present = 0;
    for (auto& row : f->rows) {
      auto objects = generator_points(r.res.out_dir + "/scenes/" + row[0] + ".objects.csv");
      for (std::size_t c = 0; c < f->columns.size(); ++c) {
        if (f->columns[c].rfind("present.", 0) != 0) continue;
        std::string tok = f->columns[c].substr(8);
        std::size_t n = 0;
        for (auto& [cls, pts] : objects)
          if (pf::token(cls) == tok) n += pts;
        INFO(row[0] << " " << f->columns[c] << ": generator " << n << " points");
        CHECK(row[c] == (n >= 30 ? "1" : "0"));
        ++checked;
        present += row[c] == "1";
      }
      CHECK(row[1] == row[0].substr(row[0].find('_', row[0].find('_') + 1) + 1));  // the place from the id
    }
    CHECK(checked > rooms * 5);
    CHECK(present > rooms * 3);
  };
  check_present("train", 15);
  check_present("test", 10);
  auto te = r.get<Table>("test_features", "features"), rm = r.get<Table>("rm_features", "features");
  CHECK(te->columns == rm->columns);
  std::size_t bins = 0;
  for (auto& row : te->rows) {
    CHECK(cell(*rm, row[0], "present.trash_bin") == cell(*te, row[0], "present.trash_bin"));
    bins += cell(*te, row[0], "present.trash_bin") == "1";
    CHECK(num(*rm, row[0], "geom.footprint_area") == Approx(num(*te, row[0], "geom.footprint_area")).epsilon(0.05));
    std::shared_ptr<const Scene> sc;
    for (std::size_t k = 0; k < r.count("rm", "scene"); ++k)
      if (r.get<Scene>("rm", "scene", k)->id == row[0]) sc = r.get<Scene>("rm", "scene", k);
    REQUIRE(sc);
    if (cell(*te, row[0], "present.trash_bin") == "1") {  // every bin point left the cloud
      std::size_t in_cloud = 0;
      auto ids = sc->labels_of("trash bin");
      for (auto& q : *sc->cloud) in_cloud += std::count(ids.begin(), ids.end(), q.label);
      CHECK(in_cloud == 0);
      CHECK(pf::labelled_points(*sc, ids) >= 30);
    }
  }
  CHECK(bins >= 5);
}

TEST_CASE("place.train / place.classify: rooms of an unseen place count wrong, missing columns, too few rooms", "[place_learn]") {
  TempDir t;
  // Train on offices and bathrooms only (2 each); test rooms include a corridor.
  std::string g = "<graph seed=\"5\">\n" + synth("train", 4, 0, "office,bathroom", p("write", "false")) +
                  synth("test", 3, 1000, "office,bathroom,corridor", p("write", "false")) +
                  node("train_world", "scene.transform", "", {{"scene", "train.scenes"}}) +
                  node("test_world", "scene.transform", "", {{"scene", "test.scenes"}}) +
                  node("train_features", "place.features", p("prefix", "train_"), {{"scenes", "train_world.scene"}}) +
                  node("test_features", "place.features", p("prefix", "test_"), {{"scenes", "test_world.scene"}}) +
                  node("fit", "place.train", p("columns", "geom.floor_area,geom.length"), {{"features", "train_features.features"}}) +
                  node("classify", "place.classify", "", {{"model", "fit.model"}, {"features", "test_features.features"}});
  auto r = run_graph(t, g + "</graph>\n");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto m = r.get<Metrics>("classify", "metrics");
  CHECK(m->at("rooms_unseen_place") == 1);
  CHECK(m->at("recall.corridor") == 0.0);
  CHECK(m->at("accuracy") <= 2.0 / 3 + 1e-12);
  CHECK_THAT(r.log, Catch::Contains("a 'corridor', a place the model was never trained on: counted wrong"));
  CHECK(r.get<Model>("fit", "model")->meta.at("columns") == "geom.floor_area,geom.length");
  CHECK(node_of(read_json(r.res.out_dir + "/manifest.json"), "fit")["metrics"]["_"]["folds"].get<double>() == 4);

  {  // the held-out table lacks the model's columns
    TempDir u;
    // The test rooms described by probabilities only: no geom.* columns.
    std::string h = "<graph seed=\"5\">\n" + synth("train", 4, 0, "office,bathroom", p("write", "false")) +
                    node("train_world", "scene.transform", "", {{"scene", "train.scenes"}}) +
                    node("train_features", "place.features", "", {{"scenes", "train_world.scene"}}) +
                    node("fit", "place.train", p("columns", "geom.*"), {{"features", "train_features.features"}}) +
                    node("pr", "test.probabilities", p("scene", "x") + p("object_class", "mug") + p("scores", "0.5") + p("labels", "1"), {}) +
                    node("test_features", "place.features", p("prefix", "test_"), {{"probabilities", "pr.probabilities"}}) +
                    node("classify", "place.classify", "", {{"model", "fit.model"}, {"features", "test_features.features"}}) +
                    "</graph>\n";
    auto e = run_graph_with(full_registry(), u, h, "missing.xml");
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("lacks 7 of the model's columns: geom.floor_area, geom.footprint_area"));
  }
  {  // one training room of a place
    TempDir u;
    std::string h = "<graph seed=\"5\">\n" + synth("train", 3, 0, "office,bathroom", p("write", "false")) +
                    node("train_world", "scene.transform", "", {{"scene", "train.scenes"}}) +
                    node("train_features", "place.features", "", {{"scenes", "train_world.scene"}}) +
                    node("fit", "place.train", p("columns", "geom.*"), {{"features", "train_features.features"}}) +
                    "</graph>\n";
    auto e = run_graph(u, h);
    CHECK_FALSE(e.res.ok);
    CHECK_THAT(e.res.error, Catch::Contains("at least 2 training rooms per place; too few: bathroom (1)"));
  }
}

TEST_CASE("place.features joins probabilities with the scenes by room id, place.train learns from ctx columns", "[place_learn]") {
  // Rooms train_000_office, train_001_bathroom, train_002_office, train_003_bathroom; a
  // "mug" context that is strong in offices only.
  auto probs = [](const std::string& id, const std::string& scene, const std::string& scores) {
    std::string labels;
    for (std::size_t i = 0, n = split(scores, ',').size(); i < n; ++i) labels += (i ? ",-1" : "-1");
    return node(id, "test.probabilities", p("scene", scene) + p("object_class", "mug") + p("scores", scores) + p("labels", labels), {});
  };
  std::string head = "<graph seed=\"2\">\n" + synth("train", 4, 0, "office,bathroom", p("write", "false")) +
                     node("world", "scene.transform", "", {{"scene", "train.scenes"}}) +
                     probs("a", "train_000_office", "0.9,0.8,0.3") + probs("b", "train_001_bathroom", "0.2,0.1,0.1") +
                     probs("c", "train_002_office", "0.95,0.6,0.7") + probs("d", "train_003_bathroom", "0.3,0.4,0.1");
  std::string all = "a.probabilities b.probabilities c.probabilities d.probabilities";
  TempDir t;
  auto r = run_graph_with(full_registry(), t,
                          head + node("f", "place.features", "", {{"probabilities", all}, {"scenes", "world.scene"}}) +
                              node("fit", "place.train", p("columns", "ctx.*") + p("folds", "2"), {{"features", "f.features"}}) +
                              "</graph>\n",
                          "join.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto f = r.get<Table>("f", "features");
  REQUIRE(f);
  CHECK(f->columns.size() == 2 + 8 + 7 + 1);  // ctx.mug.*, geom.*, present.mug
  CHECK(f->columns.back() == "present.mug");
  CHECK(cell(*f, "train_001_bathroom", "place") == "bathroom");
  CHECK(num(*f, "train_002_office", "ctx.mug.sc") == Approx((0.95 + 0.6 + 0.7) / 3).epsilon(1e-6));
  CHECK(num(*f, "train_001_bathroom", "present.mug") == 0);  // bathrooms have no mugs
  CHECK(num(*f, "train_001_bathroom", "geom.floor_area") < num(*f, "train_000_office", "geom.floor_area"));
  auto fit = node_of(read_json(r.res.out_dir + "/manifest.json"), "fit")["metrics"]["_"];
  CHECK(fit["train_accuracy"].get<double>() == 1.0);
  CHECK(fit["cv_accuracy"].get<double>() == 1.0);
  CHECK(fit["columns"].get<double>() >= 4);

  TempDir u;
  auto e = run_graph_with(full_registry(), u,
                          head + probs("x", "elsewhere", "0.5") +
                              node("f", "place.features", "", {{"probabilities", all + " x.probabilities"}, {"scenes", "world.scene"}}) +
                              "</graph>\n",
                          "stray.xml");
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("room 'elsewhere' has probabilities but is not among the scenes"));
  // Rooms without scenes have no place: training says where the place comes from.
  TempDir v;
  auto n = run_graph_with(full_registry(), v,
                          head + node("f", "place.features", "", {{"probabilities", all}}) +
                              node("fit", "place.train", "", {{"features", "f.features"}}) + "</graph>\n",
                          "noplace.xml");
  CHECK_FALSE(n.res.ok);
  CHECK_THAT(n.res.error, Catch::Contains("no training room has a place"));
}

// ---- paired comparison (place.compare) ---------------------------------------------------------

TEST_CASE("place_paired: exact McNemar p-values by hand", "[place_learn]") {
  // b = 0, c = 6: both tails of Binomial(6, 1/2) at 0 and 6, 2 (1/2)^6.
  CHECK(pp::mcnemar_exact(0, 6) == Approx(0.03125).epsilon(1e-12));
  CHECK(pp::mcnemar_exact(6, 0) == Approx(0.03125).epsilon(1e-12));
  // b = c: p = 1, also with no discordant room at all.
  CHECK(pp::mcnemar_exact(3, 3) == 1.0);
  CHECK(pp::mcnemar_exact(0, 0) == 1.0);
  CHECK(pp::mcnemar_exact(1, 0) == 1.0);  // 2 * 1/2
  // b = 1, c = 5: 2 (1 + 6) / 64; b = 2, c = 8: 2 (1 + 10 + 45) / 1024.
  CHECK(pp::mcnemar_exact(1, 5) == Approx(14.0 / 64).epsilon(1e-12));
  CHECK(pp::mcnemar_exact(8, 2) == Approx(112.0 / 1024).epsilon(1e-12));
  // Exactly, not within rounding (the table prints them): 2 (1 + 10 + 45 + 120 + 210) / 1024,
  // and b = 4, c = 3 is 1 exactly; beyond 1000 discordant rooms the log-space sum.
  CHECK(pp::mcnemar_exact(4, 6) == 0.75390625);
  CHECK(pp::mcnemar_exact(4, 3) == 1.0);
  CHECK(pp::mcnemar_exact(480, 560) == Approx(0.0144).margin(0.002));
  // b = 1, c = 3 (the size of difference the place table shows): 2 (1 + 4) / 16.
  CHECK(pp::mcnemar_exact(1, 3) == Approx(10.0 / 16).epsilon(1e-12));
  // Against integer binomial coefficients: b = 10, c = 20.
  uint64_t C = 1, tail = 0;  // C(30, j)
  for (int j = 0; j <= 10; ++j) {
    tail += C;
    C = C * static_cast<uint64_t>(30 - j) / static_cast<uint64_t>(j + 1);
  }
  CHECK(pp::mcnemar_exact(10, 20) == Approx(2.0 * static_cast<double>(tail) / std::pow(2.0, 30)).epsilon(1e-10));
  // Large n stays finite (no 0.5^n underflow), and a lopsided split is tiny.
  double big = pp::mcnemar_exact(600, 700);
  CHECK(big > 0.005);
  CHECK(big < 0.01);
  CHECK(pp::mcnemar_exact(0, 2000) == 0.0);
  CHECK_THROWS(pp::mcnemar_exact(-1, 2));
}

TEST_CASE("place_paired: the exact paired-bootstrap interval on tiny known cases", "[place_learn]") {
  {  // 2 rooms: one only A gets right, one both. X ~ Bin(2, 1/2), diff = X / 2.
    std::vector<bool> a = {true, true}, b = {false, true};
    auto k = pp::count(a, b);
    CHECK(k.only_a == 1);
    CHECK(k.only_b == 0);
    CHECK(k.diff() == 0.5);
    auto d = pp::exact_bootstrap_distribution(k);
    REQUIRE(d.size() == 3);
    CHECK(d[0] == Approx(0.25));
    CHECK(d[1] == Approx(0.5));
    CHECK(d[2] == Approx(0.25));
    auto ci = pp::exact_bootstrap_interval(k, 0.05);
    CHECK(ci.lo == 0.0);
    CHECK(ci.hi == 1.0);
    ci = pp::exact_bootstrap_interval(k, 0.6);  // quantiles 0.3 and 0.7: both at 1/2
    CHECK(ci.lo == 0.5);
    CHECK(ci.hi == 0.5);
  }
  {  // 3 rooms: only A, only B, both wrong. (X, Y, Z) ~ Multinomial(3; 1/3, 1/3, 1/3):
     // P(X - Y = 0) = 7/27, ±1: 6/27, ±2: 3/27, ±3: 1/27.
    std::vector<bool> a = {true, false, false}, b = {false, true, false};
    auto k = pp::count(a, b);
    auto d = pp::exact_bootstrap_distribution(k);
    REQUIRE(d.size() == 7);
    CHECK(d[0] == Approx(7.0 / 27));
    CHECK(d[1] == Approx(6.0 / 27));
    CHECK(d[-1] == Approx(6.0 / 27));
    CHECK(d[2] == Approx(3.0 / 27));
    CHECK(d[-3] == Approx(1.0 / 27));
    auto ci = pp::exact_bootstrap_interval(k, 0.05);  // P(D <= -3) = 1/27 >= 0.025; P(D <= 2) = 26/27 < 0.975
    CHECK(ci.lo == Approx(-1.0));
    CHECK(ci.hi == Approx(1.0));
    ci = pp::exact_bootstrap_interval(k, 0.2);  // P(D <= -2) = 4/27 >= 0.1; P(D <= 1) = 23/27 < 0.9
    CHECK(ci.lo == Approx(-2.0 / 3));
    CHECK(ci.hi == Approx(2.0 / 3));
  }
  {  // no discordant room: the difference is 0 in every resample
    std::vector<bool> a = {true, false, true}, b = a;
    auto ci = pp::exact_bootstrap_interval(pp::count(a, b), 0.05);
    CHECK(ci.lo == 0.0);
    CHECK(ci.hi == 0.0);
  }
  {  // 50 rooms, b = 2, c = 4: the distribution sums to 1 with mean (b - c); seeded
     // resamples are reproducible and approach the exact interval.
    std::vector<bool> a(50, true), b(50, true);
    a[0] = a[1] = a[2] = a[3] = false;
    b[10] = b[11] = false;
    auto k = pp::count(a, b);
    CHECK(k.only_a == 2);
    CHECK(k.only_b == 4);
    CHECK(k.acc_a() == 0.92);
    CHECK(k.acc_b() == 0.96);
    auto d = pp::exact_bootstrap_distribution(k);
    double sum = 0, mean = 0;
    for (auto& [v, pr] : d) sum += pr, mean += v * pr;
    CHECK(sum == Approx(1.0).epsilon(1e-12));
    CHECK(mean == Approx(-2.0).epsilon(1e-9));
    auto ex = pp::exact_bootstrap_interval(k, 0.05);
    auto s1 = pp::sampled_bootstrap_interval(a, b, 0.05, 20000, 7), s2 = pp::sampled_bootstrap_interval(a, b, 0.05, 20000, 7);
    CHECK(s1.lo == s2.lo);
    CHECK(s1.hi == s2.hi);
    CHECK(std::fabs(s1.lo - ex.lo) <= 0.02 + 1e-12);  // within one room of 50
    CHECK(std::fabs(s1.hi - ex.hi) <= 0.02 + 1e-12);
    CHECK(ex.lo < k.diff());
    CHECK(ex.hi > k.diff());
    CHECK(ex.lo >= -0.2);
    CHECK(ex.hi <= 0.08);
  }
  CHECK_THROWS(pp::count({true}, {true, false}));
}

namespace {

struct PlacesContext : FakeContext {
  using FakeContext::FakeContext;
  std::vector<std::pair<std::string, DataPtr>> items;
  std::vector<std::pair<std::string, DataPtr>> gather_data(const std::string&) const override { return items; }
  bool connected(const std::string& port) const override { return port == "places" ? !items.empty() : in.count(port) > 0; }
};

// A places table: room r is right when right[r] == '1'; truth cycles over two places.
std::shared_ptr<Table> places_table(const std::string& right, const std::string& unknown_room = "") {
  auto t = std::make_shared<Table>();
  t->columns = {"scene", "true_place", "predicted_place", "p.office"};
  for (std::size_t r = 0; r < right.size(); ++r) {
    std::string truth = r % 2 ? "kitchen" : "office", other = r % 2 ? "office" : "kitchen";
    t->rows.push_back({"room_" + std::to_string(r), truth, right[r] == '1' ? truth : other, "0.5"});
  }
  if (!unknown_room.empty()) t->rows.push_back({unknown_room, "", "office", "0.5"});
  return t;
}

const StageInfo& compare_stage() {
  auto* info = stage_registry().find("place.compare");
  REQUIRE(info);
  return *info;
}

}  // namespace

TEST_CASE("place.compare: a hand-made paired table, verdicts in words, metrics and CSV", "[place_learn]") {
  TempDir t;
  PlacesContext ctx(compare_stage(), t.path.string());
  // 10 rooms. geometry right on all but room 9; learned wrong on rooms 0-5 and right on
  // 6-9, so against geometry b = 1 (room 9), c = 6 (rooms 0-5): p = 2 (1 + 7) / 128;
  // combined equals geometry except room 9 right and room 8 wrong (b = 1, c = 1).
  ctx.items = {{"", places_table("0000001111", "spare")}, {"", places_table("1111111101")}, {"", places_table("1111111110")}};
  ctx.set("methods", "learned,combined,geometry");
  ctx.set("reference", "geometry");
  ctx.set("pairs", "learned:combined,combined:learned,geometry:learned");  // repeats are dropped
  ctx.run();
  auto tab = data_cast<Table>(ctx.out.at("paired"));
  REQUIRE(tab);
  REQUIRE(tab->rows.size() == 3);
  CHECK(tab->columns == std::vector<std::string>{"method_a", "method_b", "rooms", "acc_a", "acc_b", "diff", "ci_lo",
                                                 "ci_hi", "b", "c", "p_mcnemar", "verdict"});
  CHECK(tab->rows[0][0] == "learned");
  CHECK(tab->rows[0][1] == "geometry");
  CHECK(tab->rows[1][0] == "combined");
  CHECK(tab->rows[2][0] == "learned");
  CHECK(tab->rows[2][1] == "combined");
  auto& m = ctx.metrics;
  CHECK(m.at("rooms") == 10);
  CHECK(m.at("learned_vs_geometry.acc_a") == Approx(0.4));
  CHECK(m.at("learned_vs_geometry.acc_b") == Approx(0.9));
  CHECK(m.at("learned_vs_geometry.b") == 1);
  CHECK(m.at("learned_vs_geometry.c") == 6);
  CHECK(m.at("learned_vs_geometry.diff") == Approx(-0.5));
  CHECK(m.at("learned_vs_geometry.p_mcnemar") == Approx(16.0 / 128));  // not below 0.05
  CHECK(m.at("learned_vs_geometry.significant") == 0);
  CHECK(m.at("learned_vs_geometry.ci_hi") < 0);  // the interval alone would call it
  CHECK(m.at("combined_vs_geometry.b") == 1);
  CHECK(m.at("combined_vs_geometry.c") == 1);
  CHECK(m.at("combined_vs_geometry.p_mcnemar") == 1.0);
  CHECK(m.at("combined_vs_geometry.diff") == 0.0);
  CHECK(m.at("learned_vs_combined.b") == 1);  // room 8
  CHECK(m.at("learned_vs_combined.c") == 6);
  CHECK(tab->rows[1][11] == "no significant difference");
  CHECK(ctx.warnings.size() == 1);  // the room without a place
  CHECK_THAT(ctx.warnings[0], Catch::Contains("method 'learned': 1 room(s) without a true place left out"));
  REQUIRE(ctx.logs.size() == 3);
  CHECK_THAT(ctx.logs[0], Catch::Contains("learned vs geometry on 10 rooms: accuracy 0.400 vs 0.900, difference -0.500"));
  CHECK_THAT(ctx.logs[0], Catch::Contains("rooms only learned gets right: 1, only geometry: 6"));
  CHECK_THAT(ctx.logs[0], Catch::Contains("exact McNemar p = 0.125: no significant difference"));
  std::ifstream in(t / "place_paired.csv");
  REQUIRE(in);
  std::string head;
  std::getline(in, head);
  CHECK(head == "method_a,method_b,rooms,acc_a,acc_b,diff,ci_lo,ci_hi,b,c,p_mcnemar,verdict");

  // One more discordant room (b = 0, c = 6): p = 0.03125, "geometry beats learned".
  PlacesContext c2(compare_stage(), t.path.string());
  c2.items = {{"", places_table("000000111111")}, {"", places_table("111111111111")}};
  c2.set("methods", "learned,geometry");
  c2.run();  // neither reference nor pairs: every pair
  CHECK(c2.metrics.at("learned_vs_geometry.p_mcnemar") == Approx(0.03125));
  CHECK(c2.metrics.at("learned_vs_geometry.significant") == 1);
  CHECK(data_cast<Table>(c2.out.at("paired"))->rows[0][11] == "geometry beats learned");
  CHECK_THAT(c2.logs[0], Catch::Contains(": geometry beats learned"));
  // The seeded bootstrap: reproducible, close to the exact interval.
  PlacesContext c3(compare_stage(), t.path.string()), c4(compare_stage(), t.path.string());
  for (auto* c : {&c3, &c4}) {
    c->items = c2.items;
    c->set("methods", "learned,geometry");
    c->set("interval", "bootstrap");
    c->set("resamples", "4000");
    c->run();
  }
  CHECK(c3.metrics.at("learned_vs_geometry.ci_lo") == c4.metrics.at("learned_vs_geometry.ci_lo"));
  CHECK(c3.metrics.at("learned_vs_geometry.ci_hi") == c4.metrics.at("learned_vs_geometry.ci_hi"));
  CHECK(std::fabs(c3.metrics.at("learned_vs_geometry.ci_lo") - c2.metrics.at("learned_vs_geometry.ci_lo")) <= 1.0 / 12 + 1e-12);
  CHECK(c3.metrics.at("learned_vs_geometry.p_mcnemar") == c2.metrics.at("learned_vs_geometry.p_mcnemar"));
}

TEST_CASE("place.compare: the errors a user meets", "[place_learn]") {
  auto fails = [](std::vector<std::shared_ptr<Table>> tables, const std::string& methods, const std::string& pairs = "",
                  const std::string& reference = "") {
    PlacesContext c(compare_stage(), "");
    for (auto& t : tables) c.items.emplace_back("", t);
    c.set("methods", methods);
    if (!pairs.empty()) c.set("pairs", pairs);
    if (!reference.empty()) c.set("reference", reference);
    try {
      c.run();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto a = places_table("1100"), b = places_table("1010");
  CHECK_THAT(fails({a, b}, "learned"), Catch::Contains("names 1 methods (learned) for 2 places sources"));
  CHECK_THAT(fails({a, b}, "x,x"), Catch::Contains("names a method twice"));
  CHECK_THAT(fails({a, places_table("101")}, "a,b"), Catch::Contains("room 'room_3' is scored by 'a' but not by 'b'"));
  CHECK_THAT(fails({places_table("101"), a}, "a,b"), Catch::Contains("room 'room_3' is scored by 'b' but not by 'a'"));
  CHECK_THAT(fails({a, b}, "a,b", "a-b"), Catch::Contains("'a-b' is not of the form A:B"));
  CHECK_THAT(fails({a, b}, "a,b", "a:c"), Catch::Contains("'c' is not among the methods (a, b)"));
  CHECK_THAT(fails({a, b}, "a,b", "", "geometry"), Catch::Contains("reference: 'geometry' is not among the methods"));
  CHECK_THAT(fails({a, b}, "a,b", "a:a"), Catch::Contains("compares a method with itself"));
  CHECK_THAT(fails({a}, "a", "", "a"), Catch::Contains("no pair to compare"));
  auto other = places_table("1100");
  other->rows[0][1] = "bathroom";
  CHECK_THAT(fails({a, other}, "a,b"), Catch::Contains("room 'room_0' is a 'office' for 'a' but a 'bathroom' for 'b'"));
  auto nocol = std::make_shared<Table>();
  nocol->columns = {"scene", "place"};
  CHECK_THAT(fails({a, nocol}, "a,b"), Catch::Contains("need the columns scene, true_place and predicted_place"));
}

TEST_CASE("place_learn: lambda by cross-validated accuracy or log-loss, ties to the larger lambda", "[place_learn]") {
  lr::CvResult cv;
  cv.lambdas = {0.001, 0.01, 0.1, 1};
  cv.accuracy = {0.9, 0.9, 0.85, 0.7};
  cv.log_loss = {0.8, 0.5, 0.4, 0.4};
  CHECK(lr::select_lambda(cv, lr::Select::accuracy) == 1);  // 0.9 twice: the larger lambda
  CHECK(lr::select_lambda(cv, lr::Select::log_loss) == 3);  // 0.4 twice: the larger lambda
  // In a run: select=log_loss picks the row of place_cv.csv with the lowest log-loss, and
  // the default still picks by accuracy (the other choice reported as a metric).
  lr::Matrix X;
  std::vector<int> y;
  three_clusters(X, y, 8, 9);
  for (std::size_t i = 0; i < X.size(); i += 3) X[i][0] += 3;  // overlap
  auto full = lr::cross_validate(X, {"a", "b", "c"}, y, {"p0", "p1", "p2"}, {0.001, 0.1, 10}, 4, 5);
  CHECK(full.best == lr::select_lambda(full, lr::Select::accuracy));
  auto t = std::make_shared<Table>();
  t->columns = {"scene", "place", "a", "b", "c"};
  for (std::size_t i = 0; i < X.size(); ++i)
    t->rows.push_back({"r" + std::to_string(i), "p" + std::to_string(y[i]), Param::format_number(X[i][0]),
                       Param::format_number(X[i][1]), Param::format_number(X[i][2])});
  auto* info = stage_registry().find("place.train");
  REQUIRE(info);
  std::map<std::string, std::map<std::string, double>> got;
  for (std::string sel : {"accuracy", "log_loss"}) {
    TempDir d;
    FakeContext c(*info, d.path.string());
    c.in["features"] = t;
    c.set("columns", "a,b,c");
    c.set("lambda", "0.001,0.1,10");
    c.set("folds", "4");
    c.set("select", sel);
    c.run();
    got[sel] = c.metrics;
    // the chosen row of place_cv.csv has the extreme of its criterion
    std::ifstream in(d / "place_cv.csv");
    REQUIRE(in);
    std::string line;
    std::getline(in, line);
    double best_acc = -1, best_ll = 1e300, chosen_acc = -1, chosen_ll = -1;
    while (std::getline(in, line)) {
      auto f = split(line, ',');
      REQUIRE(f.size() == 4);
      double acc = std::stod(f[1]), ll = std::stod(f[2]);
      best_acc = std::max(best_acc, acc), best_ll = std::min(best_ll, ll);
      if (f[3] == "1") chosen_acc = acc, chosen_ll = ll;
    }
    if (sel == "accuracy") CHECK(chosen_acc == best_acc);
    else CHECK(chosen_ll == best_ll);
    auto m = data_cast<Model>(c.out.at("model"));
    CHECK(m->meta.at("select") == sel);
  }
  CHECK(got["accuracy"].at("lambda_by_log_loss") == got["log_loss"].at("lambda"));
  CHECK(got["log_loss"].at("lambda_by_accuracy") == got["accuracy"].at("lambda"));
  CHECK(got["log_loss"].at("cv_log_loss") <= got["accuracy"].at("cv_log_loss"));
}
