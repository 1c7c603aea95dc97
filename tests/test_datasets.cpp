// Dataset readers of scene.read: generated rooms exported in ScanNet's and S3DIS's layouts
// (scene.synthesize export=) read back with their labels, instances, room types and class
// synonyms, checked against the generator's exact geometry (parts.csv); PLY meshes sampled
// at a given density; the synonym map; and the errors a broken dataset folder gives.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include "../plugins/common/label_map.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "synth_parts.hpp"

using namespace ctx3d;

namespace {

std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }
std::string labels_dir() { return std::string(CTX3D_SOURCE_DIR) + "/graphs/labels"; }

// Five small rooms (one per place), written as PCDs with parts.csv and exported.
// leaf 0: every return kept, so scan points lie exactly on the parts (a voxel centroid
// at an edge would not).
GraphRun synth_export(const TempDir& t, const std::string& layout, int rooms = 5) {
  return run_graph(t, "<graph seed=\"1\"><node id=\"synth\" stage=\"scene.synthesize\">" + p("rooms", std::to_string(rooms)) + p("views", "6") +
                          p("width", "240") + p("height", "180") + p("noise", "false") + p("leaf", layout == "s3dis" ? "0" : "0.02") + p("export", layout) +
                          "</node></graph>");
}

std::string read_graph(const std::string& path, const std::string& extra = "") {
  return "<graph><node id=\"read\" stage=\"scene.read\">" + p("path", path) + p("label_map", labels_dir() + "/classes.csv") +
         p("place_map", labels_dir() + "/places.csv") + extra + "</node></graph>";
}

using synth_parts::PartRow;
using synth_parts::read_parts;
using synth_parts::surface_distance;
// label -> class, from objects.csv
std::map<uint32_t, std::string> read_objects(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::map<uint32_t, std::string> out;
  while (std::getline(in, line)) {
    auto c = split(line, ',');
    out[static_cast<uint32_t>(std::stoul(c[0]))] = c[1];
  }
  return out;
}
const char* kPlaces[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};

}  // namespace

TEST_CASE("LabelMap folds case and separators and prefers a dataset's own row", "[datasets]") {
  TempDir t;
  auto f = t.file("m.csv", "# comment\ndataset,dataset_class,ctx3d_class\n*,trash can,trash bin\nscannet,garbagebin,trash bin\n"
                           "s3dis,board,whiteboard\n*,board,notice board\n");
  LabelMap m;
  m.read(f, "dataset_class", "ctx3d_class");
  CHECK(LabelMap::fold("  Trash_Can ") == "trash can");
  CHECK(LabelMap::fold("Living room / Lounge") == "living room lounge");
  CHECK(m.map("scannet", "Trash Can") == "trash bin");
  CHECK(m.map("scannet", "garbagebin") == "trash bin");
  CHECK(m.map("nyu40", "garbagebin") == "garbagebin");  // only ScanNet's row
  CHECK(m.map("s3dis", "board") == "whiteboard");
  CHECK(m.map("sunrgbd", "board") == "notice board");
  CHECK(m.lookup("s3dis", "chair").empty());
  // The shipped map: every spelling of a trash bin the issue names.
  LabelMap shipped;
  shipped.read(labels_dir() + "/classes.csv", "dataset_class", "ctx3d_class");
  for (const char* n : {"trash can", "garbagebin", "wastebasket", "trashcan", "Trash Can", "garbage_bin"})
    CHECK(shipped.map("scannet", n) == "trash bin");
  CHECK(shipped.map("s3dis", "bookcase") == "shelf");
  CHECK(shipped.map("nyu40", "refridgerator") == "refrigerator");
  CHECK(shipped.map("nyu40", "otherprop") == "otherprop");  // a catch-all stays itself
  LabelMap places;
  places.read(labels_dir() + "/places.csv", "dataset_place", "ctx3d_place");
  CHECK(places.map("scannet", "Conference Room") == "conference_room");
  CHECK(places.map("s3dis", "WC") == "bathroom");
  CHECK(places.map("s3dis", "hallway") == "corridor");
  CHECK(places.map("scannet", "Living room / Lounge") == "living_room");
}

