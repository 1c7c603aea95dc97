// scene.resample and the preprocessing record (issue #14): voxel centroids, majority labels
// and instances, removed points, the measured spacing, pass-through at spacing 0, the sparse
// warning, the normal radius recorded (and derived from the spacing), and a model that
// refuses samples made with another object size or spacing, on hand-made clouds and on
// small synthetic rooms.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {

pcl::PointXYZRGBL pt(float x, float y, float z, uint8_t r, uint8_t g, uint8_t b, uint32_t label) {
  pcl::PointXYZRGBL p;
  p.x = x; p.y = y; p.z = z;
  p.r = r; p.g = g; p.b = b; p.a = 255;
  p.label = label;
  return p;
}


// Every parameter at its declared default, then the given ones (canonical text and value
// parsed as a graph would).
void defaults(DirectContext& ctx, const std::string& stage, const std::map<std::string, std::string>& set = {}) {
  auto* info = stage_registry().find(stage);
  REQUIRE(info);
  for (auto& ps : info->spec.params) {
    std::string raw = set.count(ps.name) ? set.at(ps.name) : ps.def.value_or("");
    std::string err;
    ctx.params[ps.name] = parse_param_value(ps, raw, err);
    REQUIRE(err.empty());
  }
}

void run_stage(DirectContext& ctx, const std::string& stage) {
  auto* info = stage_registry().find(stage);
  REQUIRE(info);
  auto s = Registry::create(*info);
  s->run(ctx);
}

std::shared_ptr<const Scene> resample(std::shared_ptr<const Scene> s, const std::string& spacing, DirectContext& ctx) {
  ctx.in["scene"] = s;
  defaults(ctx, "scene.resample", {{"spacing", spacing}});
  run_stage(ctx, "scene.resample");
  return data_cast<Scene>(ctx.out.at("scene"));
}

// A plane z = 0 on a regular grid (step metres) over [0, size)^2.
std::shared_ptr<Scene> plane(float step, float size) {
  auto s = std::make_shared<Scene>();
  s->id = "plane";
  const int n = static_cast<int>(std::lround(size / step));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) s->cloud->push_back(pt(i * step + step / 2, j * step + step / 2, 0, 100, 100, 100, 1));
  s->cloud->width = static_cast<uint32_t>(s->cloud->size());
  s->cloud->height = 1;
  s->world_frame = true;
  s->sensor_origin = {{0.2f, 0.2f, 1.0f}};
  return s;
}

// A scene where every voxel of edge 0.1 has known points: voxel (0,0,0) holds 3 points,
// two of label 2 (instance 7 and 7) and one of label 1 (instance 0); voxel (1,0,0) holds
// two points of label 3 with instances 4 and 5 (a tie: the smaller id); voxel (0,0,-1) holds
// one point. The input order is scrambled; removed points form one voxel of their own.
std::shared_ptr<Scene> hand_made() {
  auto s = std::make_shared<Scene>();
  s->id = "hand";
  s->cloud->push_back(pt(0.15f, 0.02f, 0.03f, 10, 20, 30, 3));    // voxel (1,0,0)
  s->cloud->push_back(pt(0.01f, 0.01f, 0.01f, 0, 0, 0, 2));       // voxel (0,0,0)
  s->cloud->push_back(pt(0.05f, 0.05f, -0.05f, 1, 2, 3, 1));      // voxel (0,0,-1)
  s->cloud->push_back(pt(0.03f, 0.05f, 0.02f, 30, 60, 90, 1));    // voxel (0,0,0)
  s->cloud->push_back(pt(0.19f, 0.08f, 0.07f, 30, 40, 50, 3));    // voxel (1,0,0)
  s->cloud->push_back(pt(0.08f, 0.09f, 0.06f, 60, 120, 180, 2));  // voxel (0,0,0)
  s->instance = {5, 7, 0, 0, 4, 7};
  s->cloud->width = static_cast<uint32_t>(s->cloud->size());
  s->cloud->height = 1;
  s->removed->push_back(pt(0.51f, 0.51f, 0.01f, 200, 0, 0, 9));
  s->removed->push_back(pt(0.53f, 0.55f, 0.03f, 100, 0, 0, 9));
  s->removed->push_back(pt(0.52f, 0.56f, 0.02f, 0, 0, 0, 8));
  s->removed_instance = {3, 3, 2};
  s->classes = {{1, "table"}, {2, "mug"}, {3, "bowl"}, {8, "cup"}, {9, "box"}};
  return s;
}

