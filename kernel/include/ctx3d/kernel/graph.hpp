// ctx3d kernel — graph files: parsing, variables, includes, validation, planning.
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "ctx3d/kernel/registry.hpp"

namespace ctx3d {

struct SrcLoc {
  std::string file;
  int line = 0;
};

struct CTX3D_API Diagnostic {
  SrcLoc loc;
  std::string message;
  bool warning = false;
  std::string str() const;  // "file:line: error: message"
};

struct ParamSetting {
  std::string name, value;
  SrcLoc loc;
};

struct InputWire {
  std::string port;
  std::string from_node, from_port;
  SrcLoc loc;
};

struct NodeDecl {
  std::string id, stage;
  SrcLoc loc;
  bool if_used = false;  // run="if-used": left out of the plan when no node reads its outputs
  std::vector<ParamSetting> params;
  std::vector<InputWire> inputs;
};

// A sweep axis: one node parameter and the values it takes (the variants are the product).
struct SweepAxis {
  std::string node, param;
  std::vector<std::string> values;
  SrcLoc loc;
};

// <select name="model" from="train.model"/> in a <sweep>: after the variants have run, the
// output of the variant best by the objective is offered, once, as "sweep.model" to nodes
// that are not cloned per variant (a test set seen only by the chosen variant).
struct SweepSelect {
  std::string name;        // the output of the built-in node "sweep"
  std::string node, port;  // the variants' output it takes
  SrcLoc loc;
};

// The built-in node that holds a sweep's selected outputs.
inline constexpr const char* kSweepNode = "sweep";
inline constexpr const char* kSweepSelectStage = "sweep.select";

struct GraphDoc {
  std::string file;  // the top-level graph file
  std::string name;
  uint64_t seed = 0;
  std::map<std::string, std::string> vars;         // after --set overrides
  std::vector<NodeDecl> nodes;
  std::vector<SweepAxis> sweep;
  std::string sweep_objective;   // "node.metric" to rank variants by (e.g. evaluate.model.E(5%))
  bool sweep_maximize = true;
  std::string sweep_goal;        // as written ("" when absent); checked by build_plan
  std::vector<SweepSelect> sweep_select;
  SrcLoc sweep_loc;              // the <sweep> element (file empty when there is none)
  std::vector<std::pair<std::string, std::string>> sources;  // every file read: path, text
  // A part's declared <input name type>, and what its include connected: the wires'
  // output type must be `type` (checked by build_plan, against both ends).
  struct InterfaceCheck {
    std::string wires;  // absolute "node.port"s, space-separated
    std::string type, name, part;
    SrcLoc loc;         // the include's <input> that connected it
  };
  std::vector<InterfaceCheck> interface_checks;
  // --set KEY.var: the variables each include instance declares (KEY: its full prefix
  // without a trailing '.'; "" for the top file), and the --set NODE.PARAM entries the
  // parser took as such (build_plan does not treat them as node parameters).
  std::map<std::string, std::set<std::string>> instance_vars;
  std::set<std::string> instance_sets;
  std::set<std::string> unresolved;  // wired node ids the parser reported as out of scope
};

// Overrides from --set: "name=value" sets a variable, "node.param=value" a parameter.
struct Overrides {
  std::map<std::string, std::string> vars;
  std::vector<std::pair<std::string, std::string>> params;  // "node.param", value
};

// What a graph file (typically a part under graphs/parts/) shows to a graph that includes
// it, read from the file alone (its includes are listed, not opened): `ctx3d inspect
// FILE.xml`. Scope is lexical, so this is the whole of it: the variables and inputs it
// declares, the outputs an includer may read, and its nodes and includes.
struct PartItem {
  std::string name, value, doc;  // var: name, default, doc; input: name, type, doc; output: name, node.port, doc;
  int line = 0;                  // node: id, stage; include: file, prefix, doc = what it passes
};
struct PartInterface {
  std::string file, name, doc;
  std::vector<PartItem> vars;      // declared <var>s
  std::vector<PartItem> inputs;    // declared <input>s (wires the includer connects)
  std::vector<PartItem> outputs;   // declared <output>s
  std::vector<PartItem> nodes;     // id, stage
  std::vector<PartItem> includes;  // file, prefix, doc = the variables and inputs it passes
};
CTX3D_API PartInterface describe_part(const std::string& file, std::vector<Diagnostic>& diags);

// Parse a graph file and its includes; every problem goes to diags (never thrown).
CTX3D_API GraphDoc parse_graph(const std::string& file, const Overrides& ov, std::vector<Diagnostic>& diags);

struct PlanWire {
  std::size_t node;  // index into Plan::nodes
  std::string port;
};

struct PlanNode {
  NodeDecl decl;
  const StageInfo* stage = nullptr;
  std::map<std::string, ParamValue> params;             // every parameter, defaults included
  std::map<std::string, std::vector<PlanWire>> inputs;  // port -> sources
};

struct CTX3D_API Plan {
  GraphDoc doc;
  std::vector<PlanNode> nodes;
  std::vector<std::string> unused;  // run="if-used" nodes no node reads: not planned
  std::vector<std::shared_ptr<StageInfo>> builtin;  // kernel stages (sweep.select) the nodes point to
  std::vector<std::size_t> order;  // a topological order
  std::size_t index_of(const std::string& id) const;  // npos when absent
};

// Check the whole graph against the registry. Returns true when there are no errors.
CTX3D_API bool build_plan(const GraphDoc& doc, const Registry& reg, const Overrides& ov, Plan& plan,
                          std::vector<Diagnostic>& diags);

// Parse and check one parameter value. Empty error means ok.
CTX3D_API ParamValue parse_param_value(const ParamSpec& spec, const std::string& text, std::string& error);

// Every path parameter (ParamType::Path: files and folders a stage reads) whose non-empty
// value does not exist, as errors at the line that set it. `ctx3d validate` reports them;
// `run` leaves them to the stage, whose message names the scene.
CTX3D_API std::vector<Diagnostic> check_input_paths(const Plan& plan);

// The plan as text, in run order: each node with its stage, every parameter's value
// (defaults included) and its wired inputs (`ctx3d validate --print`): what the includes,
// variables and --set resolved to.
CTX3D_API std::string to_text(const Plan& plan);

CTX3D_API std::string to_dot(const Plan& plan);

// The plan with each sweep variant's parameters applied (one plan when there is no sweep).
struct Variant {
  std::string name;                                   // "v03"
  std::vector<std::pair<std::string, std::string>> settings;  // "node.param" -> value
  std::vector<std::string> nodes;                     // its cloned node ids ("train@v03", ...)
};
CTX3D_API std::vector<Variant> sweep_variants(const GraphDoc& doc);
// Expand a sweep in place: nodes that no swept parameter reaches stay single and shared
// (computed once); the swept nodes and everything downstream are cloned per variant as
// "id@vNN" with the variant's values. Returns the variants (one unnamed when no sweep).
// The built-in sweep.select node is shared too: it waits for every variant's objective
// node, and its outputs are the best variant's selected outputs (so nodes that take
// sweep.NAME run once, after the choice).
CTX3D_API std::vector<Variant> expand_sweep(Plan& plan);

// The kernel's sweep.select node (no plugin behind it; run.cpp runs it itself).
CTX3D_API bool is_sweep_select(const PlanNode& node);

}  // namespace ctx3d
