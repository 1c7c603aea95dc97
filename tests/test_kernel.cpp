// Plugin loading: listing, refusals with precise messages, library lifetime.
#include <dlfcn.h>

#include <filesystem>

#include <catch2/catch.hpp>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
std::string problem_text(const Registry& reg) {
  std::string s;
  for (auto& p : reg.problems()) s += p.file + ": " + p.message + "\n";
  return s;
}
std::string lib(const std::string& dir, const std::string& name) { return test_plugin(dir) + "/ctx3d_test_" + name + ".so"; }
}  // namespace

TEST_CASE("plugins load and list their stages with specs", "[plugins]") {
  Registry reg;
  reg.load_path(test_plugin("testing"));
  INFO(problem_text(reg));
  REQUIRE(reg.problems().empty());
  REQUIRE(reg.plugins().size() == 1);
  CHECK(reg.plugins()[0]->name == "testing");
  CHECK(reg.plugins()[0]->version == "0.1");
  CHECK(reg.plugins()[0]->fingerprint == kernel_fingerprint());
  CHECK(reg.plugins()[0]->file_sha1.size() == 40);
  auto names = reg.stage_names();
  for (auto n : {"test.source", "test.scale", "test.sum", "test.slow", "test.fail", "test.random", "test.read"})
    CHECK(std::find(names.begin(), names.end(), n) != names.end());
  const StageInfo* s = reg.find("test.scale");
  REQUIRE(s);
  CHECK(s->spec.inputs.size() == 2);
  CHECK(s->spec.inputs[1].optional);
  CHECK(s->spec.params[0].name == "factor");
  CHECK(s->spec.params[0].type == ParamType::Float);
  CHECK(*s->spec.params[0].max == 100);
  CHECK(reg.find("test.sum")->spec.inputs[0].gather);
  CHECK(reg.find("test.source")->spec.outputs[0].many);
}

TEST_CASE("the default plugin folder holds the example plugin", "[plugins]") {
  Registry reg;
  reg.load_path(default_plugin_dir());
  INFO(problem_text(reg));
  CHECK(reg.problems().empty());
  CHECK(reg.find("example.scale"));
}

TEST_CASE("a plugin with another ABI version is refused", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(lib("bad_abi", "bad_abi")));
  REQUIRE(reg.problems().size() == 1);
  auto& p = reg.problems()[0];
  CHECK(p.file.find("ctx3d_test_bad_abi.so") != std::string::npos);
  CHECK(p.message.find("ABI version mismatch: plugin built for ctx3d ABI 999, this kernel has ABI " + std::to_string(CTX3D_ABI_VERSION)) != std::string::npos);
  CHECK_FALSE(reg.find("bad.abi"));
}

TEST_CASE("a plugin with an unresolved symbol is refused at load", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(lib("bad_unresolved", "bad_unresolved")));
  REQUIRE(reg.problems().size() == 1);
  INFO(reg.problems()[0].message);
  CHECK(reg.problems()[0].message.find("ctx3d_symbol_that_does_not_exist") != std::string::npos);
  CHECK(reg.problems()[0].file.find("ctx3d_test_bad_unresolved.so") != std::string::npos);
}

TEST_CASE("a library without a manifest is refused", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(test_plugin("bad_nomanifest") + "/ctx3d_test_bad_nomanifest.so"));
  REQUIRE(reg.problems().size() == 1);
  CHECK(reg.problems()[0].message.find("not a ctx3d plugin: it exports no 'ctx3d_plugin_manifest'") != std::string::npos);
}

TEST_CASE("a build-fingerprint mismatch names the differing field", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(lib("bad_fingerprint", "bad_fingerprint")));
  REQUIRE(reg.problems().size() == 1);
  INFO(reg.problems()[0].message);
  CHECK(reg.problems()[0].message.find("eigen_align: kernel 16, plugin 32") != std::string::npos);
}