bool same_points(const Cloud& a, const Cloud& b) {
  return a.size() == b.size() && std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(a.points[0])) == 0;
}

std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }

}  // namespace

TEST_CASE("voxel centroids, mean colour, majority label and instance, removed points", "[resample]") {
  DirectContext ctx;
  auto in = hand_made();
  auto out = resample(in, "0.1", ctx);
  const auto& c = *out->cloud;
  REQUIRE(c.size() == 3);
  REQUIRE(out->instance.size() == 3);
  // Sorted by voxel key: (0,0,-1), (0,0,0), (1,0,0).
  CHECK(c[0].x == Approx(0.05f));
  CHECK(c[0].z == Approx(-0.05f));
  CHECK(c[0].label == 1);
  CHECK(out->instance[0] == 0);
  CHECK(c[1].x == Approx((0.01 + 0.03 + 0.08) / 3));
  CHECK(c[1].y == Approx((0.01 + 0.05 + 0.09) / 3));
  CHECK(c[1].z == Approx((0.01 + 0.02 + 0.06) / 3));
  CHECK(int(c[1].r) == 30);
  CHECK(int(c[1].g) == 60);
  CHECK(int(c[1].b) == 90);
  CHECK(c[1].label == 2);         // two of three points are mugs
  CHECK(out->instance[1] == 7);   // the mugs' instance, not the table point's 0
  CHECK(c[2].x == Approx(0.17f));
  CHECK(int(c[2].r) == 20);
  CHECK(int(c[2].g) == 30);
  CHECK(c[2].label == 3);
  CHECK(out->instance[2] == 4);   // a tie between 4 and 5: the smaller
  CHECK(c.width == 3);
  CHECK(c.height == 1);
  // The removed points: one voxel, the majority label 9 and its instance 3.
  REQUIRE(out->removed->size() == 1);
  REQUIRE(out->removed_instance.size() == 1);
  CHECK((*out->removed)[0].label == 9);
  CHECK(out->removed_instance[0] == 3);
  CHECK((*out->removed)[0].x == Approx((0.51 + 0.53 + 0.52) / 3));
  CHECK(int((*out->removed)[0].r) == 100);
  // Everything else is kept; the input is not touched.
  CHECK(out->classes == in->classes);
  CHECK(out->id == "hand");
  CHECK(in->cloud->size() == 6);
  CHECK(out->info.at("spacing") == "0.1");
  CHECK(ctx.metrics.at("points") == 3);
  CHECK(ctx.metrics.at("points_input") == 6);
  CHECK(ctx.metrics.at("removed_points") == 1);

  SECTION("the output does not depend on the input's point order") {
    auto shuffled = std::make_shared<Scene>(*in);
    shuffled->cloud.reset(new Cloud);
    std::vector<std::size_t> order = {4, 2, 0, 5, 1, 3};
    shuffled->instance.clear();
    for (auto k : order) {
      shuffled->cloud->push_back((*in->cloud)[k]);
      shuffled->instance.push_back(in->instance[k]);
    }
    DirectContext ctx2;
    auto out2 = resample(shuffled, "0.1", ctx2);
    REQUIRE(out2->cloud->size() == 3);
    for (std::size_t k = 0; k < 3; ++k) {
      CHECK((*out2->cloud)[k].label == c[k].label);
      CHECK((*out2->cloud)[k].x == Approx(c[k].x).epsilon(1e-6));
    }
    CHECK(out2->instance == out->instance);
  }
}

TEST_CASE("scans without instance ids stay without, mismatched ids are an error", "[resample]") {
  DirectContext ctx;
  auto in = hand_made();
  in->instance.clear();
  in->removed_instance.clear();
  auto out = resample(in, "0.1", ctx);
  CHECK(out->instance.empty());
  CHECK(out->removed_instance.empty());
  auto bad = hand_made();
  bad->instance.pop_back();
  DirectContext ctx2;
  CHECK_THROWS_WITH(resample(bad, "0.1", ctx2), Catch::Contains("5 instance ids for 6 points"));
}

TEST_CASE("a dense plane measures the target spacing, and the scan's own spacing before", "[resample]") {
  DirectContext ctx;
  auto in = plane(0.002f, 0.4f);  // 40,000 points 2 mm apart
  auto out = resample(in, "0.01", ctx);
  CHECK(ctx.metrics.at("spacing_measured_input") == Approx(0.002).epsilon(0.05));
  CHECK(ctx.metrics.at("spacing_measured") == Approx(0.01).epsilon(0.1));
  CHECK(out->cloud->size() == 40 * 40);
  CHECK(out->info.at("spacing") == "0.01");
  CHECK(std::stod(out->info.at("spacing_measured")) == Approx(0.01).epsilon(0.1));
  CHECK(std::stod(out->info.at("spacing_measured_input")) == Approx(0.002).epsilon(0.05));
  CHECK(ctx.infos.at("spacing") == "0.01");
  CHECK(ctx.warnings.empty());
}

