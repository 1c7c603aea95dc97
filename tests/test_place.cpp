// place.score on hand-computed rooms (thesis eqs. 4.3, 4.4; pairs, eq. 4.2; the calibrated,
// presence and naive-Bayes methods) and place.kb from the SUN RGB-D statistics, the NYU40
// presence tables and annotated rooms, merged; bad knowledge bases get clear errors.
// The arithmetic is also checked directly through the plugins' header-only helpers.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <sstream>

#include "../plugins/common/csv.hpp"
#include "../plugins/place_kb/kb_sources.hpp"
#include "../plugins/place_score/place_methods.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
struct Room {
  std::string scene, cls, scores;
  std::string labels = "";  // +1 / -1 per candidate; empty: all -1
};
std::string prm(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }
// test.probabilities nodes (ids prefix0, prefix1, ...) for rooms; returns their outputs.
std::string prob_nodes(std::string& g, const std::vector<Room>& rooms, const std::string& prefix) {
  std::string probs;
  int k = 0;
  for (auto& r : rooms) {
    std::string id = prefix + std::to_string(k++), labels;
    for (std::size_t i = 0, n = split(r.scores, ',').size(); i < n; ++i) labels += (i ? ",-1" : "-1");
    if (!r.labels.empty()) labels = r.labels;
    g += "  <node id=\"" + id + "\" stage=\"test.probabilities\"><param name=\"scene\" value=\"" + r.scene +
         "\"/><param name=\"object_class\" value=\"" + r.cls + "\"/><param name=\"scores\" value=\"" + r.scores +
         "\"/><param name=\"labels\" value=\"" + labels + "\"/></node>\n";
    probs += id + ".probabilities ";
  }
  return probs;
}
// place.score on rooms' probabilities; `extra` parameters, optional reference rooms, and
// optionally the rooms themselves read from `scenes_dir` (tiny PCDs with sidecars).
GraphRun score(const TempDir& t, const std::vector<Room>& rooms, const std::string& kb_file, double threshold = 0.5,
               const std::string& extra = "", const std::vector<Room>& reference = {}, const std::string& scenes_dir = "") {
  static int runs = 0;
  std::string g = "<graph>\n";
  auto probs = prob_nodes(g, rooms, "p"), refs = prob_nodes(g, reference, "q");
  if (!scenes_dir.empty())
    g += "  <node id=\"read\" stage=\"scene.read\">" + prm("path", scenes_dir) + prm("glob", "*.pcd") + "</node>\n";
  g += "  <node id=\"place\" stage=\"place.score\"><param name=\"kb_file\" value=\"" + kb_file +
       "\"/><param name=\"threshold\" value=\"" + std::to_string(threshold) + "\"/>" + extra;
  if (!probs.empty()) g += "<input port=\"probabilities\" from=\"" + probs + "\"/>";
  if (!refs.empty()) g += "<input port=\"reference\" from=\"" + refs + "\"/>";
  if (!scenes_dir.empty()) g += "<input port=\"scenes\" from=\"read.scenes\"/>";
  g += "</node>\n</graph>\n";
  return run_graph_with(full_registry(), t, g, "place" + std::to_string(rooms.size()) + "_" + std::to_string(runs++) + ".xml");
}
// A room as an ASCII PCD with an NYU-style sidecar (scene_type, label legend): `count`
// points per class, plus 100 unlabelled ones (scene.read wants 100 valid points).
void write_room(const TempDir& t, const std::string& dir, const std::string& id, const std::string& type,
                const std::vector<std::pair<std::string, int>>& count) {
  std::ostringstream pts, legend;
  int n = 0;
  for (int k = 0; k < 100; ++k, ++n) pts << k * 0.01 << " 0 1 0 0\n";
  for (std::size_t c = 0; c < count.size(); ++c) {
    legend << "label " << c + 1 << " " << count[c].first << "\n";
    for (int k = 0; k < count[c].second; ++k, ++n) pts << k * 0.01 << " " << (c + 1) * 0.1 << " 1 0 " << c + 1 << "\n";
  }
  t.file(dir + "/" + id + ".pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
                                  "COUNT 1 1 1 1 1\nWIDTH " + std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
                                  std::to_string(n) + "\nDATA ascii\n" + pts.str());
  t.file(dir + "/" + id + ".txt", "scene_type " + type + "\n" + legend.str());
}
// A scene in memory: `count` labelled points per class in the cloud, `removed` in removed.
std::shared_ptr<Scene> scene_of(const std::string& id, const std::string& type, const std::vector<std::pair<std::string, int>>& count,
                                const std::vector<std::pair<std::string, int>>& removed = {}) {
  auto s = std::make_shared<Scene>();
  s->id = id;
  s->room_type = type;
  uint32_t label = 1;
  auto add = [&](Cloud& c, const std::string& name, int n) {
    uint32_t l = 0;
    for (auto& [k, v] : s->classes)
      if (v == name) l = k;
    if (!l) s->classes[l = label++] = name;
    for (int k = 0; k < n; ++k) {
      pcl::PointXYZRGBL p;
      p.x = p.y = p.z = 0;
      p.label = l;
      c.points.push_back(p);
    }
  };
  for (auto& [c, n] : count) add(*s->cloud, c, n);
  for (auto& [c, n] : removed) add(*s->removed, c, n);
  return s;
}
// object -> place -> column value of a knowledge-base table.
std::map<std::string, std::map<std::string, double>> kb_column(const Table& t, const std::string& col = "weight") {
  int co = -1, cp = -1, cv = -1;
  for (std::size_t k = 0; k < t.columns.size(); ++k) {
    if (t.columns[k] == "object") co = static_cast<int>(k);
    if (t.columns[k] == "place") cp = static_cast<int>(k);
    if (t.columns[k] == col) cv = static_cast<int>(k);
  }
  REQUIRE(co >= 0);
  REQUIRE(cv >= 0);
  std::map<std::string, std::map<std::string, double>> w;
  for (auto& r : t.rows) w[r[co]][r[cp]] = std::stod(r[cv]);
  return w;
}
std::string source_of(const Table& t, const std::string& object) {
  for (auto& r : t.rows)
    if (r[0] == object) return r[3];
  return "?";
}
GraphRun kb_run(const TempDir& t, const std::string& params, const std::string& inputs = "", const std::string& before = "") {
  static int runs = 0;
  return run_graph_with(full_registry(), t, "<graph>" + before + "<node id=\"kb\" stage=\"place.kb\">" + params + inputs + "</node></graph>",
                        "kb" + std::to_string(runs++) + ".xml");
}
double sum_of(const std::map<std::string, double>& m) {
  double s = 0;
  for (auto& [k, v] : m) s += v;
  return s;
}
// The NYU40 presence table: type -> frames, type -> class -> frames with it.
struct NyuTable {
  std::map<std::string, double> frames;
  std::map<std::string, std::map<std::string, double>> with;
  std::vector<std::pair<std::string, std::set<int>>> per_frame;  // (type, class ids)
};
NyuTable nyu_table() {
  NyuTable n;
  auto f = csv::read(shared_data("kb/nyu40_presence_by_scene_type.csv"));
  for (auto& r : f.rows) {
    n.frames[r[f.column("scene_type")]] = std::stod(r[f.column("frames")]);
    n.with[r[f.column("scene_type")]][r[f.column("class")]] = std::stod(r[f.column("frames_with_class")]);
  }
  auto g = csv::read(shared_data("kb/nyu40_frame_classes.csv"));
  for (auto& r : g.rows) {
    std::set<int> ids;
    std::istringstream in(r[g.column("class_ids")]);
    int id;
    while (in >> id) ids.insert(id);
    n.per_frame.emplace_back(r[g.column("scene_type")], ids);
  }
  return n;
}
std::string cell(const Table& t, const std::string& scene, const std::string& col) {
  for (std::size_t c = 0; c < t.columns.size(); ++c)
    if (t.columns[c] == col)
      for (auto& r : t.rows)
        if (r[0] == scene) return r[c];
  return "?";
}
}  // namespace