TEST_CASE("two libraries claiming one stage name: the second is refused", "[plugins]") {
  Registry reg;
  REQUIRE(reg.load_file(lib("testing", "testing")));
  CHECK_FALSE(reg.load_file(lib("bad_duplicate", "bad_duplicate")));
  REQUIRE(reg.problems().size() == 1);
  CHECK(reg.problems()[0].message.find("stage 'test.scale' is already provided by") != std::string::npos);
  CHECK(reg.problems()[0].message.find("ctx3d_test_testing.so") != std::string::npos);
  CHECK(reg.find("test.scale")->plugin->name == "testing");
}

TEST_CASE("a plugin whose stage spec is wrong is refused at load, every problem named", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(lib("bad_spec", "bad_spec")));
  REQUIRE(reg.problems().size() == 1);
  auto& m = reg.problems()[0].message;
  INFO(m);
  CHECK(m.find("invalid stage spec (the library was not loaded): stage 'bad.spec': ") == 0);
  CHECK(m.find("input 'x': unknown port type 'scalr' (did you mean 'scalar'?)") != std::string::npos);
  CHECK(m.find("output 'y': a port of that name is declared twice") != std::string::npos);
  CHECK(m.find("parameter 'radius': its default '5' is invalid") != std::string::npos);
  CHECK(m.find("parameter 'mode': its default 'fast' is invalid") != std::string::npos);
  CHECK(m.find("stage 'bad.unstored': output 'scenes': a stage that is not stored cannot emit many scenes") != std::string::npos);
  CHECK(m.find("output 'rows': a stage that is not stored cannot pass chunks") != std::string::npos);
  CHECK_FALSE(reg.find("bad.spec"));
}

TEST_CASE("a missing plugin path is reported", "[plugins]") {
  Registry reg;
  reg.load_path("/nonexistent/ctx3d/plugins");
  REQUIRE(reg.problems().size() == 1);
  CHECK(reg.problems()[0].message == "plugin path does not exist");
}

TEST_CASE("a library stays loaded while an object from it lives", "[plugins]") {
  std::string file = lib("testing", "testing");
  auto loaded = [&] {
    void* h = dlopen(file.c_str(), RTLD_NOW | RTLD_NOLOAD);
    if (h) dlclose(h);
    return h != nullptr;
  };
  std::shared_ptr<Stage> stage;
  {
    Registry reg;
    REQUIRE(reg.load_file(file));
    stage = Registry::create(*reg.find("test.scale"));
  }
  // The registry is gone; the stage object still holds its library.
  CHECK(loaded());
  stage.reset();
}

TEST_CASE("artifacts round-trip through save and load", "[types]") {
  auto s = std::make_shared<Scene>();
  s->id = "kitchen1";
  s->room_type = "kitchen";
  s->classes[7] = "table";
  s->cloud->resize(3);
  (*s->cloud)[1].x = 1.5f;
  (*s->cloud)[2].label = 7;
  std::stringstream ss;
  s->save(ss);
  auto back = data_cast<Scene>(load_data("scene", ss));
  REQUIRE(back);
  CHECK(back->id == "kitchen1");
  CHECK(back->room_type == "kitchen");
  CHECK(back->classes.at(7) == "table");
  CHECK(back->cloud->size() == 3);
  CHECK((*back->cloud)[1].x == 1.5f);
  CHECK((*back->cloud)[2].label == 7);

  auto m = std::make_shared<Samples>();
  m->dim = 2;
  m->x = {1, 2, 3, 4};
  m->y = {1, -1};
  m->scene = {0, 0};
  m->qpoint = {3, 4};
  m->candidate = {5, 6};
  m->blocks = {{"height", 0, 1}, {"orientation", 1, 1}};
  m->scene_ids = {"a"};
  std::stringstream s2;
  m->save(s2);
  auto mb = data_cast<Samples>(load_data("samples", s2));
  REQUIRE(mb);
  CHECK(mb->rows() == 2);
  CHECK(mb->x == m->x);
  CHECK(mb->blocks[1].name == "orientation");
  // A truncated value is refused with a message, never misread.
  std::string bytes = s2.str();
  std::stringstream cut(bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_WITH(load_data("samples", cut), Catch::Contains("truncated"));
  // A value of one type is not read as another.
  std::stringstream s3(bytes);
  CHECK_THROWS_WITH(load_data("scene", s3), Catch::Contains("expected saved 'scene', found 'samples'"));
}

TEST_CASE("did-you-mean suggests near names only", "[util]") {
  CHECK(nearest_name("facter", {"factor", "mode"}) == "factor");
  CHECK(nearest_name("normals", {"features.normals", "reader"}) == "features.normals");
  CHECK(nearest_name("zzzzzz", {"factor", "mode"}).empty());
}

// ---- sweep selection: every mistake found before anything runs, with file and line ----------
namespace {
// Lines: 1 <graph>, 2 src, 3 fit, 4 train, 5 val, 6 test, 7 <sweep>, 8 axis, 9 select.
std::string selecting(const std::string& objective, const std::string& select_from, const std::string& test_input,
                      const std::string& goal = "max", const std::string& extra = "") {
  return R"(<graph>
  <node id="src" stage="test.source"/>
  <node id="fit" stage="test.scale"><input port="x" from="src.out"/></node>
  <node id="train" stage="test.sum"><input port="x" from="fit.y"/></node>
  <node id="val" stage="test.closeness"><input port="x" from="train.sum"/></node>
  <node id="test" stage="test.scale">)" + test_input + R"(</node>
  <sweep objective=")" + objective + R"(" goal=")" + goal + R"(">
    <axis param="fit.factor" values="1,2"/>
    <select name="model" from=")" + select_from + R"("/>)" + extra + R"(
  </sweep>
</graph>)";
}
const std::string kTestInput = R"(<input port="x" from="sweep.model"/>)";
}  // namespace