TEST_CASE("spacing 0 passes the scan through bit for bit and only measures it", "[resample]") {
  DirectContext ctx;
  auto in = hand_made();
  auto out = resample(in, "0", ctx);
  CHECK(same_points(*out->cloud, *in->cloud));
  CHECK(same_points(*out->removed, *in->removed));
  CHECK(out->instance == in->instance);
  CHECK(out->removed_instance == in->removed_instance);
  CHECK(out->cloud->width == in->cloud->width);
  CHECK(out->cloud->height == in->cloud->height);
  CHECK(out->pose == in->pose);
  CHECK(out->sensor_origin == in->sensor_origin);
  CHECK(out->info.at("spacing") == "keep");
  CHECK(std::stod(out->info.at("spacing_measured")) > 0);
  CHECK(ctx.metrics.at("points") == ctx.metrics.at("points_input"));
  CHECK(ctx.warnings.empty());

  // And the serialised scene differs from the input's only by the info entries.
  auto copy = std::make_shared<Scene>(*in);
  copy->info = out->info;
  std::ostringstream a, b;
  copy->save(a);
  out->save(b);
  CHECK(a.str() == b.str());
}

TEST_CASE("a scan sparser than the target is a warning naming both spacings", "[resample]") {
  DirectContext ctx;
  auto in = plane(0.05f, 1.0f);  // points 5 cm apart
  auto out = resample(in, "0.01", ctx);
  CHECK(out->cloud->size() == in->cloud->size());
  REQUIRE(ctx.warnings.size() == 1);
  CHECK(ctx.warned("sparser than the target spacing"));
  CHECK(ctx.warned("0.05 m apart"));
  CHECK(ctx.warned("1.5 x 0.01 m"));
  // A target the scan meets: no warning.
  DirectContext ok;
  resample(in, "0.05", ok);
  CHECK(ok.warnings.empty());
}

TEST_CASE("a negative spacing is refused when the graph is validated", "[resample][bad-input]") {
  TempDir t;
  auto f = t.file("g.xml", "<graph>\n<node id=\"read\" stage=\"scene.read\">" + p("path", "x.pcd") +
                               "</node>\n<node id=\"rs\" stage=\"scene.resample\">" + p("spacing", "-0.01") +
                               "<input port=\"scene\" from=\"read.scenes\"/></node>\n</graph>\n");
  auto planned = plan_file(f, {}, stage_registry());
  INFO(planned.all());
  CHECK_FALSE(planned.ok);
  CHECK(planned.has("spacing", 3));
  CHECK(planned.has("[0, 10]"));
}

TEST_CASE("normals record their radius, radius 0 derives it from the spacing", "[resample][normals]") {
  DirectContext rs;
  auto scene = resample(plane(0.004f, 0.4f), "0.02", rs);
  auto normals = [&](const std::string& radius, DirectContext& ctx) {
    ctx.in["scene"] = scene;
    defaults(ctx, "scene.normals", {{"radius", radius}});
    run_stage(ctx, "scene.normals");
    return data_cast<Normals>(ctx.out.at("normals"));
  };
  DirectContext a;
  CHECK(normals("0.05", a)->radius == Approx(0.05f));
  DirectContext b;
  auto n = normals("0", b);
  CHECK(n->radius == Approx(0.03f));  // 1.5 x the target spacing 0.02
  CHECK(n->invalid == 0);
  CHECK(b.infos.at("radius") == "0.03");
  CHECK(b.warnings.empty());
  // A scan resampled to 5 mm: 1.5 x 0.005 is below the 1 cm floor.
  DirectContext rs2;
  scene = resample(plane(0.001f, 0.2f), "0.005", rs2);
  DirectContext c;
  CHECK(normals("0", c)->radius == Approx(0.01f));
  // No target spacing: the measured one, with a warning (radii then differ between scans).
  DirectContext rs3;
  scene = resample(plane(0.02f, 1.0f), "0", rs3);
  DirectContext d;
  CHECK(normals("0", d)->radius == Approx(0.03f).epsilon(0.05));
  CHECK(d.warned("without a target spacing"));
}

