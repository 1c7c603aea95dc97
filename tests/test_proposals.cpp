// Where to look first: greedy NMS on hand-made scores, search.proposals on a hand-made room
// (a table of known height), the renderer's instances and markers, and `ctx3d query` end to
// end with a model trained here on two mOSD scans.
#include <catch2/catch.hpp>

#include <cairo.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <numeric>

#include "../plugins/common/proposals.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {

const StageInfo& stage(const std::string& name) {
  auto* s = stage_registry().find(name);
  if (!s) throw Error("stage " + name + " is not built");
  return *s;
}

using P3 = std::array<float, 3>;

// A room in the world frame: a 3 m x 3 m floor at z = 0 and a 1 m x 1 m table top at
// z = table_z centred at the origin, on a 2 cm grid; two bins (label 5) beside the table.
std::shared_ptr<Scene> room(double table_z) {
  auto s = std::make_shared<Scene>();
  s->id = "room";
  s->world_frame = true;
  s->classes[5] = "bin";
  auto add = [&](float x, float y, float z, uint32_t label) {
    pcl::PointXYZRGBL p;
    p.x = x, p.y = y, p.z = z;
    p.r = p.g = p.b = 160;
    p.label = label;
    s->cloud->push_back(p);
  };
  for (int i = -75; i <= 75; ++i)
    for (int j = -75; j <= 75; ++j) add(i * 0.02f, j * 0.02f, 0, 0);
  for (int i = -25; i <= 25; ++i)
    for (int j = -25; j <= 25; ++j) add(i * 0.02f, j * 0.02f, static_cast<float>(table_z), 0);
  // Two bins 1.6 m apart: the walls of boxes 0.2 m across, 0.4 m high.
  for (float cx : {-0.8f, 0.8f})
    for (int i = -5; i <= 5; ++i)
      for (int j = -5; j <= 5; ++j)
        if (std::abs(i) == 5 || std::abs(j) == 5)
          for (int k = 1; k <= 20; ++k) add(cx + i * 0.02f, -1.1f + j * 0.02f, k * 0.02f, 5);
  return s;
}

std::shared_ptr<Candidates> candidates(const std::vector<P3>& pts) {
  auto c = std::make_shared<Candidates>();
  c->scene_id = "room";
  c->points = pts;
  c->step = 0.05f;
  return c;
}
std::shared_ptr<Probabilities> probabilities(const std::vector<float>& p, const std::vector<uint8_t>& reached = {}) {
  auto r = std::make_shared<Probabilities>();
  r->scene_id = "room";
  r->object_class = "bin";
  r->p = p;
  r->reached = reached;
  return r;
}

// Pixels that differ between two same-sized PNGs, and their bounding box (below y0 only).
struct Diff {
  std::size_t n = 0;
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};
Diff diff_png(const std::string& a, const std::string& b, int from_y) {
  cairo_surface_t* s[2] = {cairo_image_surface_create_from_png(a.c_str()), cairo_image_surface_create_from_png(b.c_str())};
  Diff d;
  REQUIRE(cairo_surface_status(s[0]) == CAIRO_STATUS_SUCCESS);
  REQUIRE(cairo_surface_status(s[1]) == CAIRO_STATUS_SUCCESS);
  int W = cairo_image_surface_get_width(s[0]), H = cairo_image_surface_get_height(s[0]);
  REQUIRE(W == cairo_image_surface_get_width(s[1]));
  for (int y = from_y; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      auto px = [&](int k) {
        return *reinterpret_cast<const uint32_t*>(cairo_image_surface_get_data(s[k]) + y * cairo_image_surface_get_stride(s[k]) + 4 * x) & 0xffffff;
      };
      if (px(0) == px(1)) continue;
      ++d.n;
      d.x0 = std::min(d.x0, x), d.x1 = std::max(d.x1, x), d.y0 = std::min(d.y0, y), d.y1 = std::max(d.y1, y);
    }
  cairo_surface_destroy(s[0]);
  cairo_surface_destroy(s[1]);
  return d;
}