TEST_CASE("a selecting sweep validates, and the selection feeds nodes that are not cloned", "[graph][sweep]") {
  TempDir t;
  auto p = plan_file(t.file("ok.xml", selecting("val.closeness", "train.sum", kTestInput)));
  INFO(p.all());
  REQUIRE(p.ok);
  auto sel = p.plan.index_of("sweep");
  REQUIRE(sel != std::string::npos);
  CHECK(is_sweep_select(p.plan.nodes[sel]));
  CHECK(p.plan.nodes[sel].stage->spec.outputs.at(0).type == "scalar");  // typed like train.sum
  auto variants = expand_sweep(p.plan);
  REQUIRE(variants.size() == 2);
  // src, sweep and test once; fit, train and val per variant.
  CHECK(p.plan.nodes.size() == 3 + 2 * 3);
  CHECK(p.plan.index_of("test") != std::string::npos);
  CHECK(p.plan.index_of("test@v1") == std::string::npos);
  auto& s = p.plan.nodes[p.plan.index_of("sweep")];
  REQUIRE(s.inputs.at("model").size() == 2);
  CHECK(p.plan.nodes[s.inputs.at("model")[1].node].decl.id == "train@v2");
  CHECK(p.plan.nodes[s.inputs.at("objective")[0].node].decl.id == "val@v1");
  CHECK(s.params.at("variants").text() == "v1,v2");
  // The selection comes after every variant and before the test side.
  auto pos = [&](const std::string& id) {
    return std::find(p.plan.order.begin(), p.plan.order.end(), p.plan.index_of(id)) - p.plan.order.begin();
  };
  CHECK(pos("val@v2") < pos("sweep"));
  CHECK(pos("sweep") < pos("test"));
  CHECK(to_dot(p.plan).find("\"sweep\" -> \"test\"") != std::string::npos);
}