TEST_CASE("place.score: a hand-computed room", "[place]") {
  TempDir t;
  auto kb = t.file("kb.csv",
                   "# p(place | object)\nobject,place,weight\nbin,office,0.6\nbin,kitchen,0.4\n"
                   "mouse,office,0.9\nmouse,kitchen,0.1\n");
  // Room r1: bin candidates 0.9, 0.7, 0.2, 0.1 -> C = {0.9, 0.7}: Sc = 0.8 * 2/4 = 0.4.
  //          mouse candidates 0.6, 0.1, 0.1, 0.1, 0.1 -> Sc = 0.6 * 1/5 = 0.12.
  // office  = (0.6*0.4 + 0.9*0.12) / 1.5 = 0.232;  kitchen = (0.4*0.4 + 0.1*0.12) / 0.5 = 0.344.
  // Room r2: bin all below 0.5 -> Sc 0; mouse 0.9, 0.9 -> Sc 0.9: office 0.54, kitchen 0.18.
  auto r = score(t, {{"r1", "bin", "0.9,0.7,0.2,0.1"}, {"r1", "mouse", "0.6,0.1,0.1,0.1,0.1"},
                     {"r2", "bin", "0.4,0.3"}, {"r2", "mouse", "0.9,0.9"}}, kb);
  REQUIRE(r.res.ok);
  auto places = r.get<Table>("place", "places");
  REQUIRE(places);
  CHECK(std::stod(cell(*places, "r1", "Sc.bin")) == Approx(0.4));
  CHECK(std::stod(cell(*places, "r1", "Sc.mouse")) == Approx(0.12));
  CHECK(std::stod(cell(*places, "r1", "score.office")) == Approx(0.232));
  CHECK(std::stod(cell(*places, "r1", "score.kitchen")) == Approx(0.344));
  CHECK(cell(*places, "r1", "predicted_place") == "kitchen");
  CHECK(std::stod(cell(*places, "r2", "score.office")) == Approx(0.54));
  CHECK(std::stod(cell(*places, "r2", "score.kitchen")) == Approx(0.18));
  CHECK(cell(*places, "r2", "predicted_place") == "office");
  CHECK(fs::exists(r.res.out_dir + "/places.csv"));
  // A stricter threshold empties r1's mouse context: office = 0.24/1.5, kitchen = 0.16/0.5.
  TempDir u;
  auto s = score(u, {{"r1", "bin", "0.9,0.7,0.2,0.1"}, {"r1", "mouse", "0.6,0.1,0.1,0.1,0.1"}}, kb, 0.65);
  REQUIRE(s.res.ok);
  CHECK(std::stod(cell(*s.get<Table>("place", "places"), "r1", "score.kitchen")) == Approx(0.32));
}

TEST_CASE("place.score: bad knowledge bases and inputs", "[place]") {
  TempDir t;
  SECTION("missing file") {
    auto r = score(t, {{"r1", "bin", "0.9"}}, t / "nope.csv");
    CHECK_FALSE(r.res.ok);
    CHECK_THAT(r.res.error, Catch::Contains("nope.csv: cannot open"));
  }
  SECTION("wrong columns") {
    auto r = score(t, {{"r1", "bin", "0.9"}}, t.file("kb.csv", "a,b\n1,2\n"));
    CHECK_FALSE(r.res.ok);
    CHECK_THAT(r.res.error, Catch::Contains("needs the columns object, place, weight"));
  }
  SECTION("a weight that is not a number") {
    auto r = score(t, {{"r1", "bin", "0.9"}}, t.file("kb.csv", "object,place,weight\nbin,office,lots\n"));
    CHECK_FALSE(r.res.ok);
    CHECK_THAT(r.res.error, Catch::Contains("weight 'lots' is not a number"));
  }
  SECTION("no predicted class in the knowledge base") {
    auto r = score(t, {{"r1", "cup", "0.9"}}, t.file("kb.csv", "object,place,weight\nbin,office,1\n"));
    CHECK_FALSE(r.res.ok);
    CHECK_THAT(r.res.error, Catch::Contains("none of the predicted classes is in the knowledge base"));
  }
  SECTION("two sources for one class of one room") {
    auto r = score(t, {{"r1", "bin", "0.9"}, {"r1", "bin", "0.8"}}, t.file("kb.csv", "object,place,weight\nbin,office,1\n"));
    CHECK_FALSE(r.res.ok);
    CHECK_THAT(r.res.error, Catch::Contains("two sources of probabilities for class 'bin'"));
  }
}

