// Every kind of graph error, with its file and line, reported before anything runs.
#include <catch2/catch.hpp>

#include "helpers.hpp"

using namespace ctx3d;

TEST_CASE("a valid graph plans with defaults filled in", "[graph]") {
  TempDir t;
  auto f = t.file("g.xml", R"(<graph name="ok" seed="7">
  <var name="k" value="4"/>
  <node id="src" stage="test.source"><param name="count" value="${k}"/></node>
  <node id="sc" stage="test.scale"><input port="x" from="src.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="sc.y"/></node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  REQUIRE(p.ok);
  CHECK(p.plan.doc.seed == 7);
  CHECK(p.plan.doc.name == "ok");
  auto& sc = p.plan.nodes[p.plan.index_of("sc")];
  CHECK(sc.params.at("factor").text() == "2");  // default
  CHECK(sc.params.at("mode").text() == "plain");
  CHECK(p.plan.nodes[p.plan.index_of("src")].params.at("count").as<int>() == 4);
  REQUIRE(p.plan.order.size() == 3);
  CHECK(p.plan.nodes[p.plan.order[0]].decl.id == "src");
  CHECK(p.plan.nodes[p.plan.order[2]].decl.id == "sum");
}

TEST_CASE("malformed XML is reported with its line", "[graph]") {
  TempDir t;
  auto f = t.file("bad.xml", "<graph>\n  <node id=\"a\" stage=\"test.constant\">\n  </nod>\n</graph>\n");
  auto p = plan_file(f);
  CHECK_FALSE(p.ok);
  INFO(p.all());
  // tinyxml2 reports the line of the element left open.
  CHECK(p.has("bad.xml:2: error: malformed XML: XML_ERROR_MISMATCHED_ELEMENT (XMLElement name=node)", 2));
}

TEST_CASE("a missing graph file is an error", "[graph]") {
  auto p = plan_file("/nonexistent/graph.xml");
  CHECK_FALSE(p.ok);
  CHECK(p.has("cannot read graph file '/nonexistent/graph.xml'"));
}

TEST_CASE("every error of a graph is reported at once, each with its line", "[graph]") {
  TempDir t;
  auto f = t.file("many.xml", R"(<graph>
  <node id="a" stage="test.constant"/>
  <node id="b" stage="test.scale">
    <param name="facter" value="3"/>
    <input port="xx" from="a.out"/>
  </node>
  <node id="c" stage="test.scal"/>
  <node id="d" stage="test.scale">
    <param name="factor" value="abc"/>
    <param name="mode" value="negat"/>
    <input port="x" from="a.out"/>
  </node>
  <node id="e" stage="test.scale">
    <param name="factor" value="1000"/>
    <input port="x" from="zz.out"/>
  </node>
  <node id="a" stage="test.constant"/>
  <node id="f" stage="test.read"/>
  <node id="g" stage="test.scale">
    <input port="x" from="a.outt"/>
  </node>
  <nod id="h"/>
  <node id="i" stage="test.scale" colour="red">
    <input port="x" from="a.out"/>
    <param name="verbose" value="maybe"/>
    <param name="colours" value="red, grene"/>
  </node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  CHECK_FALSE(p.ok);
  CHECK(p.has("node 'b' (stage test.scale): unknown parameter 'facter' (did you mean 'factor'?)", 4));
  CHECK(p.has("node 'b' (stage test.scale): unknown input port 'xx'", 5));
  CHECK(p.has("node 'b' (stage test.scale): input 'x' (scalar) is not connected", 3));
  CHECK(p.has("node 'c': unknown stage 'test.scal' (did you mean 'test.scale'?)", 7));
  CHECK(p.has("parameter 'factor' (float) expects a float, got 'abc'", 9));
  CHECK(p.has("'negat' is not one of {plain, negate} (did you mean 'negate'?)", 10));
  CHECK(p.has("parameter 'factor' (float) value 1000 is outside [-100, 100]", 14));
  CHECK(p.has("node 'e' input 'x': no node 'zz'", 15));
  CHECK(p.has("duplicate node id 'a' (first defined at many.xml:2)", 17));
  CHECK(p.has("node 'f' (stage test.read): missing required parameter 'file'", 18));
  CHECK(p.has("node 'a' (stage test.constant) has no output port 'outt' (did you mean 'out'?)", 20));
  CHECK(p.has("unknown element <nod> (did you mean 'node'?)", 22));
  CHECK(p.has("unknown attribute 'colour' on <node>", 23));
  CHECK(p.has("parameter 'verbose' (bool) expects a bool (true/false), got 'maybe'", 25));
  CHECK(p.has("list element 'grene' is not one of {red, green, blue} (did you mean 'green'?)", 26));
  CHECK(p.errors() == 15);
}

TEST_CASE("a type mismatch names both ends and both types", "[graph]") {
  TempDir t;
  auto f = t.file("types.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="m" stage="test.metrics"><input port="x" from="k.out"/></node>
  <node id="s" stage="test.scale">
    <input port="x" from="m.m"/>
  </node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  CHECK_FALSE(p.ok);
  CHECK(p.has("type mismatch: 'm.m' (stage test.metrics, defined at types.xml:3) gives 'metrics', but input 's.x' "
              "(stage test.scale) takes 'scalar'", 5));
}

TEST_CASE("a cycle is reported with its nodes in order", "[graph]") {
  TempDir t;
  auto f = t.file("cycle.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="a" stage="test.scale"><input port="x" from="c.y"/></node>
  <node id="b" stage="test.scale"><input port="x" from="a.y"/></node>
  <node id="c" stage="test.scale"><input port="x" from="b.y"/></node>
  <node id="self" stage="test.scale"><input port="x" from="self.y"/></node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  CHECK_FALSE(p.ok);
  CHECK(p.has("cycle: a -> b -> c -> a", 3));
  CHECK(p.has("cycle: self -> self", 6));
  CHECK(p.plan.order.empty());
}

TEST_CASE("a missing include is reported at the include's line", "[graph]") {
  TempDir t;
  auto f = t.file("inc.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <include file="nothere.xml"/>
</graph>)");
  auto p = plan_file(f);
  CHECK_FALSE(p.ok);
  INFO(p.all());
  CHECK(p.has("inc.xml:3: error: included graph '", 3));
  CHECK(p.has("nothere.xml' does not exist"));
}

TEST_CASE("a missing include built from a variable lists the values its folder has, and the nearest", "[graph]") {
  TempDir t;
  t.file("parts/train_present.xml", "<graph>\n  <node id=\"k\" stage=\"test.constant\"/>\n</graph>\n");
  t.file("parts/train_removed.xml", "<graph>\n  <node id=\"k\" stage=\"test.constant\"/>\n</graph>\n");
  auto f = t.file("g.xml", R"(<graph>
  <var name="mode" value="present"/>
  <include file="parts/train_${mode}.xml"/>
</graph>)");
  auto ok = plan_file(f);
  INFO(ok.all());
  CHECK(ok.ok);
  Overrides ov;
  ov.vars["mode"] = "removd";  // a typo on the command line
  auto p = plan_file(f, ov);
  INFO(p.all());
  CHECK_FALSE(p.ok);
  CHECK(p.has("g.xml:3: error: included graph '", 3));
  CHECK(p.has("train_removd.xml' does not exist: variable 'mode' is 'removd', and its folder has present, removed (did you mean 'removed'?)"));
  // A fixed name: the nearest file; a folder that is not there says so.
  auto h = t.file("h.xml", R"(<graph>
  <include file="parts/train_presnt.xml"/>
  <include file="nofolder/x.xml" prefix="c_"/>
</graph>)");
  auto q = plan_file(h);
  INFO(q.all());
  CHECK(q.has("train_presnt.xml' does not exist (did you mean 'train_present.xml'?)", 2));
  CHECK(q.has("x.xml' does not exist (folder '", 3));
  // A part included twice with the same missing include says it once.
  t.file("parts/twice.xml", "<graph>\n  <include file=\"gone.xml\"/>\n</graph>\n");
  auto two = t.file("two.xml", R"(<graph>
  <include file="parts/twice.xml" prefix="a_"/>
  <include file="parts/twice.xml" prefix="b_"/>
</graph>)");
  auto d = plan_file(two);
  INFO(d.all());
  std::size_t said = 0;
  for (auto& m : d.diags) said += m.message.find("gone.xml' does not exist") != std::string::npos;
  CHECK(said == 1);
}

TEST_CASE("a recursive include is reported with its chain", "[graph]") {
  TempDir t;
  t.file("a.xml", "<graph>\n  <include file=\"b.xml\"/>\n</graph>\n");
  t.file("b.xml", "<graph>\n  <node id=\"k\" stage=\"test.constant\"/>\n  <include file=\"a.xml\"/>\n</graph>\n");
  auto p = plan_file(t / "a.xml");
  CHECK_FALSE(p.ok);
  INFO(p.all());
  CHECK(p.has("b.xml:3: error: recursive include: a.xml -> b.xml -> a.xml", 3));
}

TEST_CASE("includes share sub-graphs, prefixes keep ids apart, variables pass down", "[graph]") {
  TempDir t;
  t.file("pre.xml", R"(<graph>
  <var name="factor" value="2"/>
  <node id="src" stage="test.source"/>
  <node id="sc" stage="test.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="src.out"/>
  </node>
  <output name="y" from="sc.y"/>
</graph>)");
  auto f = t.file("main.xml", R"(<graph>
  <include file="pre.xml" prefix="train_"><var name="factor" value="3"/></include>
  <include file="pre.xml" prefix="test_"/>
  <node id="sum" stage="test.sum"><input port="x" from="train_sc.y test_sc.y"/></node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  REQUIRE(p.ok);
  CHECK(p.plan.nodes[p.plan.index_of("train_sc")].params.at("factor").text() == "3");
  CHECK(p.plan.nodes[p.plan.index_of("test_sc")].params.at("factor").text() == "2");
  CHECK(p.plan.nodes[p.plan.index_of("sum")].inputs.at("x").size() == 2);
}

TEST_CASE("variables: undefined names and --set overrides", "[graph]") {
  TempDir t;
  auto f = t.file("vars.xml", R"(<graph>
  <var name="factor" value="2"/>
  <node id="k" stage="test.constant"><param name="value" value="${vaule}"/></node>
  <node id="s" stage="test.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="k.out"/>
  </node>
</graph>)");
  auto p = plan_file(f);
  CHECK_FALSE(p.ok);
  INFO(p.all());
  CHECK(p.has("undefined variable '${vaule}'", 3));

  auto g = t.file("vars2.xml", R"(<graph>
  <var name="factor" value="2"/>
  <node id="k" stage="test.constant"/>
  <node id="s" stage="test.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="k.out"/>
  </node>
</graph>)");
  Overrides ov;
  ov.vars["factor"] = "5";
  ov.params.emplace_back("k.value", "9");
  auto q = plan_file(g, ov);
  INFO(q.all());
  REQUIRE(q.ok);
  CHECK(q.plan.nodes[q.plan.index_of("s")].params.at("factor").text() == "5");
  CHECK(q.plan.nodes[q.plan.index_of("k")].params.at("value").text() == "9");

  Overrides bad;
  bad.vars["facter"] = "5";
  bad.params.emplace_back("s.facto", "1");
  bad.params.emplace_back("q.value", "1");
  auto r = plan_file(g, bad);
  INFO(r.all());
  CHECK_FALSE(r.ok);
  CHECK(r.has("--set facter: the graph declares no variable 'facter' (did you mean 'factor'?)"));
  CHECK(r.has("--set s.facto: stage test.scale has no parameter 'facto' (did you mean 'factor'?)"));
  CHECK(r.has("--set q.value: no node 'q'"));
}

TEST_CASE("a non-gather input connected twice is an error", "[graph]") {
  TempDir t;
  auto f = t.file("twice.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="s" stage="test.scale"><input port="x" from="k.out k.out"/></node>
</graph>)");
  auto p = plan_file(f);
  CHECK_FALSE(p.ok);
  CHECK(p.has("input 'x' is connected more than once", 3));
}

TEST_CASE("sweep axes are checked against the stages", "[graph]") {
  TempDir t;
  auto f = t.file("sweep.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="s" stage="test.scale"><input port="x" from="k.out"/></node>
  <sweep>
    <axis param="s.factor" values="1, 2, 3"/>
    <axis param="s.mode" values="plain,negate"/>
    <axis param="s.factr" values="1"/>
    <axis param="s.factor" values="1000"/>
  </sweep>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  CHECK_FALSE(p.ok);
  CHECK(p.has("sweep: stage test.scale has no parameter 'factr' (did you mean 'factor'?)", 7));
  CHECK(p.has("sweep: s.factor: value 1000 is outside [-100, 100]", 8));
  auto variants = sweep_variants(p.plan.doc);
  CHECK(variants.size() == 3 * 2 * 1 * 1);
  CHECK(variants[0].name == "v1");
}

TEST_CASE("run=\"if-used\": a node nothing reads is left out of the plan, to a fixpoint", "[graph]") {
  TempDir t;
  auto f = t.file("lazy.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="2"/></node>
  <node id="extra" stage="test.scale" run="if-used"><input port="x" from="src.out"/></node>
  <node id="extra2" stage="test.scale" run="if-used"><input port="x" from="extra.y"/></node>
  <node id="used" stage="test.scale" run="if-used"><input port="x" from="src.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="used.y"/></node>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  REQUIRE(p.ok);
  // extra2 reads extra, but nothing reads extra2: both go; used is read by sum: it stays.
  CHECK(p.plan.index_of("extra") == std::string::npos);
  CHECK(p.plan.index_of("extra2") == std::string::npos);
  CHECK(p.plan.index_of("used") != std::string::npos);
  CHECK(p.plan.unused == std::vector<std::string>{"extra", "extra2"});
  // --set on a left-out node is a warning, not an error (the node exists, it just does not run).
  Overrides ov;
  ov.params.push_back({"extra.factor", "3"});
  auto q = plan_file(f, ov);
  INFO(q.all());
  CHECK(q.ok);
  CHECK(q.has("node 'extra' is run=\"if-used\" and nothing reads it, so it does not run"));
  // A misspelt value is an error with its line and a suggestion.
  auto g = t.file("bad.xml", R"(<graph>
  <node id="src" stage="test.source" run="if_used"/>
</graph>)");
  auto b = plan_file(g);
  CHECK_FALSE(b.ok);
  CHECK(b.has("bad.xml:2: error: <node> run must be 'always' (the default) or 'if-used', got 'if_used' (did you mean 'if-used'?)"));
}

TEST_CASE("a variable passed to an include must be declared there (issue #18's misspelt <var>)", "[graph]") {
  TempDir t;
  t.file("part.xml", R"(<graph>
  <var name="source" value="a" doc="which scenes"/>
  <var name="factor" value="2"/>
  <include file="inner.xml"/>
  <node id="k" stage="test.constant"/>
</graph>)");
  t.file("inner.xml", R"(<graph>
  <var name="depth" value="1"/>
  <node id="j" stage="test.constant"/>
</graph>)");
  SECTION("a typo is an error at its line, with the nearest declared name") {
    auto f = t.file("top.xml", R"(<graph>
  <include file="part.xml" prefix="p.">
    <var name="sourse" value="b"/>
  </include>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("top.xml:3: error: <include file=\"part.xml\"> passes 'sourse', which part.xml does not declare (did you mean 'source'?)", 3));
  }
  SECTION("declared in the part: accepted; declared only in a file the part includes: an error (the part must pass it on)") {
    auto f = t.file("top.xml", R"(<graph>
  <include file="part.xml" prefix="p.">
    <var name="source" value="b"/>
    <var name="depth" value="3"/>
  </include>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("passes 'depth', which part.xml does not declare", 4));
    CHECK(p.errors() == 1);
  }
  SECTION("a missing include is reported once, not once per variable") {
    auto f = t.file("top.xml", R"(<graph>
  <include file="nothere.xml">
    <var name="source" value="b"/>
  </include>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("nothere.xml' does not exist"));
    CHECK_FALSE(p.has("passes"));
  }
}

// Issue #18: a file sees only what it declares. Variables come in through <var>/pass=,
// wires through declared <input>s, and an includer reads only a part's <output>s.
TEST_CASE("includes are lexically scoped: declared variables, inputs and outputs", "[graph]") {
  TempDir t;
  t.file("part.xml", R"(<graph>
  <input name="x" type="scalar" doc="what to scale"/>
  <var name="factor" value="2"/>
  <node id="sc" stage="test.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="${x}"/>
  </node>
  <node id="hidden" stage="test.scale"><input port="x" from="sc.y"/></node>
  <output name="y" from="sc.y" doc="x times factor"/>
</graph>)");
  auto sc_factor = [](const Planned& p, const std::string& id) {
    return p.plan.nodes[p.plan.index_of(id)].params.at("factor").text();
  };
  SECTION("an input connects the includer's node; pass= passes a same-named variable; outputs are readable") {
    auto f = t.file("top.xml", R"(<graph>
  <var name="factor" value="7"/>
  <node id="k" stage="test.constant"/>
  <include file="part.xml" prefix="a_" pass="factor"><input name="x" from="k.out"/></include>
  <include file="part.xml" prefix="b_"><input name="x" from="a_sc.y"/></include>
  <node id="sum" stage="test.sum"><input port="x" from="a_sc.y b_sc.y"/></node>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    REQUIRE(p.ok);
    CHECK(sc_factor(p, "a_sc") == "7");
    CHECK(sc_factor(p, "b_sc") == "2");  // not passed: the part's own default, not the includer's 7
    auto& in = p.plan.nodes[p.plan.index_of("b_sc")].inputs.at("x");
    REQUIRE(in.size() == 1);
    CHECK(p.plan.nodes[in[0].node].decl.id == "a_sc");
    SECTION("--set NAME sets every declaration; --set PREFIX.NAME one include instance") {
      Overrides ov;
      ov.vars["factor"] = "5";
      ov.params.emplace_back("b_.factor", "9");
      auto q = plan_file(f, ov);
      INFO(q.all());
      REQUIRE(q.ok);
      CHECK(sc_factor(q, "a_sc") == "5");
      CHECK(sc_factor(q, "b_sc") == "9");
      Overrides bad;
      bad.params.emplace_back("b_.facter", "9");
      auto r = plan_file(f, bad);
      CHECK(r.has("--set b_.facter: the include instance 'b_' declares no variable 'facter' (did you mean 'factor'?)"));
    }
  }
  SECTION("the includer's variables and nodes are out of a part's sight") {
    t.file("leaky.xml", R"(<graph>
  <node id="s" stage="test.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="k.out"/>
  </node>
</graph>)");
    auto f = t.file("top.xml", R"(<graph>
  <var name="factor" value="7"/>
  <node id="k" stage="test.constant"/>
  <include file="leaky.xml" prefix="p_"/>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("leaky.xml:3: error: undefined variable '${factor}'"));
    CHECK(p.has("leaky.xml:4: error: node 'k' (defined at top.xml:3) is out of this file's scope"));
  }
  SECTION("only declared outputs are readable; inputs are connected, typed and whole") {
    auto f = t.file("top.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="m" stage="test.metrics"><input port="x" from="k.out"/></node>
  <include file="part.xml" prefix="a_"><input name="x" from="k.out"/></include>
  <node id="r" stage="test.scale"><input port="x" from="a_hidden.y"/></node>
  <include file="part.xml" prefix="b_"><input name="x" from="m.m"/></include>
  <include file="part.xml" prefix="c_"/>
  <include file="part.xml" prefix="d_"><var name="x" value="k.out"/></include>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("node 'a_hidden' (defined at part.xml:8) is out of this file's scope", 5));
    CHECK(p.has("type mismatch: 'm.m' (stage test.metrics, defined at top.xml:3) gives 'metrics', but input 'x' of part.xml takes 'scalar'", 6));
    CHECK(p.has("the include of part.xml does not connect its input 'x' (scalar)", 7));
    CHECK(p.has("'x' is an <input> of part.xml (a wire): connect it with <input name=\"x\" from=\"node.port\"/>, not <var>", 8));
  }
  SECTION("an optional input left unconnected and passed on to a part that needs it is an error, not a missing wire") {
    t.file("middle.xml", R"(<graph>
  <input name="x" type="scalar" optional="true"/>
  <include file="part.xml" prefix="in_" pass="x"/>
</graph>)");
    auto f = t.file("top.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <include file="middle.xml" prefix="a_"><input name="x" from="k.out"/></include>
  <include file="middle.xml" prefix="b_"/>
</graph>)");
    auto p = plan_file(f);
    INFO(p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("middle.xml:3: error: 'x' is passed to part.xml, which needs it (scalar), but it is an optional input of this file that its includer left unconnected"));
    CHECK(p.has("node 'b_in_sc' (stage test.scale): input 'x' (scalar) is not connected"));  // and the node it leaves unwired
    CHECK(p.errors() == 2);  // the connected include a_ is fine
  }
  SECTION("an input is a wire: it cannot be used as a value") {
    t.file("misuse.xml", R"(<graph>
  <input name="x" type="scalar"/>
  <node id="k" stage="test.constant"><param name="value" value="${x}"/></node>
</graph>)");
    auto f = t.file("top.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <include file="misuse.xml" prefix="p_"><input name="x" from="k.out"/></include>
</graph>)");
    auto p = plan_file(f);
    CHECK(p.has("misuse.xml:3: error: '${x}' is an <input> (a wire): use it as a whole from=\"${x}\""));
  }
}

TEST_CASE("include prefixes hold only characters of node ids", "[graph]") {
  TempDir t;
  t.file("part.xml", "<graph>\n  <node id=\"k\" stage=\"test.constant\"/>\n</graph>\n");
  for (std::string bad : {"tr ain.", ".train.", "a..b.", "x/y.", "p$"}) {
    auto f = t.file("top.xml", "<graph>\n  <include file=\"part.xml\" prefix=\"" + bad + "\"/>\n</graph>\n");
    auto p = plan_file(f);
    INFO(bad << ": " << p.all());
    CHECK_FALSE(p.ok);
    CHECK(p.has("top.xml:2: error: include prefix '" + bad + "' may hold only", 2));
  }
  for (std::string good : {"", "train.", "a.b_2.", "held-out.", "removed_"}) {
    auto f = t.file("top.xml", "<graph>\n  <include file=\"part.xml\" prefix=\"" + good + "\"/>\n</graph>\n");
    auto p = plan_file(f);
    INFO(good << ": " << p.all());
    CHECK(p.ok);
  }
}