TEST_CASE("sweep objective and selection errors name the line and suggest", "[graph][sweep]") {
  TempDir t;
  auto check = [&](const std::string& name, const std::string& text, const std::string& needle, int line) {
    auto p = plan_file(t.file(name, text));
    INFO(name << ":\n" << p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has(needle, line));
  };
  check("obj_node.xml", selecting("vall.closeness", "train.sum", kTestInput),
        "sweep objective 'vall.closeness': no node 'vall' (did you mean 'val'?)", 7);
  check("obj_form.xml", selecting("val", "train.sum", kTestInput),
        "sweep objective must be 'node.metric' (a metric the node reports), got 'val'", 7);
  check("obj_shared.xml", selecting("src.count", "train.sum", kTestInput),
        "sweep objective 'src.count': node 'src' is not reached by any swept parameter", 7);
  check("goal.xml", selecting("val.closeness", "train.sum", kTestInput, "mx"),
        "sweep goal must be 'max' or 'min', got 'mx' (did you mean 'max'?)", 7);
  check("sel_node.xml", selecting("val.closeness", "trian.sum", kTestInput),
        "sweep select 'model': no node 'trian' (did you mean 'train'?)", 9);
  check("sel_port.xml", selecting("val.closeness", "train.summ", kTestInput),
        "sweep select 'model': node 'train' (stage test.sum) has no output port 'summ' (did you mean 'sum'?)", 9);
  check("sel_shared.xml", selecting("val.closeness", "src.out", kTestInput),
        "sweep select 'model': node 'src' is not reached by any swept parameter", 9);
  check("sel_twice.xml", selecting("val.closeness", "train.sum", kTestInput, "max", R"(<select name="model" from="val.y"/>)"),
        "sweep select 'model' is defined twice (also at sel_twice.xml:9)", 9);
  check("no_obj.xml", selecting("", "train.sum", kTestInput),
        "<sweep> selects outputs but has no objective to choose by", 7);
  check("use_port.xml", selecting("val.closeness", "train.sum", R"(<input port="x" from="sweep.modl"/>)"),
        "node 'sweep' (stage sweep.select) has no output port 'modl' (did you mean 'model'?)", 6);
  check("use_variant.xml", selecting("val.closeness", "train.sum", kTestInput + R"(<input port="b" from="train.sum"/>)"),
        "node 'test' takes the sweep's selected output (input 'x') but also depends on the variants (input 'b' from 'train')",
        6);
  check("unknown_child.xml", selecting("val.closeness", "train.sum", kTestInput, "max", R"(<selcet name="m" from="train.sum"/>)"),
        "unknown element <selcet> in <sweep> (<axis> or <select>) (did you mean 'select'?)", 9);
  auto reserved = selecting("val.closeness", "train.sum", kTestInput);
  reserved.replace(reserved.find("<node id=\"test\""), 0, "<node id=\"sweep\" stage=\"test.constant\"/>\n  ");
  check("reserved.xml", reserved, "node id 'sweep' is reserved", 6);
  auto two = selecting("val.closeness", "train.sum", kTestInput);
  two.replace(two.find("</graph>"), 0, "  <sweep><axis param=\"fit.mode\" values=\"plain\"/></sweep>\n");
  check("two.xml", two, "a graph has at most one <sweep> (the first is at two.xml:7)", 11);
  // A cycle through the selection (the objective takes the selected model) is a cycle.
  auto cyc = selecting("val.closeness", "train.sum", kTestInput);
  cyc.replace(cyc.find("from=\"train.sum\"/></node>"), 16, "from=\"sweep.model\"");
  auto p = plan_file(t.file("cycle.xml", cyc));
  INFO(p.all());
  CHECK_FALSE(p.ok);
}