TEST_CASE("place.kb: p(place | object) from the SUN RGB-D statistics", "[place]") {
  TempDir t;
  std::string g = "<graph><node id=\"kb\" stage=\"place.kb\"><param name=\"source\" value=\"sunrgbd\"/>"
                  "<param name=\"sunrgbd\" value=\"" + shared_data("kb") + "\"/>"
                  "<param name=\"classes\" value=\"keyboard,bed,book\"/></node></graph>";
  auto r = run_graph_with(full_registry(), t, g, "kb.xml");
  REQUIRE(r.res.ok);
  auto kb = r.get<Table>("kb", "kb");
  REQUIRE(kb);
  std::map<std::string, std::map<std::string, double>> w;
  for (auto& row : kb->rows) w[row[0]][row[1]] = std::stod(row[2]);
  REQUIRE(w.size() == 3);
  for (auto& [o, row] : w) {
    double s = 0;
    for (auto& [p, v] : row) s += v;
    CHECK(s == Approx(1.0));
    CHECK(row.size() == 6);  // the lift table's six scene types
  }
  // The statistics' own story: a keyboard means office, a bed bedroom. By hand from the
  // lift table and the scene-type counts: keyboard, office = 0.3308*1040 / 445.0.
  auto argmax = [](const std::map<std::string, double>& m) {
    return std::max_element(m.begin(), m.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
  };
  CHECK(argmax(w["keyboard"]) == "office");
  CHECK(argmax(w["bed"]) == "bedroom");
  CHECK(w["keyboard"]["office"] == Approx(0.3308 * 1040 / 445.0).epsilon(0.002));
  CHECK(fs::exists(r.res.out_dir + "/kb.csv"));
  // An unknown class names the file and what it has.
  TempDir u;
  std::string bad = g;
  bad.replace(bad.find("keyboard,bed,book"), 17, "keybord");
  auto e = run_graph_with(full_registry(), u, bad, "kb.xml");
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("no class 'keybord'"));
}

TEST_CASE("place.score: pairs vote like classes, with Sc_ab = sqrt(Sc_a Sc_b)", "[place]") {
  TempDir t;
  // The first test's knowledge base with place.kb's extra columns and a pair row.
  auto kb = t.file("kb.csv",
                   "object,place,weight,source,likelihood\nbin,office,0.6,rooms,0.5\nbin,kitchen,0.4,rooms,0.4\n"
                   "mouse,office,0.9,rooms,0.9\nmouse,kitchen,0.1,rooms,\nbin&mouse,office,0.8,rooms,0.4\n"
                   "bin&mouse,kitchen,0.2,rooms,0.1\n");
  std::vector<Room> rooms = {{"r1", "bin", "0.9,0.7,0.2,0.1"}, {"r1", "mouse", "0.6,0.1,0.1,0.1,0.1"}};
  // r1: Sc bin 0.4, mouse 0.12, so Sc bin&mouse = sqrt(0.048).
  double pair = std::sqrt(0.4 * 0.12);
  auto r = score(t, rooms, kb);
  REQUIRE(r.res.ok);
  auto places = r.get<Table>("place", "places");
  CHECK(std::stod(cell(*places, "r1", "Sc.bin&mouse")) == Approx(pair));
  CHECK(std::stod(cell(*places, "r1", "score.office")) == Approx((0.6 * 0.4 + 0.9 * 0.12 + 0.8 * pair) / (0.6 + 0.9 + 0.8)));
  CHECK(std::stod(cell(*places, "r1", "score.kitchen")) == Approx((0.4 * 0.4 + 0.1 * 0.12 + 0.2 * pair) / (0.4 + 0.1 + 0.2)));
  // Without the pair: today's numbers (the extra columns are ignored).
  auto u = score(t, rooms, kb, 0.5, prm("use_pairs", "false"));
  REQUIRE(u.res.ok);
  CHECK(std::stod(cell(*u.get<Table>("place", "places"), "r1", "score.office")) == Approx(0.232));
  CHECK(std::stod(cell(*u.get<Table>("place", "places"), "r1", "score.kitchen")) == Approx(0.344));
  CHECK(cell(*u.get<Table>("place", "places"), "r1", "Sc.bin&mouse") == "?");
  // A pair whose class has no predictions does not vote.
  auto v = score(t, {{"r1", "bin", "0.9,0.7,0.2,0.1"}}, kb);
  REQUIRE(v.res.ok);
  CHECK(std::stod(cell(*v.get<Table>("place", "places"), "r1", "score.office")) == Approx(0.4));
  CHECK_THAT(v.log, Catch::Contains("pair 'bin&mouse'"));
}