int run_cli(const std::string& args, const std::string& log) {
  std::string cmd = std::string(CTX3D_BINARY_DIR) + "/ctx3d " + args + " > " + log + " 2>&1";
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST_CASE("nms: two separated peaks are ranks 1 and 2, their neighbours suppressed", "[nms]") {
  // A line of candidates 5 cm apart; two bumps at x = 0.5 (0.9) and x = 1.5 (0.8).
  std::vector<P3> pts;
  std::vector<float> score;
  for (int k = 0; k <= 40; ++k) {
    float x = k * 0.05f;
    pts.push_back({x, 0, 0});
    score.push_back(std::max(0.9f - 2 * std::abs(x - 0.5f), 0.8f - 2 * std::abs(x - 1.5f)));
  }
  auto out = proposals::nms(pts, score, 0.3, 10);
  REQUIRE(out.size() >= 2);
  CHECK(out[0].at[0] == Approx(0.5));
  CHECK(out[0].score == Approx(0.9));
  CHECK(out[1].at[0] == Approx(1.5));
  CHECK(out[1].score == Approx(0.8));
  // No two proposals closer than the radius; scores never increase.
  for (std::size_t a = 0; a < out.size(); ++a)
    for (std::size_t b = a + 1; b < out.size(); ++b) {
      CHECK(std::abs(out[a].at[0] - out[b].at[0]) >= 0.3 - 1e-6);
      CHECK(out[a].score >= out[b].score);
    }
  // k = 2: only the peaks.
  auto two = proposals::nms(pts, score, 0.3, 2);
  REQUIRE(two.size() == 2);
  CHECK(two[0].candidate == 10);
  CHECK(two[1].candidate == 30);
}

TEST_CASE("nms: equal scores are ordered by the seed, the same for the same seed", "[nms]") {
  std::vector<P3> pts;
  for (int k = 0; k < 12; ++k) pts.push_back({static_cast<float>(k), 0, 0});
  std::vector<float> score(pts.size(), 0.5f);
  auto order = [&](uint64_t seed) {
    std::vector<std::size_t> o;
    for (auto& p : proposals::nms(pts, score, 0.1, pts.size(), seed)) o.push_back(p.candidate);
    return o;
  };
  CHECK(order(1).size() == pts.size());
  CHECK(order(1) == order(1));
  CHECK(order(1) != order(2));
  std::vector<std::size_t> by_index(pts.size());
  std::iota(by_index.begin(), by_index.end(), 0);
  CHECK(order(1) != by_index);  // ties do not favour the first cells
}

TEST_CASE("nms: unreached and non-finite candidates are never proposed", "[nms]") {
  std::vector<P3> pts = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  std::vector<float> score = {0.99f, NAN, 0.5f, 0.2f};
  std::vector<uint8_t> reached = {0, 1, 1, 1};
  auto out = proposals::nms(pts, score, 0.3, 10, 0, &reached);
  REQUIRE(out.size() == 2);
  CHECK(out[0].candidate == 2);
  CHECK(out[1].candidate == 3);
  // Without the flags every finite score counts.
  CHECK(proposals::nms(pts, score, 0.3, 10).size() == 3);
}

TEST_CASE("smooth: the mean within the radius, so a broad high region outranks a lone spike", "[nms]") {
  // A line 5 cm apart: a lone spike of 1.0 at x = 0.5 among zeros, and a plateau of 0.8
  // over x = 1.4-1.6; unreached (NaN) cells keep NaN and never count in a mean.
  std::vector<P3> pts;
  std::vector<float> score;
  for (int k = 0; k <= 40; ++k) {
    float x = k * 0.05f;
    pts.push_back({x, 0, 0});
    score.push_back(k == 10 ? 1.0f : (k >= 28 && k <= 32 ? 0.8f : 0.0f));
  }
  score[20] = NAN;
  auto s = proposals::smooth(pts, score, 0.12);  // two neighbours each side, off the float boundary
  REQUIRE(s.size() == score.size());
  CHECK(std::isnan(s[20]));
  // Brute force: the mean of the finite scores within 0.12 m.
  for (std::size_t c = 0; c < pts.size(); ++c) {
    if (c == 20) continue;
    double sum = 0;
    int n = 0;
    for (std::size_t j = 0; j < pts.size(); ++j)
      if (std::isfinite(score[j]) && std::abs(pts[j][0] - pts[c][0]) <= 0.12) sum += score[j], ++n;
    INFO(c);
    CHECK(s[c] == Approx(sum / n).margin(1e-6));
  }
  CHECK(s[10] == Approx(0.2));  // the spike alone among four zeros
  CHECK(s[30] == Approx(0.8));
  auto raw = proposals::nms(pts, score, 0.3, 1), smoothed = proposals::nms(pts, s, 0.3, 1);
  CHECK(raw[0].candidate == 10);
  CHECK(smoothed[0].candidate == 30);
  auto off = proposals::smooth(pts, score, 0);  // off: the scores themselves
  CHECK(off[10] == 1.0f);
  CHECK(off[29] == 0.8f);
  CHECK(std::isnan(off[20]));
}

TEST_CASE("ranks: shares of the scene's scores, ties at their mean rank, the same for any increasing transform", "[nms]") {
  std::vector<float> score = {0.f, 1.f, 1.f, NAN, 5.f, -2.f};
  auto r = proposals::ranks(score);
  REQUIRE(r.size() == score.size());
  CHECK(r[5] == Approx(1.0 / 5));
  CHECK(r[0] == Approx(2.0 / 5));
  CHECK(r[1] == Approx(3.5 / 5));
  CHECK(r[2] == r[1]);
  CHECK(std::isnan(r[3]));
  CHECK(r[4] == Approx(1.0));
  // A rule's scale (an offset of -1000 below a threshold, an exponential) changes the means
  // of scores, not those of ranks.
  // Two groups of five cells 5 cm apart, 1 m between them: mostly 0.9 with one -0.1 in the
  // middle, and 0.3 throughout; the second set of scores is the first with -1000 added to
  // every negative one.
  std::vector<P3> pts;
  std::vector<float> a;
  for (int k = 0; k < 5; ++k) {
    pts.push_back({k * 0.05f, 0, 0});
    a.push_back(k == 2 ? -0.1f : 0.9f);
  }
  for (int k = 0; k < 5; ++k) {
    pts.push_back({1.0f + k * 0.05f, 0, 0});
    a.push_back(0.3f);
  }
  std::vector<float> b = a;
  for (auto& v : b)
    if (v < 0) v -= 1000.f;
  auto sa = proposals::smooth(pts, proposals::ranks(a), 0.12), sb = proposals::smooth(pts, proposals::ranks(b), 0.12);
  for (std::size_t c = 0; c < pts.size(); ++c) CHECK(sa[c] == sb[c]);
  CHECK(sa[2] > sa[7]);  // by ranks the 0.9 group is the higher region either way
  auto ra = proposals::smooth(pts, a, 0.12), rb = proposals::smooth(pts, b, 0.12);
  CHECK(ra[2] > ra[7]);
  CHECK(rb[2] < rb[7]);  // by raw scores the offset turns it round
}

TEST_CASE("search.proposals: K proposals best first, the table height below, unreached skipped", "[stage]") {
  TempDir t;
  FakeContext ctx(stage("search.proposals"), t / "run");
  ctx.set("top", "3");
  ctx.set("object_size", "0.2");
  // 0: above the table (0.72 m), 1: 5 cm from 0 (suppressed), 2: above the floor,
  // 3: the best score but no sample reached it, 4: outside the room (nothing below).
  ctx.in["scene"] = room(0.72);
  ctx.in["candidates"] = candidates({{0.1f, 0.1f, 0.85f}, {0.15f, 0.1f, 0.85f}, {1.2f, 0.3f, 0.15f}, {-1.2f, 0.3f, 0.15f}, {4, 4, 1}});
  ctx.in["probabilities"] = probabilities({0.9f, 0.85f, 0.7f, 0.95f, 0.6f}, {1, 1, 1, 0, 1});
  ctx.run();
  auto table = data_cast<Table>(ctx.out.at("proposals"));
  REQUIRE(table);
  CHECK(table->columns == std::vector<std::string>{"rank", "x", "y", "z", "probability", "support_z", "candidate"});
  auto j = read_json(t / "run/proposals/room.json");
  INFO(j.dump(2));
  CHECK(j["scene"] == "room");
  CHECK(j["object_class"] == "bin");
  auto& p = j["proposals"];
  REQUIRE(p.size() == 3);
  CHECK(table->rows.size() == 3);
  CHECK(p[0]["rank"] == 1);
  CHECK(p[0]["probability"].get<double>() == Approx(0.9));
  CHECK(p[0]["support_height"].get<double>() == Approx(0.72).margin(1e-4));  // the table top
  CHECK(p[1]["probability"].get<double>() == Approx(0.7));
  CHECK(p[1]["support_height"].get<double>() == Approx(0.0).margin(1e-4));  // the floor
  CHECK(p[2]["position"][0].get<double>() == Approx(4));
  CHECK(p[2]["support_height"].is_null());  // nothing below
  CHECK(table->rows[2][5] == "");
  for (std::size_t k = 1; k < p.size(); ++k) CHECK(p[k - 1]["probability"] >= p[k]["probability"]);
  CHECK(table->rows[0][6] == "0");
  CHECK(ctx.metrics.at("proposals") == 3);
  CHECK(ctx.metrics.at("top_probability") == Approx(0.9));

  // The radius defaults to the object size: at 0.02 m the neighbour 5 cm away survives.
  FakeContext near(stage("search.proposals"), t / "near");
  near.set("radius", "0.02");
  near.in = ctx.in;
  near.run();
  auto jn = read_json(t / "near/proposals/room.json");
  REQUIRE(jn["proposals"].size() == 4);
  CHECK(jn["proposals"][1]["probability"].get<double>() == Approx(0.85));

  // smooth: a lone 0.9 beside a 0.1 (mean 0.5) comes after a plateau of three 0.8 cells;
  // an unreached 0.99 beside the lone cell is neither proposed nor counted in its mean.
  FakeContext sm(stage("search.proposals"), t / "smooth");
  sm.set("smooth", "0.12");
  sm.in["scene"] = room(0.72);
  sm.in["candidates"] =
      candidates({{0, 0, 0.85f}, {0, 0.05f, 0.85f}, {0.05f, 0, 0.85f}, {1, 0, 0.85f}, {1.05f, 0, 0.85f}, {1.1f, 0, 0.85f}});
  sm.in["probabilities"] = probabilities({0.9f, 0.1f, 0.99f, 0.8f, 0.8f, 0.8f}, {1, 1, 0, 1, 1, 1});
  sm.run();
  auto js = read_json(t / "smooth/proposals/room.json");
  INFO(js.dump(2));
  REQUIRE(js["proposals"].size() == 2);
  CHECK(js["proposals"][0]["position"][0].get<double>() >= 1.0);  // the plateau first
  CHECK(js["proposals"][0]["probability"].get<double>() == Approx(0.8));  // its own probability, not the mean
  CHECK(js["proposals"][1]["position"][0].get<double>() == Approx(0));
  CHECK(sm.metrics.at("top_probability") == Approx(0.8));
}

TEST_CASE("search.proposals: refuses a scene outside the world frame and mismatched inputs", "[stage]") {
  TempDir t;
  FakeContext ctx(stage("search.proposals"), t / "run");
  auto s = room(0.7);
  s->world_frame = false;
  ctx.in["scene"] = s;
  ctx.in["candidates"] = candidates({{0, 0, 1}});
  ctx.in["probabilities"] = probabilities({0.5f});
  CHECK_THROWS_WITH(ctx.run(), Catch::Contains("world frame"));
  ctx.in["scene"] = room(0.7);
  ctx.in["probabilities"] = probabilities({0.5f, 0.4f});
  CHECK_THROWS_WITH(ctx.run(), Catch::Contains("2 probabilities for 1 candidates"));
}

TEST_CASE("render.heatmap: one outline per instance, removed ones counted, proposals as markers", "[pictures]") {
  TempDir t;
  auto scene = room(0.72);
  std::vector<P3> pts;
  std::vector<float> p;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) {
      pts.push_back({i * 0.1f, j * 0.1f, 0.85f});
      p.push_back(0.5f + 0.02f * (i + j) / 2);
    }
  auto render = [&](const std::string& dir, std::shared_ptr<Scene> s, std::shared_ptr<Table> proposals) {
    FakeContext ctx(stage("render.heatmap"), t / dir);
    ctx.set("width", "500");
    ctx.set("height", "400");
    ctx.set("views", "top,perspective");
    ctx.in["scene"] = s;
    ctx.in["candidates"] = candidates(pts);
    ctx.in["probabilities"] = probabilities(p);
    if (proposals) ctx.in["proposals"] = proposals;
    ctx.run();
    return ctx.metrics;
  };
  // Both bins share label 5: still two instances, two outlines.
  auto m = render("plain", scene, nullptr);
  CHECK(m.at("instances") == 2);
  CHECK(m.at("instances_removed") == 0);
  CHECK(m.at("instances_outlined.top") == 2);

  // A proposal at (0.5, -0.5): in the top view the picture changes there and nowhere else
  // below the legend line.
  auto table = std::make_shared<Table>();
  table->columns = {"rank", "x", "y", "z", "probability", "support_z", "candidate"};
  table->rows = {{"1", "0.5", "-0.5", "0.85", "0.9", "0.72", "0"}};
  auto mm = render("marked", scene, table);
  CHECK(mm.at("proposals_drawn.top") == 1);
  CHECK(mm.at("proposals_drawn.perspective") == 1);
  // Top view: extent 3 m x 3 m (the floor), plot 410 x 324 px between a 50 px title band
  // and a 26 px scale-bar band.
  double scale = 0.94 * std::min(410 / 3.0, 324 / 3.0), u = 205 + scale * 0.5, v = 50 + 162 + scale * 0.5;
  auto d = diff_png(t / "plain/pictures/room_top.png", t / "marked/pictures/room_top.png", 60);
  INFO("diff " << d.n << " px in [" << d.x0 << "," << d.x1 << "] x [" << d.y0 << "," << d.y1 << "], marker at " << u << "," << v);
  CHECK(d.n > 200);
  CHECK(std::abs((d.x0 + d.x1) / 2.0 - u) < 3);
  CHECK(std::abs((d.y0 + d.y1) / 2.0 - v) < 3);
  CHECK(d.x1 - d.x0 < 30);
  CHECK(d.y1 - d.y0 < 30);
  auto dp = diff_png(t / "plain/pictures/room_perspective.png", t / "marked/pictures/room_perspective.png", 60);
  CHECK(dp.n > 200);
  CHECK(dp.x1 - dp.x0 < 30);

  // One bin taken out (as scene.remove_objects does): still outlined, counted as removed.
  auto removed = std::make_shared<Scene>(*scene);
  removed->cloud.reset(new Cloud);
  removed->removed.reset(new Cloud);
  for (auto& q : *scene->cloud) (q.label == 5 && q.x > 0 ? *removed->removed : *removed->cloud).push_back(q);
  auto mr = render("removed", removed, table);
  CHECK(mr.at("instances") == 2);
  CHECK(mr.at("instances_removed") == 1);
  CHECK(mr.at("instances_outlined.top") == 2);
  fs::copy_file(t / "removed/pictures/room_top.png", fs::path(CTX3D_BINARY_DIR) / "proposals_removed_top.png",
                fs::copy_options::overwrite_existing);
}