// Issue #18: the port types are open. A plugin defines "test_pair" in its manifest; graphs
// check against it, and the cache reads it back with that library's loader.
TEST_CASE("a plugin defines its own port type: planned, run and read back from the cache", "[plugins][cache]") {
  Registry reg;
  reg.load_path(test_plugin("testing"));
  reg.load_path(test_plugin("typed"));
  INFO(problem_text(reg));
  REQUIRE(reg.problems().empty());
  CHECK(is_known_type("test_pair"));
  TempDir t;
  auto f = t.file("pair.xml", R"(<graph>
  <node id="k" stage="test.constant"><param name="value" value="3"/></node>
  <node id="make" stage="test.make_pair"><input port="x" from="k.out"/></node>
  <node id="sum" stage="test.pair_sum"><input port="pair" from="make.pair"/></node>
  <node id="wrong" stage="test.scale"><input port="x" from="make.pair"/></node>
</graph>)");
  auto bad = plan_file(f, {}, reg);
  CHECK(bad.has("type mismatch: 'make.pair' (stage test.make_pair, defined at pair.xml:3) gives 'test_pair', but input 'wrong.x' (stage test.scale) takes 'scalar'"));
  auto g = t.file("pair_ok.xml", R"(<graph>
  <node id="k" stage="test.constant"><param name="value" value="3"/></node>
  <node id="make" stage="test.make_pair"><input port="x" from="k.out"/></node>
  <node id="sum" stage="test.pair_sum"><param name="scale" value="${scale}"/><input port="pair" from="make.pair"/></node>
  <var name="scale" value="1"/>
</graph>)");
  auto run_with = [&](const std::string& scale, const std::string& out) {
    Overrides ov;
    ov.vars["scale"] = scale;
    auto p = plan_file(g, ov, reg);
    INFO(p.all());
    REQUIRE(p.ok);
    RunOptions opt;
    opt.out_dir = t / out;
    opt.cache_dir = t / "cache";
    opt.progress = 0;
    std::ostringstream log;
    opt.log = &log;
    auto res = run_plan(p.plan, opt);
    INFO(res.error << log.str());
    REQUIRE(res.ok);
    return std::make_pair(res, read_json(res.out_dir + "/manifest.json"));
  };
  auto [first, m1] = run_with("1", "a");
  CHECK(node_of(m1, "sum")["metrics"]["_"]["sum"] == Approx(9));
  // Another scale: make is a cache hit whose value sum needs, so it is loaded back
  // through the plugin's loader.
  auto [second, m2] = run_with("2", "b");
  CHECK(std::find(second.reused.begin(), second.reused.end(), "make") != second.reused.end());
  CHECK(node_of(m2, "make")["cache_loaded"] == true);
  CHECK(node_of(m2, "sum")["metrics"]["_"]["sum"] == Approx(18));
}

TEST_CASE("the kernel defines no port type: libctx3d_types registers its ten when a plugin linking it loads", "[plugins][types]") {
  // The kernel library holds no scene code (its dependencies do not either); the types
  // library does.
  const std::string kernel = std::string(CTX3D_BINARY_DIR) + "/libctx3d_kernel.so";
  const std::string types = std::filesystem::weakly_canonical(std::string(CTX3D_BINARY_DIR) + "/libctx3d_types.so").string();
  void* k = dlopen(kernel.c_str(), RTLD_NOW | RTLD_NOLOAD);
  REQUIRE(k);
  CHECK(dlsym(k, "_ZN5ctx3d5Scene4loadERSi") == nullptr);  // ctx3d::Scene::load(std::istream&)
  CHECK(dlsym(k, kTypesManifestSymbol) == nullptr);
  dlclose(k);
  Registry reg;
  REQUIRE(reg.load_file(lib("testing", "testing")));
  CHECK(reg.problems().empty());
  auto libs = type_libraries();
  auto it = std::find_if(libs.begin(), libs.end(), [&](auto& l) { return l->file == types; });
  REQUIRE(it != libs.end());
  CHECK((*it)->name == "types");
  CHECK((*it)->fingerprint == kernel_fingerprint());
  for (const char* t : {"scene", "normals", "candidates", "samples", "model", "probabilities", "table", "metrics", "scalar", "keypoints"}) {
    INFO(t);
    CHECK(is_known_type(t));
  }
  CHECK_FALSE(is_known_type("scenes"));
  // The cache reads a value back with the library's loader.
  Scalar v;
  v.value = 2.5;
  std::stringstream bytes;
  v.save(bytes);
  auto back = data_cast<Scalar>(load_data("scalar", bytes));
  REQUIRE(back);
  CHECK(back->value == 2.5);
}

TEST_CASE("a plugin defining a port type a types library already has is refused", "[plugins]") {
  Registry reg;
  CHECK_FALSE(reg.load_file(lib("bad_type", "bad_type")));
  REQUIRE(reg.problems().size() == 1);
  const std::string types = std::filesystem::weakly_canonical(std::string(CTX3D_BINARY_DIR) + "/libctx3d_types.so").string();
  CHECK(reg.problems()[0].message == "port type 'scalar' is already defined by " + types + "; this library was not loaded");
  CHECK_FALSE(reg.find("bad.type_user"));
}
