// place.score on hand-computed rooms (thesis eqs. 4.3, 4.4) and place.kb from the SUN
// RGB-D statistics; bad knowledge bases get clear errors.
#include <catch2/catch.hpp>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
struct Room {
  std::string scene, cls, scores;
};
GraphRun score(const TempDir& t, const std::vector<Room>& rooms, const std::string& kb_file, double threshold = 0.5) {
  std::string g = "<graph>\n", probs;
  int k = 0;
  for (auto& r : rooms) {
    std::string id = "p" + std::to_string(k++), labels;
    for (std::size_t i = 0, n = split(r.scores, ',').size(); i < n; ++i) labels += (i ? ",-1" : "-1");
    g += "  <node id=\"" + id + "\" stage=\"test.probabilities\"><param name=\"scene\" value=\"" + r.scene +
         "\"/><param name=\"object_class\" value=\"" + r.cls + "\"/><param name=\"scores\" value=\"" + r.scores +
         "\"/><param name=\"labels\" value=\"" + labels + "\"/></node>\n";
    probs += id + ".probabilities ";
  }
  g += "  <node id=\"place\" stage=\"place.score\"><param name=\"kb_file\" value=\"" + kb_file +
       "\"/><param name=\"threshold\" value=\"" + std::to_string(threshold) + "\"/><input port=\"probabilities\" from=\"" +
       probs + "\"/></node>\n</graph>\n";
  return run_graph_with(full_registry(), t, g, "place" + std::to_string(rooms.size()) + ".xml");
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