TEST_CASE("balancing refuses scenes made with different preprocessing, naming both values", "[resample][balance]") {
  auto samples = [](const std::string& id, const std::string& radius, const std::string& measured) {
    auto s = std::make_shared<Samples>();
    s->dim = 1;
    s->blocks = {{"height", 0, 1}};
    s->scene_ids = {id};
    for (int k = 0; k < 4; ++k) {
      s->x.push_back(static_cast<float>(k));
      s->y.push_back(k % 2 ? 1 : -1);
      s->scene.push_back(0);
      s->qpoint.push_back(0);
      s->candidate.push_back(static_cast<uint32_t>(k));
    }
    s->provenance = {{"spacing", "0.02"}, {"normal_radius", radius}, {"object_size", "0.3"}, {"spacing_measured", measured},
                     {"feature_stage", "features.context_vfh"}};
    return s;
  };
  DirectContext ok;
  defaults(ok, "samples.balance");
  ok.gathered["samples"] = {{"a", samples("a", "0.03", "0.010")}, {"b", samples("b", "0.03", "0.012")},
                            {"c", samples("c", "0.03", "0.020")}};
  run_stage(ok, "samples.balance");
  auto merged = data_cast<Samples>(ok.out.at("samples"));
  CHECK(merged->provenance.at("normal_radius") == "0.03");
  CHECK(merged->provenance.at("spacing") == "0.02");
  CHECK(merged->provenance.at("spacing_measured") == "0.012");  // the median over scenes

  DirectContext bad;
  defaults(bad, "samples.balance");
  bad.gathered["samples"] = {{"a", samples("a", "0.03", "0.01")}, {"b", samples("b", "0.05", "0.01")}};
  CHECK_THROWS_WITH(run_stage(bad, "samples.balance"),
                    Catch::Contains("normal_radius 0.03 ('a') vs 0.05 ('b')") && Catch::Contains("different preprocessing"));
}

namespace {

// Small synthetic offices (a trash bin in each), scanned coarsely for speed.
std::string synth(const std::string& id, int rooms, int first) {
  return "<node id=\"" + id + "\" stage=\"scene.synthesize\">" + p("rooms", std::to_string(rooms)) + p("places", "office") +
         p("seed", "1") + p("first", std::to_string(first)) + p("views", "4") + p("width", "200") + p("height", "150") +
         p("id_prefix", id) + p("kb", shared_data("kb")) + p("write", "false") + "</node>\n";
}
std::string parts(const std::string& f) { return std::string(CTX3D_SOURCE_DIR) + "/graphs/parts/" + f; }

// Training: graphs/parts/train_core.xml on 3 rooms; the model goes to model.ctx3d.
std::string train_graph() {
  return "<graph seed=\"1\">\n<var name=\"object_size\" value=\"0.3\"/>\n" + synth("rooms", 3, 0) + "<include file=\"" +
         parts("train_core.xml") + "\"><input name=\"train_source\" from=\"rooms.scenes\"/></include>\n</graph>\n";
}
// Prediction with a model file: graphs/parts/preprocess.xml (prefix test_) and svm.predict.
std::string predict_graph(const std::string& model) {
  return "<graph seed=\"1\">\n" + synth("rooms", 1, 1000) + "<node id=\"load\" stage=\"model.read\">" + p("path", model) +
         "</node>\n<include file=\"" + parts("preprocess.xml") + "\" prefix=\"test_\"><input name=\"source\" from=\"rooms.scenes\"/></include>\n"
         "<node id=\"predict\" stage=\"svm.predict\"><input port=\"model\" from=\"load.model\"/>"
         "<input port=\"samples\" from=\"test_features.samples\"/><input port=\"candidates\" from=\"test_candidates.candidates\"/></node>\n"
         "</graph>\n";
}

Overrides vars(std::map<std::string, std::string> v, bool train = false) {
  Overrides ov;
  v.emplace("object_class", "trash bin");
  if (train) v.emplace("max_train_samples", "600");
  ov.vars = v;
  return ov;
}

}  // namespace