TEST_CASE("search.proposals and render.heatmap in a graph on a synthetic kitchen", "[pictures]") {
  TempDir t;
  auto r = run_graph_with(full_registry(), t, R"(<graph seed="1">
  <node id="synth" stage="scene.synthesize"><param name="rooms" value="1"/><param name="places" value="kitchen"/>
    <param name="write" value="false"/></node>
  <node id="world" stage="scene.transform"><input port="scene" from="synth.scenes"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="0.3"/><param name="object_class" value="trash bin"/>
    <input port="scene" from="world.scene"/></node>
  <node id="probs" stage="test.label_probabilities"><param name="object_class" value="trash bin"/>
    <input port="candidates" from="cand.candidates"/></node>
  <node id="proposals" stage="search.proposals"><param name="top" value="5"/><param name="prefix" value="q_"/>
    <input port="candidates" from="cand.candidates"/><input port="probabilities" from="probs.probabilities"/>
    <input port="scene" from="world.scene"/></node>
  <node id="pictures" stage="render.heatmap"><param name="width" value="600"/><param name="height" value="450"/>
    <input port="scene" from="world.scene"/><input port="candidates" from="cand.candidates"/>
    <input port="probabilities" from="probs.probabilities"/><input port="proposals" from="proposals.proposals"/></node>
</graph>)", "kitchen.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto j = read_json(r.res.out_dir + "/q_proposals/room_000_kitchen.json");
  REQUIRE(j["proposals"].size() == 5);
  for (std::size_t k = 1; k < 5; ++k) CHECK(j["proposals"][k - 1]["probability"] >= j["proposals"][k]["probability"]);
  CHECK(j["proposals"][0]["probability"].get<double>() == Approx(0.9));  // a labelled positive: beside a bin
  CHECK(j["proposals"][0]["support_height"].is_number());
  for (std::string view : {"top", "perspective"}) CHECK(fs::exists(r.res.out_dir + "/pictures/room_000_kitchen_" + view + ".png"));
  fs::copy_file(r.res.out_dir + "/pictures/room_000_kitchen_top.png", fs::path(CTX3D_BINARY_DIR) / "proposals_kitchen_top.png",
                fs::copy_options::overwrite_existing);
  auto pics = r.get<Table>("proposals", "proposals");
  REQUIRE(pics);
  CHECK(pics->rows.size() == 5);
}