TEST_CASE("a ScanNet layout reads back with labels, instances, room types and synonyms, on the exact geometry", "[datasets]") {
  TempDir t;
  auto s = synth_export(t, "scannet");
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  TempDir u;
  auto r = run_graph(u, read_graph(s.res.out_dir + "/export", p("sample_spacing", "0.02")));
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  REQUIRE(r.count("read", "scenes") == 5);
  bool saw_bin = false;
  for (int i = 0; i < 5; ++i) {
    auto sc = r.get<Scene>("read", "scenes", i);
    char id[32];
    std::snprintf(id, sizeof id, "scene%04d_00", i);
    CAPTURE(id);
    REQUIRE(sc->id == id);
    CHECK(sc->room_type == kPlaces[i]);
    CHECK(sc->info.at("dataset") == "scannet");
    CHECK(sc->info.at("frame") == "z_up");
    CHECK(sc->info.at("frame_reason").find("axisAlignment") != std::string::npos);
    REQUIRE(sc->instance.size() == sc->cloud->size());
    // Against the source: every labelled point lies on a part of its own object, in the
    // generator's world frame, after the file's axisAlignment is applied.
    std::string base = s.res.out_dir + "/scenes/room_00" + std::to_string(i) + "_" + kPlaces[i];
    auto parts = read_parts(base + ".parts.csv");
    auto objects = read_objects(base + ".objects.csv");
    std::map<std::string, std::vector<const PartRow*>> by_class;
    for (auto& pr : parts) by_class[objects[pr.label]].push_back(&pr);
    std::size_t far = 0, unlabelled = 0;
    std::set<uint32_t> instances;
    for (std::size_t k = 0; k < sc->cloud->size(); ++k) {
      auto& q = (*sc->cloud)[k];
      CHECK(q.label == sc->instance[k]);
      if (q.label == 0) { ++unlabelled; continue; }
      instances.insert(q.label);
      std::string cls = sc->classes.at(q.label);
      // ScanNet's names went through the map back to the generator's.
      REQUIRE(by_class.count(cls));
      double w[3] = {q.x, q.y, q.z}, best = 1e9;
      for (auto* pr : by_class[cls]) best = std::min(best, surface_distance(*pr, w));
      far += best > 0.004;
    }
    CHECK(unlabelled == 0);
    CHECK(far == 0);
    // One instance per object whose surface is inside the room (all of them).
    CHECK(instances.size() >= objects.size() - 1);
    if (!sc->labels_of("trash bin").empty()) {
      saw_bin = true;
      CHECK(sc->info.at("class_synonyms").find("trash can -> trash bin") != std::string::npos);
    }
    // Density: sampled at 2 cm, so about one point per 4 cm^2 of surface.
    CHECK(sc->info.at("mesh_sampled").find("at 0.02") != std::string::npos);
  }
  CHECK(saw_bin);
}