TEST_CASE("a model records its preprocessing and refuses samples made otherwise", "[resample][graph]") {
  TempDir t;
  auto train = run_graph_on(stage_registry(), t, train_graph(), "train.xml", vars({{"spacing", "0.02"}, {"object_size", "0.3"}}, true), 2);
  INFO(train.res.error << train.log);
  REQUIRE(train.res.ok);
  auto model = train.get<Model>("train", "model");
  REQUIRE(model);
  CHECK(model->meta.at("pre.spacing") == "0.02");
  CHECK(model->meta.at("pre.object_size") == "0.3");
  CHECK(model->meta.at("pre.normal_radius") == "0.03");
  CHECK(model->meta.at("pre.descriptor") == "context_vfh");
  CHECK(model->meta.at("pre.feature_stage") == "features.context_vfh");
  CHECK(model->meta.at("pre.feature_blocks") == "height:1,orientation:1,vfh_shape:180,vfh_viewpoint:128");
  CHECK(model->meta.at("pre.blob_radius") == "0.225");
  CHECK(model->meta.count("pre.spacing_measured") == 1);
  // The scenes carry the spacing; the training samples their provenance.
  auto scene = train.get<Scene>("train_resample", "scene");
  REQUIRE(scene);
  CHECK(scene->info.at("spacing") == "0.02");
  // model.write / model.read keep the record.
  const std::string file = train.res.out_dir + "/model.ctx3d";
  REQUIRE(fs::exists(file));
  {
    std::ifstream in(file, std::ios::binary);
    auto back = Model::load(in);
    CHECK(back->meta == model->meta);
  }

  {  // the same preprocessing runs
    auto r = run_graph_on(stage_registry(), t, predict_graph(file), "same.xml", vars({{"spacing", "0.02"}, {"object_size", "0.3"}}), 2);
    INFO(r.res.error << r.log);
    CHECK(r.res.ok);
    CHECK(r.get<Probabilities>("predict", "probabilities"));
    CHECK(r.log.find("spacing of") == std::string::npos);  // the same density: no warning
  }
  {  // another object size is refused, naming the values
    auto r = run_graph_on(stage_registry(), t, predict_graph(file), "size.xml", vars({{"spacing", "0.02"}, {"object_size", "0.2"}}), 2);
    INFO(r.res.error << r.log);
    CHECK_FALSE(r.res.ok);
    CHECK(r.res.error.find("node 'predict'") != std::string::npos);
    CHECK(r.res.error.find("the model was trained with object_size 0.3, these samples were made with 0.2") != std::string::npos);
    CHECK(r.res.error.find("blob_radius 0.225 vs 0.15") != std::string::npos);
    CHECK(r.res.error.find("spacing") == std::string::npos);
  }
  {  // another spacing and normal radius are refused, each value named once
    auto r = run_graph_on(stage_registry(), t, predict_graph(file), "spacing.xml",
                          vars({{"spacing", "0"}, {"object_size", "0.3"}, {"normal_radius", "0.05"}}), 2);
    INFO(r.res.error << r.log);
    CHECK_FALSE(r.res.ok);
    CHECK(r.res.error.find("the model was trained with spacing 0.02, these samples were made with keep; normal_radius 0.03 vs 0.05") !=
          std::string::npos);
    CHECK(r.res.error.find("object_size") == std::string::npos);
  }
  {  // a model without the record (an older file) only warns
    auto r = run_graph_on(stage_registry(), t, predict_graph(file), "samples.xml", vars({{"spacing", "0.02"}, {"object_size", "0.3"}}), 2);
    INFO(r.res.error << r.log);
    REQUIRE(r.res.ok);
    // Its samples, relabelled as made with object size 0.2, and candidates, through svm.predict directly.
    auto made = r.get<Samples>("test_features", "samples");
    auto c = r.get<Candidates>("test_candidates", "candidates");
    REQUIRE(made);
    REQUIRE(c);
    auto s = std::make_shared<Samples>(*made);
    s->provenance["object_size"] = "0.2";
    auto old = std::make_shared<Model>(*model);
    for (auto it = old->meta.begin(); it != old->meta.end();)
      it = it->first.rfind("pre.", 0) == 0 ? old->meta.erase(it) : std::next(it);
    DirectContext ctx;
    defaults(ctx, "svm.predict");
    ctx.in = {{"model", old}, {"samples", s}, {"candidates", c}};
    run_stage(ctx, "svm.predict");
    CHECK(ctx.out.count("probabilities") == 1);
    CHECK(ctx.warned("the model records no preprocessing"));
    // The same samples with the recorded model: refused.
    DirectContext strict;
    defaults(strict, "svm.predict");
    strict.in = {{"model", model}, {"samples", s}, {"candidates", c}};
    CHECK_THROWS_WITH(run_stage(strict, "svm.predict"), Catch::Contains("object_size 0.3, these samples were made with 0.2"));
  }
}