TEST_CASE("ctx3d query: clear errors for a missing scene or model", "[cli]") {
  TempDir t;
  std::string log = t / "log.txt";
  CHECK(run_cli("query " + t / "missing.pcd" + " --model " + t / "m.ctx3d", log) == 1);
  CHECK(read_text_file(log).find("scene file '" + t / "missing.pcd" + "' does not exist") != std::string::npos);
  std::string scene = shared_data("mosd/test3.pcd");
  CHECK(run_cli("query " + scene, log) == 2);
  CHECK(read_text_file(log).find("query needs --model") != std::string::npos);
  CHECK(run_cli("query " + scene + " --model " + t / "m.ctx3d", log) == 1);
  CHECK(read_text_file(log).find("model file '" + t / "m.ctx3d" + "' does not exist") != std::string::npos);
  CHECK(run_cli("query " + scene + " --model " + scene + " --top 0", log) == 2);
  CHECK(read_text_file(log).find("--top needs a whole number") != std::string::npos);
  CHECK(run_cli("query " + scene + " --model " + scene + " --reference wall", log) == 2);
  CHECK(read_text_file(log).find("--reference is floor or support") != std::string::npos);
  CHECK(run_cli("query " + scene + " --model " + scene + " --object-size 10cm", log) == 2);
  CHECK(read_text_file(log).find("--object-size needs a length") != std::string::npos);
  CHECK(run_cli("query " + scene + " --modle x", log) == 2);
  CHECK(read_text_file(log).find("did you mean '--model'") != std::string::npos);
}