TEST_CASE("place.score: calibrated - prior-corrected scores standardised over reference rooms, centred weights", "[place]") {
  // The prior correction: odds' = odds * (pi_room / (1 - pi_room)) / (pi_train / (1 - pi_train)).
  double k = (0.005 / 0.995) / ((1.0 / 3) / (2.0 / 3));
  CHECK(place::prior_correct(0.5, 1.0 / 3, 0.005) == Approx(k / (1 + k)));
  CHECK(place::prior_correct(0.9, 1.0 / 3, 0.005) == Approx(9 * k / (1 + 9 * k)));
  CHECK(place::prior_correct(0.7, 0.5, 0.5) == Approx(0.7));
  CHECK(place::prior_correct(0, 1.0 / 3, 0.005) == 0);
  CHECK(place::calibrated_sc({0.5f, 0.9f, 0.0f}, 1.0 / 3, 0.005) == Approx((k / (1 + k) + 9 * k / (1 + 9 * k)) / 3));
  // top_k: the mean over the k most likely candidates only; a room with fewer uses them all.
  CHECK(place::calibrated_top_sc({0.5f, 0.0f, 0.9f, 0.1f}, 1.0 / 3, 0.005, 2) == Approx((k / (1 + k) + 9 * k / (1 + 9 * k)) / 2));
  CHECK(place::calibrated_top_sc({0.5f, 0.9f}, 1.0 / 3, 0.005, 10) == Approx((k / (1 + k) + 9 * k / (1 + 9 * k)) / 2));
  CHECK(place::calibrated_top_sc({0.7f, 0.2f, 0.1f}, 0.5, 0.5, 1) == Approx(0.7));
  // The same best places in a room four times as big score the same (the mean over all does not).
  std::vector<float> small = {0.9f, 0.8f, 0.1f, 0.1f}, big = small;
  big.resize(16, 0.1f);
  CHECK(place::calibrated_top_sc(small, 0.5, 0.5, 2) == Approx(place::calibrated_top_sc(big, 0.5, 0.5, 2)));
  CHECK(place::calibrated_sc(small, 0.5, 0.5) > place::calibrated_sc(big, 0.5, 0.5));
  auto st = place::standard({0.2, 0.4});
  CHECK(st.mean == Approx(0.3));
  CHECK(st.sd == Approx(std::sqrt(0.02)));
  CHECK_FALSE(place::standard({0.2}).usable());
  CHECK_FALSE(place::standard({0.2, 0.2}).usable());

  TempDir t;
  auto kb = t.file("kb.csv", "object,place,weight\nbin,office,0.6\nbin,kitchen,0.4\nmouse,office,0.9\nmouse,kitchen,0.1\n");
  // With pi_train = pi_room the correction is the identity, so Sc = mean p. Reference rooms:
  // bin 0.2, 0.4 (mean 0.3, sd sqrt(0.02)); mouse 0.1, 0.3 (mean 0.2, sd sqrt(0.02)).
  std::vector<Room> ref = {{"q1", "bin", "0.1,0.3"}, {"q1", "mouse", "0.1,0.1"}, {"q2", "bin", "0.4,0.4"}, {"q2", "mouse", "0.3,0.3"}};
  // r1: bin 0.5 -> z = 0.2 / sqrt(0.02); mouse 0.2 -> z = 0. Centred weights: bin +-0.1,
  // mouse +-0.4: office = 0.1 z_bin, kitchen = -0.1 z_bin. The thesis says kitchen (bin's
  // 0.5s pass the threshold, mouse's 0.2s do not: office 0.2, kitchen 0.4).
  // r2: bin 0.2 -> z = -0.1 / sqrt(0.02); mouse 0.4 -> z = 0.2 / sqrt(0.02).
  std::vector<Room> rooms = {{"r1", "bin", "0.5,0.5"}, {"r1", "mouse", "0.2,0.2"}, {"r2", "bin", "0.2,0.2"}, {"r2", "mouse", "0.4,0.4"}};
  double s = std::sqrt(0.02);
  auto r = score(t, rooms, kb, 0.5, prm("method", "calibrated") + prm("pi_train", "0.5") + prm("pi_room", "0.5"), ref);
  REQUIRE(r.res.ok);
  auto places = r.get<Table>("place", "places");
  REQUIRE(places);
  CHECK(std::stod(cell(*places, "r1", "Sc.bin")) == Approx(0.5));
  CHECK(std::stod(cell(*places, "r1", "z.bin")) == Approx(0.2 / s));
  CHECK(std::stod(cell(*places, "r1", "z.mouse")) == Approx(0).margin(1e-6));  // float probabilities
  CHECK(std::stod(cell(*places, "r1", "score.office")) == Approx(0.1 * 0.2 / s));
  CHECK(std::stod(cell(*places, "r1", "score.kitchen")) == Approx(-0.1 * 0.2 / s));
  CHECK(cell(*places, "r1", "predicted_place") == "office");
  CHECK(std::stod(cell(*places, "r2", "score.office")) == Approx(0.1 * (-0.1 / s) + 0.4 * (0.2 / s)));
  CHECK(cell(*places, "r2", "predicted_place") == "office");
  // top_k = 1: each class scored by its best candidate (q1 bin 0.3, q2 bin 0.4; r1 bin 0.5).
  auto top = score(t, rooms, kb, 0.5, prm("method", "calibrated") + prm("pi_train", "0.5") + prm("pi_room", "0.5") + prm("top_k", "1"), ref);
  REQUIRE(top.res.ok);
  CHECK(std::stod(cell(*top.get<Table>("place", "places"), "r1", "Sc.bin")) == Approx(0.5));
  CHECK(std::stod(cell(*top.get<Table>("place", "places"), "r1", "z.bin")) == Approx((0.5 - 0.35) / std::sqrt(0.005)));
  auto th = score(t, rooms, kb, 0.5, "", ref);
  REQUIRE(th.res.ok);
  CHECK(cell(*th.get<Table>("place", "places"), "r1", "predicted_place") == "kitchen");
  // Default priors: Sc is the mean corrected probability.
  auto d = score(t, rooms, kb, 0.5, prm("method", "calibrated"), ref);
  REQUIRE(d.res.ok);
  CHECK(std::stod(cell(*d.get<Table>("place", "places"), "r1", "Sc.bin")) == Approx(k / (1 + k)).epsilon(1e-6));
  // Without reference rooms: standardised over the rooms scored, with a warning. bin 0.5,
  // 0.2; mouse 0.2, 0.4: r1 z_bin = 0.15 / sd, z_mouse = -0.1 / sd', sd = sqrt(0.045), sd' = sqrt(0.02).
  auto n = score(t, rooms, kb, 0.5, prm("method", "calibrated") + prm("pi_train", "0.5") + prm("pi_room", "0.5"));
  REQUIRE(n.res.ok);
  CHECK_THAT(n.log, Catch::Contains("without input 'reference'"));
  CHECK(std::stod(cell(*n.get<Table>("place", "places"), "r1", "score.office")) ==
        Approx(0.1 * 0.15 / std::sqrt(0.045) + 0.4 * (-0.1 / std::sqrt(0.02))));
}