TEST_CASE("an S3DIS layout reads back with labels, instances from file names, room types and synonyms", "[datasets]") {
  TempDir t;
  auto s = synth_export(t, "s3dis");
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  TempDir u;
  // The S3DIS root (holding Area_1), one area, and one room folder all work.
  for (std::string path : {s.res.out_dir + "/export", s.res.out_dir + "/export/Area_1"}) {
    auto r = run_graph(u, read_graph(path));
    INFO(r.res.error << r.log);
    REQUIRE(r.res.ok);
    REQUIRE(r.count("read", "scenes") == 5);
  }
  auto r = run_graph(u, read_graph(s.res.out_dir + "/export"));
  std::map<std::string, std::string> type_of = {{"office", "office"}, {"pantry", "kitchen"}, {"WC", "bathroom"},
                                                {"conferenceRoom", "conference_room"}, {"hallway", "corridor"}};
  std::string rooms[] = {"office", "pantry", "WC", "conferenceRoom", "hallway"};
  std::map<std::string, std::shared_ptr<const Scene>> by_id;
  for (int i = 0; i < 5; ++i) by_id[r.get<Scene>("read", "scenes", i)->id] = r.get<Scene>("read", "scenes", i);
  for (int i = 0; i < 5; ++i) {
    std::string want = "Area_1_" + rooms[i] + "_" + std::to_string(i + 1);
    REQUIRE(by_id.count(want));
    auto sc = by_id[want];
    CHECK(sc->room_type == type_of[rooms[i]]);
    CHECK(sc->info.at("dataset") == "s3dis");
    CHECK(sc->info.at("frame") == "z_up");
    // Same points as the generator's scan, raised by the export's 0.8 m.
    auto gen = s.get<Scene>("synth", "scenes", i);
    CHECK(sc->cloud->size() == gen->cloud->size());
    std::string base = s.res.out_dir + "/scenes/room_00" + std::to_string(i) + "_" + kPlaces[i];
    auto parts = read_parts(base + ".parts.csv");
    auto objects = read_objects(base + ".objects.csv");
    std::map<std::string, std::vector<const PartRow*>> by_class;
    for (auto& pr : parts) by_class[objects[pr.label]].push_back(&pr);
    // S3DIS names: desk -> table, shelf -> bookcase -> shelf, whiteboard -> board -> whiteboard.
    by_class["table"].insert(by_class["table"].end(), by_class["desk"].begin(), by_class["desk"].end());
    std::size_t far = 0, n = 0;
    for (auto& q : *sc->cloud) {
      REQUIRE(q.label > 0);
      std::string cls = sc->classes.at(q.label);
      REQUIRE(by_class.count(cls));
      double w[3] = {q.x, q.y, q.z - 0.8}, best = 1e9;
      for (auto* pr : by_class[cls]) best = std::min(best, surface_distance(*pr, w));
      far += best > 0.004;  // 1 mm text precision, 2 mm cylinder facets
      ++n;
    }
    CHECK(n > 1000);
    CHECK(far == 0);
    // Instances: one per annotation file, labels = instances.
    std::set<uint32_t> inst(sc->instance.begin(), sc->instance.end());
    CHECK(inst.size() == sc->classes.size());
  }
  // Names the map changed, where the room's scan holds the object.
  auto ann = s.res.out_dir + "/export/Area_1/";
  std::size_t renamed = 0;
  for (auto [room, file, cls] : {std::tuple<std::string, std::string, std::string>{"office_1", "bookcase_1", "shelf"},
                                 {"office_1", "computer_mouse_1", "computer mouse"},
                                 {"conferenceRoom_4", "board_1", "whiteboard"},
                                 {"office_1", "trash_bin_1", "trash bin"}}) {
    if (!fs::exists(ann + room + "/Annotations/" + file + ".txt")) continue;
    CAPTURE(room, file);
    CHECK_FALSE(by_id["Area_1_" + room]->labels_of(cls).empty());
    ++renamed;
  }
  CHECK(renamed >= 2);
}

TEST_CASE("a PLY mesh is sampled uniformly at the spacing asked for", "[datasets]") {
  TempDir t;
  // A 2 m x 1 m rectangle (two triangles) and a 1 m x 1 m one standing on it: 3 m^2.
  std::ofstream o(t / "quad.ply");
  o << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
       "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 3\n"
       "property list uchar int vertex_indices\nend_header\n"
       "0 0 0 255 0 0\n2 0 0 255 0 0\n2 1 0 255 0 0\n0 1 0 255 0 0\n"
       "0 0 0 0 0 255\n1 0 0 0 0 255\n1 0 1 0 0 255\n0 0 1 0 0 255\n"
       "3 0 1 2\n3 0 2 3\n4 4 5 6 7\n";
  o.close();
  for (double sp : {0.01, 0.02, 0.05}) {
    auto r = run_graph(t, read_graph(t / "quad.ply", p("sample_spacing", std::to_string(sp))));
    INFO(r.res.error << r.log);
    REQUIRE(r.res.ok);
    auto sc = r.get<Scene>("read", "scenes");
    double want = 3.0 / (sp * sp);
    CHECK(std::fabs(sc->cloud->size() - want) < 4 * std::sqrt(want) + 3);
    std::size_t off = 0, floor = 0;
    for (auto& q : *sc->cloud) {
      bool on_floor = std::fabs(q.z) < 1e-6 && q.x >= -1e-6 && q.x <= 2 + 1e-6 && q.y >= -1e-6 && q.y <= 1 + 1e-6;
      bool on_wall = std::fabs(q.y) < 1e-6 && q.x >= -1e-6 && q.x <= 1 + 1e-6 && q.z >= -1e-6 && q.z <= 1 + 1e-6;
      off += !(on_floor || on_wall);
      floor += on_floor && !on_wall;
    }
    CHECK(off == 0);
    // Two thirds of the area is floor.
    CHECK(std::fabs(floor / double(sc->cloud->size()) - 2.0 / 3) < 0.03);
  }
  // mesh=vertices reads the 8 vertices as points.
  auto r = run_graph(t, read_graph(t / "quad.ply", p("mesh", "vertices") + p("min_points", "1")));
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  CHECK(r.get<Scene>("read", "scenes")->cloud->size() == 8);
}