TEST_CASE("ctx3d query: a model trained on two mOSD scans, then K proposals and a picture for a test scan", "[cli]") {
  TempDir t;
  std::string log = t / "train.log";
  const std::string tabletop = " --set labels=mosd --set reference=support --set object_class=object --set object_size=0.1"
                               " --set normal_radius=0.015 --set train_negative_share=1 --set max_train_samples=600";
  int rc = run_cli("run " + std::string(CTX3D_SOURCE_DIR) + "/graphs/train_context.xml --set scenes=" + shared_data("mosd") +
                       " --set glob=learn1?.pcd --set train_read.max_scenes=2" + tabletop + " --out " + t / "train" +
                       " --cache " + t / "cache" + " --no-progress",
                   log);
  INFO(read_text_file(log));
  REQUIRE(rc == 0);
  REQUIRE(fs::exists(t / "train/model.ctx3d"));
  log = t / "query.log";
  rc = run_cli("query " + shared_data("mosd/test3.pcd") + " --model " + t / "train/model.ctx3d" +
                   " --top 4 --object-class object --object-size 0.1 --reference support --set labels=mosd"
                   " --set normal_radius=0.015 --out " + t / "q" + " --cache " + t / "cache" + " --no-progress",
               log);
  std::string out = read_text_file(log);
  INFO(out);
  REQUIRE(rc == 0);
  std::string json_file = t / "q/proposals/test3.json";
  CHECK(out.find("proposals: " + json_file) != std::string::npos);
  CHECK(out.find("picture: " + t / "q/pictures/test3_top.png") != std::string::npos);
  auto j = read_json(json_file);
  CHECK(j["object_class"] == "object");
  REQUIRE(j["proposals"].size() == 4);
  for (std::size_t k = 1; k < 4; ++k) CHECK(j["proposals"][k - 1]["probability"] >= j["proposals"][k]["probability"]);
  // A tabletop scan with the table as reference: the surfaces below sit near z = 0.
  CHECK(j["proposals"][0]["support_height"].is_number());
  CHECK(fs::exists(t / "q/pictures/test3_top.png"));
  CHECK(fs::exists(t / "q/pictures/test3_perspective.png"));
  CHECK(fs::exists(t / "q/heatmaps/test3.ply"));
  fs::copy_file(t / "q/pictures/test3_top.png", fs::path(CTX3D_BINARY_DIR) / "query_top.png",
                fs::copy_options::overwrite_existing);
}