TEST_CASE("place.score: calibrated_nb - P(present) fitted on labelled reference rooms, naive Bayes on soft presence", "[place]") {
  // The presence curve: at the penalised optimum the gradient is zero; symmetric rooms give
  // a = 0 and a rising slope; rooms all one way give no curve.
  std::vector<double> z = {-1, -0.5, 0.5, 1};
  std::vector<int> y = {0, 0, 1, 1};
  auto f = place::fit_presence(z, y, 1.0);
  REQUIRE(f.usable);
  double ga = 0, gb = -1.0 * f.b;
  for (std::size_t i = 0; i < z.size(); ++i) ga += y[i] - f.p(z[i]), gb += (y[i] - f.p(z[i])) * z[i];
  CHECK(ga == Approx(0).margin(1e-9));
  CHECK(gb == Approx(0).margin(1e-9));
  CHECK(f.a == Approx(0).margin(1e-9));
  CHECK(f.b > 0);
  CHECK_FALSE(place::fit_presence(z, {1, 1, 1, 1}, 1.0).usable);
  CHECK_FALSE(place::fit_presence({0.3}, {1}, 1.0).usable);
  // Soft naive Bayes: mouse present with 0.75 -> office 0.75 * 0.9 + 0.25 * 0.1 = 0.7,
  // kitchen 0.75 * 0.1 + 0.25 * 0.9 = 0.3; a class with 0.5 on equal likelihoods cancels.
  place::Kb kb;
  kb.places = {"office", "kitchen"};
  kb.q["mouse"] = {{"office", 0.9}, {"kitchen", 0.1}};
  kb.q["bin"] = {{"office", 0.8}, {"kitchen", 0.8}};
  auto post = place::soft_nb_places(kb, {{"mouse", 0.75}, {"bin", 0.5}}, {"mouse", "bin"});
  CHECK(post["office"] == Approx(0.7));
  CHECK(post["kitchen"] == Approx(0.3));

  TempDir t;
  auto kbf = t.file("kb.csv",
                    "object,place,weight,likelihood\nbin,office,0.5,0.8\nbin,kitchen,0.5,0.8\nmouse,office,0.9,0.9\n"
                    "mouse,kitchen,0.1,0.1\n");
  // Reference rooms: mouse context (a positive label) in q3 and q4 only; bins everywhere,
  // so the bin cannot say anything and does not vote.
  std::vector<Room> ref = {{"q1", "mouse", "0.1,0.1", "-1,-1"}, {"q2", "mouse", "0.2,0.2", "-1,-1"},
                           {"q3", "mouse", "0.6,0.6", "1,-1"},  {"q4", "mouse", "0.8,0.8", "-1,1"},
                           {"q1", "bin", "0.1,0.3", "1,-1"},    {"q2", "bin", "0.4,0.4", "1,-1"},
                           {"q3", "bin", "0.2,0.5", "1,-1"},    {"q4", "bin", "0.3,0.3", "1,-1"}};
  std::vector<Room> rooms = {{"r1", "mouse", "0.7,0.7"}, {"r1", "bin", "0.9,0.9"}, {"r2", "mouse", "0.1,0.1"}, {"r2", "bin", "0.2,0.2"}};
  const std::string same_priors = prm("pi_train", "0.5") + prm("pi_room", "0.5");  // Sc = mean p
  auto r = score(t, rooms, kbf, 0.5, prm("method", "calibrated_nb") + same_priors, ref);
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  CHECK_THAT(r.log, Catch::Contains("'bin': the reference rooms are all with or all without it"));
  auto st = place::standard({0.1, 0.2, 0.6, 0.8});
  std::vector<double> zr;
  for (double v : {0.1, 0.2, 0.6, 0.8}) zr.push_back(st.z(v));
  auto fit = place::fit_presence(zr, {0, 0, 1, 1}, 1.0);
  auto places = r.get<Table>("place", "places");
  REQUIRE(places);
  for (auto [room, sc] : {std::pair<std::string, double>{"r1", 0.7}, {"r2", 0.1}}) {
    double pi = fit.p(st.z(sc));
    CHECK(std::stod(cell(*places, room, "p_present.mouse")) == Approx(pi).epsilon(1e-5));
    double office = pi * 0.9 + (1 - pi) * 0.1, kitchen = pi * 0.1 + (1 - pi) * 0.9;
    CHECK(std::stod(cell(*places, room, "score.office")) == Approx(office / (office + kitchen)).epsilon(1e-5));
    CHECK(cell(*places, room, "p_present.bin").empty());
  }
  CHECK(cell(*places, "r1", "predicted_place") == "office");
  CHECK(cell(*places, "r2", "predicted_place") == "kitchen");
  // It needs labelled reference rooms, and the knowledge base's likelihoods.
  auto no_ref = score(t, rooms, kbf, 0.5, prm("method", "calibrated_nb"));
  CHECK_FALSE(no_ref.res.ok);
  CHECK_THAT(no_ref.res.error, Catch::Contains("method=calibrated_nb needs input 'reference'"));
  auto bare = t.file("bare.csv", "object,place,weight\nmouse,office,0.9\nmouse,kitchen,0.1\n");
  auto no_q = score(t, rooms, bare, 0.5, prm("method", "calibrated_nb"), ref);
  CHECK_FALSE(no_q.res.ok);
  CHECK_THAT(no_q.res.error, Catch::Contains("method=calibrated_nb needs it"));
}