TEST_CASE("NYU frames: the synonym map renames the legend and maps the scene type", "[datasets][data]") {
  TempDir t;
  auto r = run_graph(t, read_graph(shared_data("nyu/nyu_0001.pcd")));
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto sc = r.get<Scene>("read", "scenes");
  CHECK(sc->room_type == "kitchen");
  CHECK(sc->info.at("dataset") == "nyu40");
  CHECK_FALSE(sc->labels_of("refrigerator").empty());  // NYU40 spells it refridgerator
  CHECK(sc->labels_of("refridgerator").empty());
  CHECK_FALSE(sc->labels_of("otherprop").empty());
}

TEST_CASE("broken dataset folders fail with the file and what is wrong", "[datasets][bad-input]") {
  TempDir t;
  auto s = synth_export(t, "scannet", 1);
  REQUIRE(s.res.ok);
  std::string scan = s.res.out_dir + "/export/scene0000_00";
  auto expect_error = [&](const std::string& path, const std::string& needle) {
    TempDir u;
    auto r = run_graph(u, read_graph(path));
    INFO(r.res.error);
    CHECK_FALSE(r.res.ok);
    CHECK(r.res.error.find(needle) != std::string::npos);
  };
  SECTION("segments of the wrong length") {
    std::ofstream(scan + "/scene0000_00_vh_clean_2.0.010000.segs.json") << "{\"segIndices\": [1, 2, 3]}";
    expect_error(scan, "segs.json' has 3 segment indices for");
  }
  SECTION("an aggregation that is not JSON") {
    std::ofstream(scan + "/scene0000_00.aggregation.json") << "{\"segGroups\": [";
    expect_error(scan, "aggregation.json' is not valid JSON");
  }
  SECTION("a bad axisAlignment") {
    std::ofstream(scan + "/scene0000_00.txt") << "axisAlignment = 1 0 0\nsceneType = Office\n";
    expect_error(scan, "axisAlignment needs 16 numbers, found 3");
  }
  SECTION("a truncated mesh") {
    auto ply = scan + "/scene0000_00_vh_clean_2.ply";
    fs::resize_file(ply, fs::file_size(ply) / 2);
    expect_error(scan, "scene0000_00_vh_clean_2.ply");
  }
  SECTION("an S3DIS annotation of garbage") {
    TempDir v;
    v.file("Area_2/office_1/office_1.txt", "0 0 0 1 1 1\n");
    std::string junk;
    for (int k = 0; k < 50; ++k) junk += k % 3 ? "1 2 3 4 5 6\n" : "1 2 x\n";
    v.file("Area_2/office_1/Annotations/chair_1.txt", junk);
    expect_error(v / "Area_2/office_1", "chair_1.txt': 17 of 50 lines are not 'x y z r g b' (first: line 1)");
  }
  SECTION("a folder with nothing the reader knows") {
    TempDir v;
    v.file("notes/readme.md", "hello");
    expect_error(v / "notes", "holds no file matching '*.pcd', and no ScanNet scan or S3DIS room");
  }
}

