// Plugin loading: listing, refusals with precise messages, library lifetime.
#include <dlfcn.h>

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
  CHECK(p.message.find("ABI version mismatch: plugin built for ctx3d ABI 999, this kernel has ABI 1") != std::string::npos);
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