TEST_CASE("place.score: presence and naive Bayes on ground-truth presence, recall and a Wilson interval", "[place]") {
  // Presence counts the cloud and the removed points together.
  auto s = scene_of("s", "office", {{"bin", 30}}, {{"bin", 30}});
  CHECK(place::present(*s, "bin", 50));
  CHECK_FALSE(place::present(*scene_of("s", "office", {{"bin", 30}}), "bin", 50));
  CHECK_FALSE(place::present(*s, "mouse", 1));
  // Wilson 95% of 2 in 3, and of 8 in 10 (published values 0.49, 0.94).
  auto w = place::wilson(2, 3);
  double z = 1.959963984540054, p = 2.0 / 3, d = 1 + z * z / 3;
  CHECK(w.first == Approx((p + z * z / 6 - z * std::sqrt(p * (1 - p) / 3 + z * z / 36)) / d));
  CHECK(w.second == Approx((p + z * z / 6 + z * std::sqrt(p * (1 - p) / 3 + z * z / 36)) / d));
  CHECK(place::wilson(8, 10).first == Approx(0.4902).margin(1e-4));
  CHECK(place::wilson(8, 10).second == Approx(0.9433).margin(1e-4));

  TempDir t;
  auto kb = t.file("kb.csv",
                   "object,place,weight,likelihood\nbin,office,0.5,0.8\nbin,kitchen,0.5,0.8\nmouse,office,0.9,0.9\n"
                   "mouse,kitchen,0.1,0.1\ntap,office,0.1,0.05\ntap,kitchen,0.9,0.9\n");
  // r1 office: bin, mouse; r2 kitchen: bin, tap (mouse with 10 points is absent); r3 kitchen: bin, mouse.
  write_room(t, "rooms", "r1", "office", {{"bin", 60}, {"mouse", 60}});
  write_room(t, "rooms", "r2", "kitchen", {{"bin", 60}, {"tap", 60}, {"mouse", 10}});
  write_room(t, "rooms", "r3", "kitchen", {{"bin", 60}, {"mouse", 60}});
  // Eq. 4.4 on presence (Σ w = 1.5 for both places): r1 office 1.4/1.5, kitchen 0.6/1.5;
  // r2 office 0.6/1.5, kitchen 1.4/1.5; r3 as r1 - a kitchen taken for an office.
  auto r = score(t, {}, kb, 0.5, prm("method", "presence"), {}, t / "rooms");
  REQUIRE(r.res.ok);
  auto places = r.get<Table>("place", "places");
  CHECK(std::stod(cell(*places, "r1", "score.office")) == Approx(1.4 / 1.5));
  CHECK(std::stod(cell(*places, "r2", "score.kitchen")) == Approx(1.4 / 1.5));
  CHECK(std::stod(cell(*places, "r2", "Sc.mouse")) == 0);
  CHECK(cell(*places, "r3", "predicted_place") == "office");
  auto m = r.get<Metrics>("place", "metrics");
  REQUIRE(m);
  CHECK(m->at("accuracy") == Approx(2.0 / 3));
  CHECK(m->at("recall.office") == Approx(1));
  CHECK(m->at("recall.kitchen") == Approx(0.5));
  CHECK(m->at("accuracy_lo") == Approx(w.first));
  CHECK(m->at("accuracy_hi") == Approx(w.second));
  // Naive Bayes, uniform prior: r1 office 0.8*0.9*0.95 against kitchen 0.8*0.1*0.1;
  // r2 office 0.8*0.1*0.05 against kitchen 0.8*0.9*0.9.
  auto nb = score(t, {}, kb, 0.5, prm("method", "presence_nb"), {}, t / "rooms");
  REQUIRE(nb.res.ok);
  auto np = nb.get<Table>("place", "places");
  CHECK(std::stod(cell(*np, "r1", "score.office")) == Approx(0.684 / (0.684 + 0.008)));
  CHECK(std::stod(cell(*np, "r2", "score.kitchen")) == Approx(0.648 / (0.648 + 0.004)));
  CHECK(cell(*np, "r2", "predicted_place") == "kitchen");
  // With probabilities connected only their classes vote; naive Bayes needs likelihoods.
  auto only = score(t, {{"r1", "tap", "0.9"}}, kb, 0.5, prm("method", "presence"), {}, t / "rooms");
  REQUIRE(only.res.ok);
  CHECK(cell(*only.get<Table>("place", "places"), "r2", "predicted_place") == "kitchen");
  CHECK(cell(*only.get<Table>("place", "places"), "r1", "predicted_place") == "kitchen");  // no tap: 0 and 0, a tie
  auto bare = t.file("bare.csv", "object,place,weight\nbin,office,1\n");
  auto e = score(t, {}, bare, 0.5, prm("method", "presence_nb"), {}, t / "rooms");
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("method=presence_nb needs it"));
  auto e2 = score(t, {}, kb, 0.5, prm("method", "presence"));
  CHECK_FALSE(e2.res.ok);
  CHECK_THAT(e2.res.error, Catch::Contains("needs the rooms on input 'scenes'"));
}