TEST_CASE("transfer_rooms graph: a model trained on synthetic rooms evaluates on ScanNet-layout meshes sampled at another density",
          "[datasets][graphs][slow]") {
  // Rooms the training never saw, exported as ScanNet scans: meshes (sampled at 1 cm by the
  // reader, resampled to 2 cm like the 2 cm synthetic scans), their bins called "trash can",
  // the files rotated off the axes with an axisAlignment, identity pose. No hand edits:
  // the graph's defaults do the rest.
  TempDir t;
  auto s = run_graph(t, "<graph seed=\"1\"><node id=\"synth\" stage=\"scene.synthesize\">" + p("rooms", "2") +
                            p("places", "office,kitchen") + p("first", "4000") + p("views", "4") + p("width", "160") +
                            p("height", "120") + p("export", "scannet") + p("write", "false") + "</node></graph>");
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  Overrides ov;
  ov.vars = {{"test", s.res.out_dir + "/export"}, {"object_class", "trash bin"}, {"object_size", "0.3"},
             {"train_rooms", "5"}, {"surroundings_rooms", "5"}, {"max_train_samples", "1500"}};
  Planned pl = plan_file(std::string(CTX3D_SOURCE_DIR) + "/graphs/transfer_rooms.xml", ov, stage_registry());
  INFO(pl.all());
  REQUIRE(pl.ok);
  RunOptions opt;
  opt.out_dir = t / "transfer";
  opt.use_cache = false;
  opt.keep_outputs = true;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  auto res = run_plan(pl.plan, opt);
  INFO(res.error << log.str());
  REQUIRE(res.ok);
  auto get = [&](const std::string& node, const std::string& port, std::size_t i = 0) {
    return res.outputs.at(node).at(port).at(i).second;
  };
  // The reader found both scans, the synonyms made their bins "trash bin", the frame was
  // taken as z-up (no wall for a floor): the floor's points lie at z = 0.
  REQUIRE(res.outputs.at("test_read").at("scenes").size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    auto sc = data_cast<Scene>(get("test_world", "scene", i));
    REQUIRE(sc);
    CHECK_FALSE(sc->labels_of("trash bin").empty());
    auto floor = sc->labels_of("floor");
    REQUIRE(floor.size() == 1);
    std::vector<float> z;
    for (auto& q : *sc->cloud)
      if (q.label == floor[0]) z.push_back(q.z);
    REQUIRE(z.size() > 1000);
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    CHECK(std::fabs(z[z.size() / 2]) < 0.02);
    auto rs = data_cast<Scene>(get("test_resample", "scene", i));
    REQUIRE(rs);
    CHECK(rs->cloud->size() < sc->cloud->size() + 1);
  }
  // Evaluated beside the competitors, with and without the bins.
  auto m = data_cast<Metrics>(get("evaluate", "metrics"));
  REQUIRE(m);
  CHECK(m->at("instances") >= 2);
  CHECK(m->at("proximity.AUROC") >= 0.8);  // the bins are there: the labels reached the candidates (measured 0.87)
  CHECK(std::isfinite(m->at("model.E(5%)")));
  auto r = data_cast<Metrics>(get("removed_evaluate", "metrics"));
  REQUIRE(r);
  CHECK(r->at("instances") >= 2);
  CHECK(std::isfinite(r->at("paired.strongest.E(5%)")));
  // The removed rooms are answered by the second model: trained on rooms scanned without
  // the bins, on VFH with the geometric descriptors, and written beside the first.
  CHECK(fs::exists(opt.out_dir + "/model.ctx3d"));
  CHECK(fs::exists(opt.out_dir + "/surroundings_model.ctx3d"));
  std::size_t bin_points = 0, removed_points = 0;
  for (std::size_t i = 0; i < res.outputs.at("synth_surr").at("scenes").size(); ++i) {
    auto sc = data_cast<Scene>(get("synth_surr", "scenes", i));
    REQUIRE(sc);
    auto bins = sc->labels_of("trash bin");
    for (auto& q : *sc->cloud) bin_points += std::count(bins.begin(), bins.end(), q.label);
    removed_points += sc->removed->size();
  }
  CHECK(bin_points == 0);     // no sample sees a bin
  CHECK(removed_points > 0);  // but where they stood is known
  auto surr_features = data_cast<Samples>(get("surr_train_features", "samples"));
  auto features = data_cast<Samples>(get("train_features", "samples"));
  REQUIRE(surr_features);
  REQUIRE(features);
  CHECK(surr_features->dim > features->dim);
}