TEST_CASE("place.kb: p(place | object) from the NYU40 presence tables, by Bayes", "[place]") {
  auto nyu = nyu_table();
  REQUIRE(nyu.frames.size() == 16);
  REQUIRE(nyu.frames.count("kitchen"));
  double all = 0;
  for (auto& [ty, N] : nyu.frames) all += N;
  REQUIRE(all == 646);
  TempDir t;
  auto base = prm("source", "nyu40") + prm("nyu40", shared_data("kb"));
  // Bayes: p(type | c) = p(c | type) p(type) / Σ, p(c | type) = (n + α) / (N + 2α), p(type) = N / 646.
  auto bayes = [&](const std::string& cls, const std::string& type, double alpha) {
    auto term = [&](const std::string& ty) {
      double N = nyu.frames[ty];
      return (nyu.with[ty][cls] + alpha) / (N + 2 * alpha) * N / all;
    };
    double den = 0;
    for (auto& [ty, N] : nyu.frames) den += term(ty);
    return term(type) / den;
  };
  {
    auto r = kb_run(t, base + prm("alpha", "0") + prm("classes", "sink,refridgerator,toilet,bed"));
    REQUIRE(r.res.ok);
    auto kb = r.get<Table>("kb", "kb");
    auto w = kb_column(*kb);
    auto q = kb_column(*kb, "likelihood");
    REQUIRE(w.size() == 4);
    CHECK(w["sink"].size() == 16);
    CHECK(w["sink"].count("kitchen"));
    CHECK(w["sink"]["kitchen"] == Approx(bayes("sink", "kitchen", 0)));
    double n_sink = 0;
    for (auto& [ty, N] : nyu.frames) n_sink += nyu.with[ty]["sink"];
    CHECK(w["sink"]["kitchen"] == Approx(51 / n_sink));  // the counts, as α = 0 makes it
    CHECK(w["toilet"]["bathroom"] == Approx(bayes("toilet", "bathroom", 0)));
    CHECK(q["sink"]["kitchen"] == Approx(51.0 / 104));
    for (auto& [o, row] : w) CHECK(sum_of(row) == Approx(1));
    auto argmax = [](const std::map<std::string, double>& m) {
      return std::max_element(m.begin(), m.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
    };
    CHECK(argmax(w["refridgerator"]) == "kitchen");
    CHECK(argmax(w["toilet"]) == "bathroom");
    CHECK(argmax(w["bed"]) == "bedroom");
    CHECK(source_of(*kb, "sink") == "nyu40");
    CHECK(fs::exists(r.res.out_dir + "/kb.csv"));
  }
  {  // α = 1 (the default) smooths the likelihood.
    auto r = kb_run(t, base + prm("classes", "sink"));
    REQUIRE(r.res.ok);
    auto w = kb_column(*r.get<Table>("kb", "kb"));
    CHECK(w["sink"]["kitchen"] == Approx(bayes("sink", "kitchen", 1)));
    CHECK(w["sink"]["lobby"] == Approx(bayes("sink", "lobby", 1)));
    CHECK(w["sink"]["lobby"] < w["sink"]["bedroom"]);  // 2 frames against 191
  }
  // A synonym map: refridgerator is refrigerator, bookshelf and shelves are one shelf
  // (present in a frame with either); places kept: kitchen, bathroom, bedroom.
  auto map = t.file("classes.csv", "dataset,dataset_class,ctx3d_class\nnyu40,refridgerator,refrigerator\n*,bookshelf,shelf\nnyu40,shelves,shelf\n");
  {
    auto r = kb_run(t, base + prm("alpha", "0") + prm("label_map", map) + prm("classes", "refrigerator,shelf,fridge=refridgerator") +
                           prm("places", "kitchen,bathroom,bedroom"));
    REQUIRE(r.res.ok);
    auto w = kb_column(*r.get<Table>("kb", "kb"));
    CHECK(w.size() == 3);
    CHECK(w["refrigerator"].size() == 3);
    double f = nyu.with["kitchen"]["refridgerator"] + nyu.with["bathroom"]["refridgerator"] + nyu.with["bedroom"]["refridgerator"];
    CHECK(w["refrigerator"]["kitchen"] == Approx(nyu.with["kitchen"]["refridgerator"] / f));
    CHECK(w["fridge"]["kitchen"] == Approx(w["refrigerator"]["kitchen"]));  // the dataset's own name finds it too
    std::map<std::string, double> shelf;
    for (auto& [ty, ids] : nyu.per_frame)
      if (ty == "kitchen" || ty == "bathroom" || ty == "bedroom") shelf[ty] += ids.count(10) || ids.count(15);
    CHECK(shelf["kitchen"] > std::max(nyu.with["kitchen"]["bookshelf"], nyu.with["kitchen"]["shelves"]) - 1);
    CHECK(w["shelf"]["kitchen"] == Approx(shelf["kitchen"] / (shelf["kitchen"] + shelf["bathroom"] + shelf["bedroom"])));
    CHECK(sum_of(w["shelf"]) == Approx(1));
  }
  // The shipped maps (graphs/labels): refridgerator -> refrigerator, home_office -> office.
  auto labels = fs::path(__FILE__).parent_path().parent_path() / "graphs" / "labels";
  if (fs::exists(labels / "classes.csv") && fs::exists(labels / "places.csv")) {
    auto r = kb_run(t, base + prm("alpha", "0") + prm("label_map", (labels / "classes.csv").string()) +
                           prm("place_map", (labels / "places.csv").string()));
    REQUIRE(r.res.ok);
    auto w = kb_column(*r.get<Table>("kb", "kb"));
    CHECK(w.count("refrigerator"));
    CHECK_FALSE(w.count("refridgerator"));
    CHECK(w["sink"].size() == 15);
    CHECK_FALSE(w["sink"].count("home_office"));
    double n_desk = 0;
    for (auto& [ty, N] : nyu.frames) n_desk += nyu.with[ty]["desk"];
    CHECK(w["desk"]["office"] == Approx((nyu.with["office"]["desk"] + nyu.with["home_office"]["desk"]) / n_desk));
  } else {
    WARN("no graphs/labels beside the tests: the shipped synonym maps are not checked");
  }
  // Errors: an unknown class names what the tables have; the folder is needed.
  auto e = kb_run(t, base + prm("classes", "keybord"));
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("no class 'keybord'"));
  CHECK_THAT(e.res.error, Catch::Contains("refridgerator"));
  auto e2 = kb_run(t, prm("source", "nyu40"));
  CHECK_FALSE(e2.res.ok);
  CHECK_THAT(e2.res.error, Catch::Contains("needs the parameter 'nyu40'"));
  auto e3 = kb_run(t, prm("source", "nyu41"));
  CHECK_FALSE(e3.res.ok);
  // Refused when the graph is checked, before anything runs, with the nearest name.
  CHECK_THAT(e3.res.error, Catch::Contains("list element 'nyu41' is not one of {rooms, sunrgbd, nyu40} (did you mean 'nyu40'?)"));
}

TEST_CASE("place.kb: pairs (eq. 4.2) from NYU40 frames and from rooms, pairs=auto by mutual information", "[place]") {
  auto nyu = nyu_table();
  TempDir t;
  auto base = prm("source", "nyu40") + prm("nyu40", shared_data("kb"));
  // sink (34) & counter (12): frames with both, per type.
  std::map<std::string, double> both;
  double n_both = 0;
  for (auto& [ty, ids] : nyu.per_frame)
    if (ids.count(34) && ids.count(12)) both[ty] += 1, n_both += 1;
  {
    auto r = kb_run(t, base + prm("alpha", "0") + prm("classes", "sink,counter") + prm("pairs", "sink&counter"));
    REQUIRE(r.res.ok);
    auto kb = r.get<Table>("kb", "kb");
    auto w = kb_column(*kb);
    REQUIRE(w.count("sink&counter"));
    CHECK(w["sink&counter"]["kitchen"] == Approx(both["kitchen"] / n_both));
    CHECK(w["sink&counter"]["kitchen"] > w["sink"]["kitchen"]);  // together they say kitchen more
    CHECK(sum_of(w["sink&counter"]) == Approx(1));
    CHECK(source_of(*kb, "sink&counter") == "nyu40");
  }
  {  // auto: the pair of kept classes with the most information about the scene type.
    std::map<int, std::string> id = {{34, "sink"}, {33, "toilet"}, {4, "bed"}, {12, "counter"}};
    double best = -1;
    std::string chosen;
    for (auto a = id.begin(); a != id.end(); ++a)
      for (auto b = std::next(a); b != id.end(); ++b) {
        std::map<std::string, double> n1, n;
        double k1 = 0, k = 0;
        for (auto& [ty, ids] : nyu.per_frame) {
          bool x = ids.count(a->first) && ids.count(b->first);
          n[ty] += 1, k += 1;
          if (x) n1[ty] += 1, k1 += 1;
        }
        double I = 0;
        for (auto& [ty, nt] : n) {
          double x1 = n1[ty], x0 = nt - x1;
          if (x1 > 0) I += x1 / k * std::log2(x1 / k / (k1 / k * nt / k));
          if (x0 > 0) I += x0 / k * std::log2(x0 / k / ((k - k1) / k * nt / k));
        }
        auto name = a->second < b->second ? a->second + "&" + b->second : b->second + "&" + a->second;
        if (I > best) best = I, chosen = name;
      }
    auto r = kb_run(t, base + prm("classes", "sink,toilet,bed,counter") + prm("pairs", "auto") + prm("pairs_top", "1"));
    REQUIRE(r.res.ok);
    std::set<std::string> pairs;
    for (auto& row : r.get<Table>("kb", "kb")->rows)
      if (row[0].find('&') != std::string::npos) pairs.insert(row[0]);
    CHECK(pairs == std::set<std::string>{chosen});
  }
  // Rooms, by hand: office {bin, mouse}, {bin}, {bin, mouse, 10 points of tap};
  // kitchen {bin, mouse}, {tap}.
  std::vector<std::pair<std::string, std::vector<std::pair<std::string, int>>>> rooms = {
      {"office", {{"bin", 60}, {"mouse", 60}}}, {"office", {{"bin", 60}}}, {"kitchen", {{"bin", 60}, {"mouse", 60}}},
      {"kitchen", {{"tap", 60}}}, {"office", {{"bin", 60}, {"mouse", 60}, {"tap", 10}}}};
  std::vector<std::shared_ptr<const Scene>> scenes;
  for (std::size_t k = 0; k < rooms.size(); ++k) {
    scenes.push_back(scene_of("s" + std::to_string(k), rooms[k].first, rooms[k].second));
    write_room(t, "rooms", "s" + std::to_string(k), rooms[k].first, rooms[k].second);
  }
  auto src = placekb::rooms_source(scenes, 50, {}, 1.0);
  CHECK(src.rows["bin"].w["office"] == Approx(4.0 / 6));  // (3 + 1) / (4 + 2)
  CHECK(src.rows["bin"].q["office"] == Approx(4.0 / 5));  // (3 + 1) / (3 + 2)
  CHECK(src.rows["tap"].w["kitchen"] == Approx(2.0 / 3));
  auto pr = placekb::pair_row(src, "bin", "mouse", 1.0);
  CHECK(pr.w["office"] == Approx(0.6));  // (2 + 1) / (3 + 2)
  CHECK(pr.w["kitchen"] == Approx(0.4));
  // X = bin and mouse: office 2 of 3, kitchen 1 of 2; 3 of 5 in all.
  double I = 0.4 * std::log2(10.0 / 9) + 0.2 * std::log2(5.0 / 6) + 0.2 * std::log2(5.0 / 6) + 0.2 * std::log2(5.0 / 4);
  CHECK(placekb::pair_information(src, "bin", "mouse") == Approx(I));
  CHECK(placekb::pair_information(src, "bin", "nothing") == 0);
  // The same through the stage, from rooms read from files.
  auto r = kb_run(t, prm("source", "rooms") + prm("pairs", "bin&mouse,mouse&tap"), "<input port=\"scenes\" from=\"read.scenes\"/>",
                  "<node id=\"read\" stage=\"scene.read\">" + prm("path", t / "rooms") + prm("glob", "*.pcd") + "</node>");
  REQUIRE(r.res.ok);
  auto w = kb_column(*r.get<Table>("kb", "kb"));
  CHECK(w["bin"]["office"] == Approx(4.0 / 6));
  CHECK(w["bin&mouse"]["office"] == Approx(0.6));
  CHECK_FALSE(w.count("mouse&tap"));  // never together: no rows, a warning
  CHECK_THAT(r.log, Catch::Contains("pair 'mouse&tap' never occurs together"));
  // SUN RGB-D has no co-occurrence per scene type.
  auto e = kb_run(t, prm("source", "sunrgbd") + prm("sunrgbd", shared_data("kb")) + prm("pairs", "book&shelf"));
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("pairs need a source with co-occurrence"));
}

TEST_CASE("place.kb: sources merge - per place the mean over the sources that have it, renormalised", "[place]") {
  placekb::Row a, b;
  a.w = {{"office", 0.6}, {"kitchen", 0.4}};
  b.w = {{"office", 0.2}, {"bathroom", 0.8}};
  auto m = placekb::merge_rows({&a, &b});
  // office (0.6 + 0.2) / 2 = 0.4, kitchen 0.4, bathroom 0.8; sum 1.6.
  CHECK(m.w["office"] == Approx(0.25));
  CHECK(m.w["kitchen"] == Approx(0.25));
  CHECK(m.w["bathroom"] == Approx(0.5));

  TempDir t;
  auto map = t.file("classes.csv", "dataset,dataset_class,ctx3d_class\n*,book,books\n");
  auto common = prm("nyu40", shared_data("kb")) + prm("sunrgbd", shared_data("kb")) + prm("label_map", map);
  auto n = kb_run(t, common + prm("source", "nyu40") + prm("classes", "books,sink"));
  auto s = kb_run(t, common + prm("source", "sunrgbd") + prm("classes", "books,keyboard"));
  auto both = kb_run(t, common + prm("source", "nyu40,sunrgbd") + prm("classes", "books,sink,keyboard"));
  REQUIRE(n.res.ok);
  REQUIRE(s.res.ok);
  REQUIRE(both.res.ok);
  auto wn = kb_column(*n.get<Table>("kb", "kb")), ws = kb_column(*s.get<Table>("kb", "kb"));
  auto kb = both.get<Table>("kb", "kb");
  auto wb = kb_column(*kb);
  std::map<std::string, double> mean;
  for (auto& [p, v] : wn["books"]) mean[p] = ws["books"].count(p) ? (v + ws["books"][p]) / 2 : v;
  for (auto& [p, v] : ws["books"])
    if (!mean.count(p)) mean[p] = v;
  double z = sum_of(mean);
  REQUIRE(wb["books"].size() == mean.size());
  for (auto& [p, v] : mean) CHECK(wb["books"][p] == Approx(v / z));
  CHECK(source_of(*kb, "books") == "nyu40+sunrgbd");
  CHECK(source_of(*kb, "sink") == "nyu40");
  CHECK(source_of(*kb, "keyboard") == "sunrgbd");
  CHECK(wb["sink"]["kitchen"] == Approx(wn["sink"]["kitchen"]));
  CHECK(wb["keyboard"]["office"] == Approx(ws["keyboard"]["office"]));
  // A class no source has is an error naming each.
  auto e = kb_run(t, common + prm("source", "nyu40,sunrgbd") + prm("classes", "keybord"));
  CHECK_FALSE(e.res.ok);
  CHECK_THAT(e.res.error, Catch::Contains("nyu40_presence_by_scene_type.csv: no class 'keybord'"));
  CHECK_THAT(e.res.error, Catch::Contains("scene_type_class_lift.csv: no class 'keybord'"));
}
