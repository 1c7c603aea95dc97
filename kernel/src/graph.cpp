// Graph files. Parsing collects every problem with its file and line instead of stopping
// at the first, so a user fixes a graph in one pass.
#include "ctx3d/kernel/graph.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>
#include <sstream>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/strong_components.hpp>
#include <boost/graph/topological_sort.hpp>
#include <tinyxml2.h>

#include "ctx3d/kernel/util.hpp"

namespace fs = std::filesystem;

namespace ctx3d {

std::string Diagnostic::str() const {
  std::string s = loc.file;
  if (loc.line > 0) s += ":" + std::to_string(loc.line);
  return s + (warning ? ": warning: " : ": error: ") + message;
}

const char* to_string(ParamType t) {
  switch (t) {
    case ParamType::Int: return "int";
    case ParamType::Float: return "float";
    case ParamType::Bool: return "bool";
    case ParamType::String: return "string";
    case ParamType::Path: return "path";
    case ParamType::Enum: return "enum";
    case ParamType::List: return "list";
  }
  return "?";
}

namespace Param {
std::string format_number(double v) {
  std::ostringstream ss;
  ss.precision(15);
  ss << v;
  return ss.str();
}
}  // namespace Param

std::size_t Plan::index_of(const std::string& id) const {
  for (std::size_t k = 0; k < nodes.size(); ++k)
    if (nodes[k].decl.id == id) return k;
  return std::string::npos;
}

// ---- parsing -----------------------------------------------------------------------------
namespace {

using Scope = std::map<std::string, std::string>;

struct Parser {
  const Overrides& ov;
  std::vector<Diagnostic>& diags;
  GraphDoc& doc;
  std::set<std::string> declared_vars;
  std::vector<std::string> stack;  // include chain, for recursion detection
  // Variables declared inside each include being parsed (its file and the files it
  // includes), so a <var> passed to an include that nothing there declares is an error.
  std::vector<std::set<std::string>> include_decls;

  void error(const SrcLoc& loc, const std::string& msg) { diags.push_back({loc, msg, false}); }

  // ${name} substitution; an undefined name is an error at this line.
  std::string subst(const std::string& in, const Scope& scope, const SrcLoc& loc) {
    std::string out;
    for (std::size_t i = 0; i < in.size();) {
      if (in[i] == '$' && i + 1 < in.size() && in[i + 1] == '{') {
        auto end = in.find('}', i + 2);
        if (end == std::string::npos) {
          error(loc, "unterminated '${' in '" + in + "'");
          return out + in.substr(i);
        }
        auto name = in.substr(i + 2, end - i - 2);
        auto it = scope.find(name);
        if (it == scope.end()) {
          std::vector<std::string> names;
          for (auto& kv : scope) names.push_back(kv.first);
          error(loc, "undefined variable '${" + name + "}'" + did_you_mean(name, names));
        } else {
          out += it->second;
        }
        i = end + 1;
      } else {
        out += in[i++];
      }
    }
    return out;
  }

  void check_attrs(const tinyxml2::XMLElement* e, const std::vector<std::string>& allowed, const SrcLoc& loc) {
    for (auto* a = e->FirstAttribute(); a; a = a->Next()) {
      if (std::find(allowed.begin(), allowed.end(), a->Name()) == allowed.end())
        error(loc, std::string("unknown attribute '") + a->Name() + "' on <" + e->Name() + ">" +
                       did_you_mean(a->Name(), allowed));
    }
  }

  // "", "train.", "removed_" or "a.b_2.": letters, digits, '_', '-' and '.' (not first, never
  // twice in a row), so a prefixed id is still a node id and "node.port" still splits.
  static bool valid_prefix(const std::string& p) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      char c = p[i];
      if (c == '.') {
        if (i == 0 || p[i - 1] == '.') return false;
      } else if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
        return false;
      }
    }
    return true;
  }

  std::string attr(const tinyxml2::XMLElement* e, const char* name) {
    const char* v = e->Attribute(name);
    return v ? v : "";
  }

  // Parse one file into doc. `prefix` renames the file's node ids (include ... prefix="train.").
  // False when the file could not be read or parsed (reported).
  bool parse_file(const std::string& path, Scope scope, const std::string& prefix, const SrcLoc& from, bool top) {
    std::string abs = fs::absolute(path).lexically_normal().string();
    if (std::find(stack.begin(), stack.end(), abs) != stack.end()) {
      std::string chain;
      for (auto& s : stack) chain += fs::path(s).filename().string() + " -> ";
      error(from, "recursive include: " + chain + fs::path(abs).filename().string());
      return false;
    }
    std::string text;
    try {
      text = read_text_file(path);
    } catch (const std::exception&) {
      error(from.file.empty() ? SrcLoc{path, 0} : from,
            top ? "cannot read graph file '" + path + "'" : "included graph '" + path + "' does not exist or cannot be read");
      return false;
    }
    doc.sources.emplace_back(abs, text);
    tinyxml2::XMLDocument xml;
    if (xml.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS) {
      // tinyxml2's text reads "Error=NAME ErrorID=.. Line number=N: detail"; keep name and detail.
      std::string detail = xml.ErrorStr();
      auto colon = detail.find(": ");
      detail = colon == std::string::npos ? "" : " (" + detail.substr(colon + 2) + ")";
      error({path, xml.ErrorLineNum()}, std::string("malformed XML: ") + xml.ErrorName() + detail);
      return false;
    }
    auto* root = xml.RootElement();
    if (!root || std::string(root->Name()) != "graph") {
      error({path, root ? root->GetLineNum() : 1}, "the root element must be <graph>");
      return false;
    }
    stack.push_back(abs);
    SrcLoc rloc{path, root->GetLineNum()};
    check_attrs(root, {"name", "seed", "doc"}, rloc);
    if (top) {
      doc.name = attr(root, "name");
      if (doc.name.empty()) doc.name = fs::path(path).stem().string();
      if (auto* s = root->Attribute("seed")) {
        char* end = nullptr;
        errno = 0;
        doc.seed = std::strtoull(s, &end, 10);
        if (!*s || *end || errno) error(rloc, std::string("seed must be a non-negative integer, got '") + s + "'");
      }
    }
    // ${graph_dir}: this file's folder, so graphs can name data relative to themselves.
    scope["graph_dir"] = fs::path(abs).parent_path().string();
    declared_vars.insert("graph_dir");
    // Variables first, so they may be used anywhere in the file.
    for (auto* e = root->FirstChildElement("var"); e; e = e->NextSiblingElement("var")) {
      SrcLoc loc{path, e->GetLineNum()};
      check_attrs(e, {"name", "value", "doc"}, loc);
      auto name = attr(e, "name");
      if (name.empty()) {
        error(loc, "<var> needs a name");
        continue;
      }
      declared_vars.insert(name);
      for (auto& d : include_decls) d.insert(name);
      // --set wins everywhere (in included files too); then the includer's value; then
      // this file's default.
      if (ov.vars.count(name)) {
        scope[name] = ov.vars.at(name);
      } else if (!scope.count(name)) {
        scope[name] = subst(attr(e, "value"), scope, loc);
      }
    }
    if (top) doc.vars = scope;
    const std::vector<std::string> kinds = {"var", "include", "node", "sweep"};
    auto base_dir = fs::path(path).parent_path();
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      SrcLoc loc{path, e->GetLineNum()};
      std::string kind = e->Name();
      if (kind == "var") continue;
      if (kind == "include") {
        check_attrs(e, {"file", "prefix"}, loc);
        auto file = subst(attr(e, "file"), scope, loc);
        if (file.empty()) {
          error(loc, "<include> needs a file");
          continue;
        }
        Scope sub = scope;
        std::vector<std::pair<std::string, SrcLoc>> passed;
        for (auto* v = e->FirstChildElement(); v; v = v->NextSiblingElement()) {
          SrcLoc vl{path, v->GetLineNum()};
          if (std::string(v->Name()) != "var") {
            error(vl, std::string("unknown element <") + v->Name() + "> in <include> (only <var>)");
            continue;
          }
          check_attrs(v, {"name", "value"}, vl);
          auto vn = attr(v, "name");
          if (vn.empty()) {
            error(vl, "<var> in <include> needs a name");
            continue;
          }
          sub[vn] = ov.vars.count(vn) ? ov.vars.at(vn) : subst(attr(v, "value"), scope, vl);
          passed.emplace_back(vn, vl);
        }
        auto pre = subst(attr(e, "prefix"), scope, loc);
        if (!valid_prefix(pre))
          error(loc, "include prefix '" + pre +
                         "' may hold only letters, digits, '_', '-' and single '.' not at the start (e.g. \"train.\" or \"removed_\")");
        fs::path p = file;
        if (p.is_relative()) p = base_dir / p;
        include_decls.emplace_back();
        bool read = parse_file(p.string(), sub, prefix + pre, loc, false);
        auto inside = std::move(include_decls.back());
        include_decls.pop_back();
        // Only when the file was read: a missing or malformed include is reported once, by parse_file.
        for (auto& [vn, vl] : passed) {
          if (read && !inside.count(vn)) {
            std::vector<std::string> names(inside.begin(), inside.end());
            names.erase(std::remove(names.begin(), names.end(), "graph_dir"), names.end());
            error(vl, "<include file=\"" + attr(e, "file") + "\"> passes variable '" + vn +
                          "', which the included graph does not declare" + did_you_mean(vn, names) +
                          " (declare it there with <var name=\"" + vn + "\" value=... doc=...>)");
          }
          declared_vars.insert(vn);
        }
      } else if (kind == "node") {
        parse_node(e, scope, prefix, loc);
      } else if (kind == "sweep") {
        parse_sweep(e, scope, prefix, loc);
      } else {
        error(loc, "unknown element <" + kind + ">" + did_you_mean(kind, kinds));
      }
    }
    stack.pop_back();
    return true;
  }

  // <sweep objective goal> with <axis> and <select> children. Node names get the file's
  // include prefix, like node ids; the built-in node "sweep" does not.
  void parse_sweep(const tinyxml2::XMLElement* e, const Scope& scope, const std::string& prefix, const SrcLoc& loc) {
    check_attrs(e, {"objective", "goal"}, loc);
    if (!doc.sweep_loc.file.empty()) {
      // One sweep per graph: two would multiply into one product with one objective anyway.
      error(loc, "a graph has at most one <sweep> (the first is at " + fs::path(doc.sweep_loc.file).filename().string() +
                     ":" + std::to_string(doc.sweep_loc.line) + ")");
      return;
    }
    doc.sweep_loc = loc;
    auto objective = subst(attr(e, "objective"), scope, loc);
    doc.sweep_objective = objective.empty() ? "" : prefix + objective;
    doc.sweep_goal = subst(attr(e, "goal"), scope, loc);
    doc.sweep_maximize = doc.sweep_goal != "min";
    for (auto* a = e->FirstChildElement(); a; a = a->NextSiblingElement()) {
      SrcLoc al{loc.file, a->GetLineNum()};
      std::string kind = a->Name();
      if (kind == "select") {
        check_attrs(a, {"name", "from"}, al);
        SweepSelect sel;
        sel.loc = al;
        sel.name = subst(attr(a, "name"), scope, al);
        auto from = subst(attr(a, "from"), scope, al);
        auto dot = from.rfind('.');
        if (dot == std::string::npos || dot == 0 || dot + 1 == from.size()) {
          error(al, "sweep select '" + sel.name + "': from must be 'node.port', got '" + from + "'");
          continue;
        }
        sel.node = prefix + from.substr(0, dot);
        sel.port = from.substr(dot + 1);
        doc.sweep_select.push_back(sel);
        continue;
      }
      if (kind != "axis") {
        error(al, "unknown element <" + kind + "> in <sweep> (<axis> or <select>)" + did_you_mean(kind, {"axis", "select"}));
        continue;
      }
      check_attrs(a, {"param", "values"}, al);
      auto target = subst(attr(a, "param"), scope, al);
      auto dot = target.rfind('.');
      if (dot == std::string::npos) {
        error(al, "sweep axis param must be 'node.param', got '" + target + "'");
        continue;
      }
      SweepAxis ax;
      ax.node = prefix + target.substr(0, dot);
      ax.param = target.substr(dot + 1);
      for (auto& v : split(subst(attr(a, "values"), scope, al), ','))
        if (!trim(v).empty()) ax.values.push_back(trim(v));
      if (ax.values.empty()) error(al, "sweep axis '" + target + "' has no values");
      ax.loc = al;
      doc.sweep.push_back(ax);
    }
  }

  void parse_node(const tinyxml2::XMLElement* e, const Scope& scope, const std::string& prefix, const SrcLoc& loc) {
    check_attrs(e, {"id", "stage", "doc", "run"}, loc);
    NodeDecl n;
    n.loc = loc;
    {
      auto run = subst(attr(e, "run"), scope, loc);
      if (run == "if-used") n.if_used = true;
      else if (!run.empty() && run != "always")
        error(loc, "<node> run must be 'always' (the default) or 'if-used', got '" + run + "'" +
                       did_you_mean(run, {"always", "if-used"}));
    }
    n.id = subst(attr(e, "id"), scope, loc);
    n.stage = subst(attr(e, "stage"), scope, loc);
    if (n.id.empty()) error(loc, "<node> needs an id");
    if (n.stage.empty()) error(loc, "<node> '" + n.id + "' needs a stage");
    if (n.id.find_first_of(". ") != std::string::npos)
      error(loc, "node id '" + n.id + "' may not contain '.' or spaces ('.' separates node and port)");
    n.id = prefix + n.id;
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      SrcLoc cl{loc.file, c->GetLineNum()};
      std::string kind = c->Name();
      if (kind == "param") {
        check_attrs(c, {"name", "value"}, cl);
        ParamSetting p;
        p.loc = cl;
        p.name = attr(c, "name");
        const char* v = c->Attribute("value");
        p.value = subst(v ? v : (c->GetText() ? trim(c->GetText()) : ""), scope, cl);
        if (p.name.empty()) error(cl, "<param> needs a name");
        n.params.push_back(p);
      } else if (kind == "input") {
        check_attrs(c, {"port", "from"}, cl);
        auto port = attr(c, "port");
        auto from = subst(attr(c, "from"), scope, cl);
        if (port.empty()) error(cl, "<input> needs a port");
        // Several sources may feed one (gather) port: from="a.out b.out".
        std::istringstream ss(from);
        std::string one;
        int count = 0;
        while (ss >> one) {
          ++count;
          auto dot = one.rfind('.');
          if (dot == std::string::npos || dot == 0 || dot + 1 == one.size()) {
            error(cl, "input '" + port + "': from must be 'node.port', got '" + one + "'");
            continue;
          }
          InputWire w;
          w.port = port;
          w.from_node = one.substr(0, dot);
          w.from_port = one.substr(dot + 1);
          w.loc = cl;
          n.inputs.push_back(w);
        }
        if (!count) error(cl, "input '" + port + "' has no 'from'");
      } else {
        error(cl, "unknown element <" + kind + "> in <node>" + did_you_mean(kind, {"param", "input"}));
      }
    }
    // Wires to nodes of the same included file get its prefix; resolved after parsing.
    pending_prefix.push_back({doc.nodes.size(), prefix});
    doc.nodes.push_back(std::move(n));
  }
  std::vector<std::pair<std::size_t, std::string>> pending_prefix;

  void resolve_prefixes() {
    std::set<std::string> ids;
    for (auto& n : doc.nodes) ids.insert(n.id);
    for (auto& pp : pending_prefix) {
      if (pp.second.empty()) continue;
      for (auto& w : doc.nodes[pp.first].inputs)
        if (ids.count(pp.second + w.from_node)) w.from_node = pp.second + w.from_node;
    }
  }
};

}  // namespace

GraphDoc parse_graph(const std::string& file, const Overrides& ov, std::vector<Diagnostic>& diags) {
  GraphDoc doc;
  doc.file = file;
  Parser p{ov, diags, doc, {}, {}, {}};
  p.parse_file(file, Scope{}, "", SrcLoc{}, true);
  p.resolve_prefixes();
  std::vector<std::string> declared(p.declared_vars.begin(), p.declared_vars.end());
  for (auto& kv : ov.vars)
    if (!p.declared_vars.count(kv.first) && !doc.sources.empty())
      diags.push_back({{file, 0}, "--set " + kv.first + ": the graph declares no variable '" + kv.first + "'" +
                                      did_you_mean(kv.first, declared), false});
  return doc;
}

// ---- parameter values ----------------------------------------------------------------------
namespace {
bool parse_int(const std::string& s, long long& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtoll(s.c_str(), &end, 10);
  return !*end && !errno;
}
bool parse_float(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  return !*end && !errno && std::isfinite(v);
}
std::string range_text(const ParamSpec& s) {
  std::string lo = s.min ? Param::format_number(*s.min) : "-inf", hi = s.max ? Param::format_number(*s.max) : "inf";
  return "[" + lo + ", " + hi + "]";
}
bool in_range(const ParamSpec& s, double v) { return (!s.min || v >= *s.min) && (!s.max || v <= *s.max); }
}  // namespace

ParamValue parse_param_value(const ParamSpec& spec, const std::string& raw, std::string& error) {
  std::string text = trim(raw);
  error.clear();
  switch (spec.type) {
    case ParamType::Int: {
      long long v = 0;
      if (!parse_int(text, v)) { error = "expects an int, got '" + text + "'"; return {}; }
      if (!in_range(spec, static_cast<double>(v))) { error = "value " + text + " is outside " + range_text(spec); return {}; }
      return {std::to_string(v), v};
    }
    case ParamType::Float: {
      double v = 0;
      if (!parse_float(text, v)) { error = "expects a float, got '" + text + "'"; return {}; }
      if (!in_range(spec, v)) { error = "value " + text + " is outside " + range_text(spec); return {}; }
      return {Param::format_number(v), v};
    }
    case ParamType::Bool: {
      std::string l = text;
      std::transform(l.begin(), l.end(), l.begin(), ::tolower);
      if (l == "true" || l == "1" || l == "yes" || l == "on") return {"true", true};
      if (l == "false" || l == "0" || l == "no" || l == "off") return {"false", false};
      error = "expects a bool (true/false), got '" + text + "'";
      return {};
    }
    case ParamType::String:
    case ParamType::Path:
      return {text, text};
    case ParamType::Enum: {
      if (std::find(spec.choices.begin(), spec.choices.end(), text) == spec.choices.end()) {
        error = "'" + text + "' is not one of {" + join(spec.choices, ", ") + "}" + did_you_mean(text, spec.choices);
        return {};
      }
      return {text, text};
    }
    case ParamType::List: {
      std::vector<std::string> items;
      if (!text.empty())
        for (auto& it : split(text, ',')) items.push_back(trim(it));
      for (auto& it : items) {
        if (spec.element == ParamType::Int || spec.element == ParamType::Float) {
          double v = 0;
          long long iv = 0;
          bool ok = spec.element == ParamType::Int ? parse_int(it, iv) : parse_float(it, v);
          if (spec.element == ParamType::Int) v = static_cast<double>(iv);
          if (!ok) { error = "list element '" + it + "' is not a " + to_string(spec.element); return {}; }
          if (!in_range(spec, v)) { error = "list element " + it + " is outside " + range_text(spec); return {}; }
        }
      }
      return {join(items, ","), items};
    }
  }
  error = "unknown parameter type";
  return {};
}

// ---- validation and planning ------------------------------------------------------------------
namespace {
std::vector<std::string> port_names(const std::vector<PortSpec>& ports) {
  std::vector<std::string> v;
  for (auto& p : ports) v.push_back(p.name);
  return v;
}
const PortSpec* find_port(const std::vector<PortSpec>& ports, const std::string& name) {
  for (auto& p : ports)
    if (p.name == name) return &p;
  return nullptr;
}
const ParamSpec* find_param(const StageSpec& s, const std::string& name) {
  for (auto& p : s.params)
    if (p.name == name) return &p;
  return nullptr;
}
std::vector<std::string> param_names(const StageSpec& s) {
  std::vector<std::string> v;
  for (auto& p : s.params) v.push_back(p.name);
  return v;
}
std::string where(const SrcLoc& l) { return fs::path(l.file).filename().string() + ":" + std::to_string(l.line); }

// The kernel as the "plugin" of its built-in stages: manifests and cache keys name it.
std::shared_ptr<LoadedPlugin> kernel_plugin() {
  static const auto p = [] {
    auto k = std::make_shared<LoadedPlugin>();
    k->name = "kernel";
    k->version = CTX3D_VERSION;
    k->fingerprint = kernel_fingerprint();
    return k;
  }();
  return p;
}

StageSpec select_spec() {
  auto s = StageSpec(kSweepSelectStage,
                     "Built in: waits for every sweep variant, picks the best by the sweep's objective and offers that "
                     "variant's selected outputs, once, as sweep.NAME.")
               .not_cacheable()
               .param(Param::String("objective", "").describe("node.metric ranking the variants"))
               .param(Param::Enum("goal", "max", {"max", "min"}).describe("the best variant maximises or minimises it"))
               .param(Param::List("variants", "").describe("the variants' names, in the order of the wires"));
  s.gather_input("objective", "any", "every variant's objective node (waited for; its metric is read)");
  s.inputs.back().optional = true;
  return s;
}
}  // namespace

bool is_sweep_select(const PlanNode& node) {
  return node.stage && !node.stage->entry && node.stage->spec.name == kSweepSelectStage;
}

namespace {
// The objective and the selection of a sweep; wires the built-in node "sweep" (select_k)
// to the objective node and the selected outputs. Variants are cloned later (expand_sweep).
void check_sweep(const GraphDoc& doc, Plan& plan, const std::map<std::string, std::size_t>& ids, std::size_t select_k,
                 const std::vector<bool>& select_ok, bool axes_ok,
                 const std::function<void(const SrcLoc&, const std::string&)>& error) {
  const std::size_t npos = std::string::npos, n = plan.nodes.size();
  std::vector<std::string> node_ids;  // did-you-mean candidates: the graph's own nodes
  for (auto& pn : plan.nodes)
    if (!is_sweep_select(pn)) node_ids.push_back(pn.decl.id);
  if (doc.sweep.empty()) error(doc.sweep_loc, "<sweep> has no <axis>");
  if (!doc.sweep_goal.empty() && doc.sweep_goal != "max" && doc.sweep_goal != "min")
    error(doc.sweep_loc, "sweep goal must be 'max' or 'min', got '" + doc.sweep_goal + "'" +
                             did_you_mean(doc.sweep_goal, {"max", "min"}));
  // What the swept parameters reach: the swept nodes and everything downstream, but not
  // through the selection (what comes after it runs once).
  std::vector<std::vector<std::size_t>> users(n);
  for (std::size_t k = 0; k < n; ++k)
    for (auto& kv : plan.nodes[k].inputs)
      for (auto& w : kv.second) users[w.node].push_back(k);
  std::vector<bool> reached(n, false);
  std::function<void(std::size_t)> mark = [&](std::size_t k) {
    if (reached[k] || k == select_k) return;
    reached[k] = true;
    for (auto u : users[k]) mark(u);
  };
  for (auto& ax : doc.sweep)
    if (auto it = ids.find(ax.node); it != ids.end()) mark(it->second);

  std::size_t obj_k = npos;
  const std::string& obj = doc.sweep_objective;
  if (!obj.empty()) {
    // Node ids have no '.', metric names may ("model.E(5%)"): the node ends at the first.
    auto dot = obj.find('.');
    if (dot == npos || dot == 0 || dot + 1 == obj.size()) {
      error(doc.sweep_loc, "sweep objective must be 'node.metric' (a metric the node reports), got '" + obj + "'");
    } else {
      auto node = obj.substr(0, dot);
      auto it = ids.find(node);
      if (it == ids.end() || it->second == select_k)
        error(doc.sweep_loc, "sweep objective '" + obj + "': no node '" + node + "'" + did_you_mean(node, node_ids));
      else if (axes_ok && !doc.sweep.empty() && !reached[it->second])
        error(doc.sweep_loc, "sweep objective '" + obj + "': node '" + node +
                                 "' is not reached by any swept parameter, so every variant would score the same");
      else
        obj_k = it->second;
    }
  }
  if (select_k == npos) return;
  auto& sn = plan.nodes[select_k];
  if (obj.empty())
    error(doc.sweep_loc, "<sweep> selects outputs but has no objective to choose by (objective=\"node.metric\")");
  if (obj_k != npos) sn.inputs["objective"].push_back({obj_k, ""});
  std::string perr;
  for (auto& ps : sn.stage->spec.params) {
    if (ps.name == "objective") sn.params["objective"] = parse_param_value(ps, obj, perr);
    if (ps.name == "goal") sn.params["goal"] = parse_param_value(ps, doc.sweep_maximize ? "max" : "min", perr);
  }
  for (std::size_t i = 0; i < doc.sweep_select.size(); ++i) {
    if (!select_ok[i]) continue;
    auto& sel = doc.sweep_select[i];
    const std::string what = "sweep select '" + sel.name + "'";
    auto it = ids.find(sel.node);
    if (it == ids.end() || it->second == select_k) {
      error(sel.loc, what + ": no node '" + sel.node + "'" + did_you_mean(sel.node, node_ids));
      continue;
    }
    auto& src = plan.nodes[it->second];
    if (!src.stage) continue;
    bool has_port = false;
    std::vector<std::string> ports;
    for (auto& o : src.stage->spec.outputs) {
      ports.push_back(o.name);
      has_port = has_port || o.name == sel.port;
    }
    if (!has_port) {
      error(sel.loc, what + ": node '" + sel.node + "' (stage " + src.stage->spec.name + ") has no output port '" + sel.port +
                         "'" + did_you_mean(sel.port, ports));
      continue;
    }
    if (axes_ok && !reached[it->second]) {
      error(sel.loc, what + ": node '" + sel.node + "' is not reached by any swept parameter (every variant shares it); wire " +
                         sel.node + "." + sel.port + " directly");
      continue;
    }
    sn.inputs[sel.name].push_back({it->second, sel.port});
  }
  // A node after the selection must not also depend on a variant: it would be cloned per
  // variant, and the selection would mean nothing.
  if (!axes_ok) return;
  for (std::size_t k = 0; k < n; ++k) {
    if (!reached[k]) continue;
    std::string via_select, via_variant;
    for (auto& kv : plan.nodes[k].inputs)
      for (auto& w : kv.second) {
        if (w.node == select_k) via_select = kv.first;
        else if (reached[w.node] && via_variant.empty()) via_variant = kv.first + "' from '" + plan.nodes[w.node].decl.id;
      }
    if (via_select.empty()) continue;
    error(plan.nodes[k].decl.loc, "node '" + plan.nodes[k].decl.id + "' takes the sweep's selected output (input '" + via_select +
                                      "') but also depends on the variants (" +
                                      (via_variant.empty() ? std::string("it is swept itself")
                                                           : "input '" + via_variant + "'") +
                                      "); take every variant's output through the selection");
  }
}
}  // namespace

bool build_plan(const GraphDoc& doc, const Registry& reg, const Overrides& ov, Plan& plan,
                std::vector<Diagnostic>& diags) {
  std::size_t errors_before = 0;
  for (auto& d : diags) errors_before += !d.warning;
  auto error = [&](const SrcLoc& loc, const std::string& m) { diags.push_back({loc, m, false}); };
  plan = Plan{};
  plan.doc = doc;
  std::map<std::string, std::size_t> ids;
  std::vector<std::string> all_ids;
  for (auto& n : doc.nodes) all_ids.push_back(n.id);

  // run="if-used" nodes that no planned node reads (nor the sweep names) are left out, to a
  // fixpoint: a geometry block that only some feature sets and the competitors read costs
  // nothing in a graph that reads none of it.
  std::set<std::string> unused;
  for (bool changed = true; changed;) {
    changed = false;
    std::set<std::string> read;
    for (auto& n : doc.nodes)
      if (!unused.count(n.id))
        for (auto& w : n.inputs) read.insert(w.from_node);
    for (auto& ax : doc.sweep) read.insert(ax.node);
    for (auto& sel : doc.sweep_select) read.insert(sel.node);
    if (!doc.sweep_objective.empty()) read.insert(doc.sweep_objective.substr(0, doc.sweep_objective.find('.')));
    for (auto& n : doc.nodes)
      if (n.if_used && !unused.count(n.id) && !read.count(n.id)) unused.insert(n.id), changed = true;
  }
  for (auto& n : doc.nodes)
    if (unused.count(n.id)) plan.unused.push_back(n.id);

  for (auto& n : doc.nodes) {
    if (n.id.empty() || unused.count(n.id)) continue;
    auto it = ids.find(n.id);
    if (it != ids.end()) {
      error(n.loc, "duplicate node id '" + n.id + "' (first defined at " + where(plan.nodes[it->second].decl.loc) + ")");
      continue;
    }
    PlanNode pn;
    pn.decl = n;
    pn.stage = reg.find(n.stage);
    if (!pn.stage && !n.stage.empty()) {
      std::string hint = did_you_mean(n.stage, reg.stage_names());
      std::string extra;
      if (!reg.problems().empty())
        extra = "; note: " + std::to_string(reg.problems().size()) + " plugin(s) failed to load (see 'ctx3d plugins')";
      error(n.loc, "node '" + n.id + "': unknown stage '" + n.stage + "'" + hint + extra);
    }
    ids[n.id] = plan.nodes.size();
    plan.nodes.push_back(std::move(pn));
  }

  // A sweep that selects outputs gets the built-in node "sweep": one output per <select>,
  // typed like the variants' output it takes, so nodes wire to sweep.NAME as to any node.
  const std::size_t npos = std::string::npos;
  std::size_t select_k = npos;
  std::vector<bool> select_ok(doc.sweep_select.size(), false);
  if (!doc.sweep_select.empty()) {
    auto taken = ids.find(kSweepNode);
    if (taken != ids.end()) {
      error(plan.nodes[taken->second].decl.loc, std::string("node id '") + kSweepNode + "' is reserved: the <sweep> at " +
                                                    where(doc.sweep_loc) + " offers its selected outputs as " + kSweepNode +
                                                    ".NAME");
    } else {
      auto info = std::make_shared<StageInfo>();
      info->spec = select_spec();
      info->plugin = kernel_plugin();
      std::map<std::string, SrcLoc> names;
      for (std::size_t i = 0; i < doc.sweep_select.size(); ++i) {
        auto& sel = doc.sweep_select[i];
        if (sel.name.empty() || sel.name.find_first_of(". ") != npos || sel.name == "objective") {
          error(sel.loc, "sweep select needs a name without '.' or spaces (and not 'objective'), got '" + sel.name + "'");
          continue;
        }
        if (names.count(sel.name)) {
          error(sel.loc, "sweep select '" + sel.name + "' is defined twice (also at " + where(names[sel.name]) + ")");
          continue;
        }
        names[sel.name] = sel.loc;
        select_ok[i] = true;
        std::string type;  // empty when the source is wrong: that has its own error below
        auto it = ids.find(sel.node);
        if (it != ids.end() && plan.nodes[it->second].stage)
          for (auto& o : plan.nodes[it->second].stage->spec.outputs)
            if (o.name == sel.port) type = o.type;
        info->spec.output(sel.name, type, "the selected variant's " + sel.node + "." + sel.port);
        info->spec.gather_input(sel.name, "any", "every variant's " + sel.node + "." + sel.port);
        info->spec.inputs.back().optional = true;
      }
      PlanNode pn;
      pn.decl.id = kSweepNode;
      pn.decl.stage = kSweepSelectStage;
      pn.decl.loc = doc.sweep_loc;
      pn.stage = info.get();
      plan.builtin.push_back(info);
      select_k = plan.nodes.size();
      ids[kSweepNode] = select_k;
      all_ids.push_back(kSweepNode);
      plan.nodes.push_back(std::move(pn));
    }
  }

  // Parameters: every setting checked, then defaults filled and required ones demanded.
  for (auto& pn : plan.nodes) {
    if (!pn.stage) continue;
    const auto& spec = pn.stage->spec;
    std::map<std::string, SrcLoc> seen;
    for (auto& s : pn.decl.params) {
      const ParamSpec* ps = find_param(spec, s.name);
      if (!ps) {
        error(s.loc, "node '" + pn.decl.id + "' (stage " + spec.name + "): unknown parameter '" + s.name + "'" +
                         did_you_mean(s.name, param_names(spec)));
        continue;
      }
      if (seen.count(s.name)) {
        error(s.loc, "node '" + pn.decl.id + "': parameter '" + s.name + "' set twice (also at " + where(seen[s.name]) + ")");
        continue;
      }
      seen[s.name] = s.loc;
      std::string err;
      auto v = parse_param_value(*ps, s.value, err);
      if (!err.empty()) {
        error(s.loc, "node '" + pn.decl.id + "': parameter '" + s.name + "' (" + to_string(ps->type) + ") " + err);
        continue;
      }
      pn.params[s.name] = v;
    }
  }
  // --set node.param=value
  for (auto& kv : ov.params) {
    auto dot = kv.first.rfind('.');
    std::string nid = kv.first.substr(0, dot), pname = kv.first.substr(dot + 1);
    auto it = ids.find(nid);
    SrcLoc loc{doc.file, 0};
    if (it == ids.end() && unused.count(nid)) {
      diags.push_back({loc, "--set " + kv.first + ": node '" + nid + "' is run=\"if-used\" and nothing reads it, so it does not run", true});
      continue;
    }
    if (it == ids.end()) {
      error(loc, "--set " + kv.first + ": no node '" + nid + "'" + did_you_mean(nid, all_ids));
      continue;
    }
    auto& pn = plan.nodes[it->second];
    if (!pn.stage) continue;
    if (is_sweep_select(pn)) {
      error(loc, "--set " + kv.first + ": '" + nid + "' is the sweep's built-in node; edit the <sweep> at " + where(doc.sweep_loc));
      continue;
    }
    const ParamSpec* ps = find_param(pn.stage->spec, pname);
    if (!ps) {
      error(loc, "--set " + kv.first + ": stage " + pn.stage->spec.name + " has no parameter '" + pname + "'" +
                     did_you_mean(pname, param_names(pn.stage->spec)));
      continue;
    }
    std::string err;
    auto v = parse_param_value(*ps, kv.second, err);
    if (!err.empty()) {
      error(loc, "--set " + kv.first + ": " + err);
      continue;
    }
    pn.params[pname] = v;
  }
  for (auto& pn : plan.nodes) {
    if (!pn.stage) continue;
    for (auto& ps : pn.stage->spec.params) {
      if (pn.params.count(ps.name)) continue;
      if (!ps.def) {
        error(pn.decl.loc, "node '" + pn.decl.id + "' (stage " + pn.stage->spec.name + "): missing required parameter '" +
                               ps.name + "' (" + to_string(ps.type) + (ps.doc.empty() ? "" : ": " + ps.doc) + ")");
        continue;
      }
      std::string err;
      auto v = parse_param_value(ps, *ps.def, err);
      if (!err.empty()) {
        error(pn.decl.loc, "stage " + pn.stage->spec.name + ": default of '" + ps.name + "' is invalid: " + err);
        continue;
      }
      pn.params[ps.name] = v;
    }
  }

  // Inputs: ports, sources, types.
  for (std::size_t k = 0; k < plan.nodes.size(); ++k) {
    auto& pn = plan.nodes[k];
    if (!pn.stage) continue;
    const auto& spec = pn.stage->spec;
    for (auto& w : pn.decl.inputs) {
      const PortSpec* in = find_port(spec.inputs, w.port);
      if (!in) {
        error(w.loc, "node '" + pn.decl.id + "' (stage " + spec.name + "): unknown input port '" + w.port + "'" +
                         did_you_mean(w.port, port_names(spec.inputs)));
        continue;
      }
      auto it = ids.find(w.from_node);
      if (it == ids.end()) {
        error(w.loc, "node '" + pn.decl.id + "' input '" + w.port + "': no node '" + w.from_node + "'" +
                         did_you_mean(w.from_node, all_ids));
        continue;
      }
      auto& src = plan.nodes[it->second];
      if (!src.stage) continue;
      const PortSpec* out = find_port(src.stage->spec.outputs, w.from_port);
      if (!out) {
        error(w.loc, "node '" + pn.decl.id + "' input '" + w.port + "': node '" + w.from_node + "' (stage " +
                         src.stage->spec.name + ") has no output port '" + w.from_port + "'" +
                         did_you_mean(w.from_port, port_names(src.stage->spec.outputs)));
        continue;
      }
      if (in->type != "any" && !out->type.empty() && in->type != out->type) {
        error(w.loc, "type mismatch: '" + w.from_node + "." + w.from_port + "' (stage " + src.stage->spec.name +
                         ", defined at " + where(src.decl.loc) + ") gives '" + out->type + "', but input '" +
                         pn.decl.id + "." + w.port + "' (stage " + spec.name + ") takes '" + in->type + "'");
        continue;
      }
      auto& wires = pn.inputs[w.port];
      if (!wires.empty() && !in->gather) {
        error(w.loc, "node '" + pn.decl.id + "': input '" + w.port + "' is connected more than once (only gather inputs take several sources)");
        continue;
      }
      wires.push_back({it->second, w.from_port});
    }
    // A port named by some <input> already has its own error if that wiring failed.
    std::set<std::string> named;
    for (auto& w : pn.decl.inputs) named.insert(w.port);
    for (auto& in : spec.inputs)
      if (!in.optional && !named.count(in.name))
        error(pn.decl.loc, "node '" + pn.decl.id + "' (stage " + spec.name + "): input '" + in.name + "' (" + in.type +
                               ") is not connected");
  }

  // Sweep axes name real parameters with valid values.
  bool axes_ok = true;
  for (auto& ax : doc.sweep) {
    auto it = ids.find(ax.node);
    if (it == ids.end() || it->second == select_k) {
      error(ax.loc, "sweep: no node '" + ax.node + "'" + did_you_mean(ax.node, all_ids));
      axes_ok = false;
      continue;
    }
    auto& pn = plan.nodes[it->second];
    if (!pn.stage) {
      axes_ok = false;
      continue;
    }
    const ParamSpec* ps = find_param(pn.stage->spec, ax.param);
    if (!ps) {
      error(ax.loc, "sweep: stage " + pn.stage->spec.name + " has no parameter '" + ax.param + "'" +
                        did_you_mean(ax.param, param_names(pn.stage->spec)));
      continue;
    }
    for (auto& v : ax.values) {
      std::string err;
      parse_param_value(*ps, v, err);
      if (!err.empty()) error(ax.loc, "sweep: " + ax.node + "." + ax.param + ": " + err);
    }
  }
  if (!doc.sweep_loc.file.empty()) check_sweep(doc, plan, ids, select_k, select_ok, axes_ok, error);

  // Order and cycles, with Boost.Graph.
  using G = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS>;
  G g(plan.nodes.size());
  for (std::size_t k = 0; k < plan.nodes.size(); ++k)
    for (auto& kv : plan.nodes[k].inputs)
      for (auto& w : kv.second) boost::add_edge(w.node, k, g);
  std::vector<int> comp(plan.nodes.size());
  int ncomp = plan.nodes.empty() ? 0 : boost::strong_components(g, comp.data());
  bool cyclic = false;
  for (int c = 0; c < ncomp; ++c) {
    std::vector<std::size_t> members;
    for (std::size_t k = 0; k < comp.size(); ++k)
      if (comp[k] == c) members.push_back(k);
    bool self = members.size() == 1 && boost::edge(members[0], members[0], g).second;
    if (members.size() < 2 && !self) continue;
    cyclic = true;
    // Walk the cycle from its first member, staying inside the component.
    std::vector<std::size_t> path{members[0]};
    std::set<std::size_t> on_path{members[0]};
    std::function<bool(std::size_t)> walk = [&](std::size_t v) -> bool {
      for (auto [e, end] = boost::out_edges(v, g); e != end; ++e) {
        auto t = boost::target(*e, g);
        if (comp[t] != c) continue;
        if (t == members[0]) return true;
        if (on_path.count(t)) continue;
        path.push_back(t);
        on_path.insert(t);
        if (walk(t)) return true;
        path.pop_back();
      }
      return false;
    };
    walk(members[0]);
    std::string chain;
    for (auto v : path) chain += plan.nodes[v].decl.id + " -> ";
    chain += plan.nodes[members[0]].decl.id;
    error(plan.nodes[members[0]].decl.loc, "cycle: " + chain);
  }
  if (!cyclic) {
    std::vector<std::size_t> rev;
    boost::topological_sort(g, std::back_inserter(rev));
    plan.order.assign(rev.rbegin(), rev.rend());
  }
  // Port types were checked when each plugin loaded (Registry: a bad spec is refused).
  std::size_t errors = 0;
  for (auto& d : diags) errors += !d.warning;
  return errors == errors_before && errors == 0;
}

std::vector<Diagnostic> check_input_paths(const Plan& plan) {
  std::vector<Diagnostic> out;
  for (auto k : plan.order) {
    auto& n = plan.nodes[k];
    if (!n.stage) continue;
    for (auto& ps : n.stage->spec.params) {
      if (ps.type != ParamType::Path) continue;
      auto it = n.params.find(ps.name);
      if (it == n.params.end() || it->second.text().empty()) continue;
      fs::path path = it->second.text();
      std::error_code ec;
      if (fs::exists(path, ec)) continue;
      SrcLoc loc = n.decl.loc;
      for (auto& set : n.decl.params)
        if (set.name == ps.name) loc = set.loc;
      // The nearest name in the folder that does exist, for a typo in the last part.
      std::vector<std::string> names;
      auto dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
      for (auto& e : fs::directory_iterator(dir, ec)) names.push_back(e.path().filename().string());
      std::string hint = did_you_mean(path.filename().string(), names);
      if (!fs::is_directory(dir, ec)) hint = " (folder '" + dir.string() + "' does not exist either)";
      out.push_back({loc, "node '" + n.decl.id + "' (stage " + n.decl.stage + "): parameter '" + ps.name + "': '" +
                              path.string() + "' does not exist" + hint, false});
    }
  }
  return out;
}

std::string to_dot(const Plan& plan) {
  auto q = [](const std::string& s) {
    std::string o = "\"";
    for (char c : s) o += c == '"' ? std::string("\\\"") : c == '\n' ? std::string("\\n") : std::string(1, c);
    return o + "\"";
  };
  std::ostringstream ss;
  ss << "digraph " << q(plan.doc.name) << " {\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n";
  for (auto& n : plan.nodes) ss << "  " << q(n.decl.id) << " [label=" << q(n.decl.id + "\n" + n.decl.stage) << "];\n";
  for (auto& n : plan.nodes)
    for (auto& kv : n.inputs)
      for (auto& w : kv.second) {
        std::string type;
        if (auto* st = plan.nodes[w.node].stage)
          for (auto& o : st->spec.outputs)
            if (o.name == w.port) type = o.type;
        ss << "  " << q(plan.nodes[w.node].decl.id) << " -> " << q(n.decl.id) << " [label="
           << q((w.port.empty() ? "" : w.port + " -> ") + kv.first + (type.empty() ? "" : "\n(" + type + ")")) << "];\n";
      }
  ss << "}\n";
  return ss.str();
}

std::vector<Variant> sweep_variants(const GraphDoc& doc) {
  std::vector<Variant> out{{"", {}}};
  for (auto& ax : doc.sweep) {
    std::vector<Variant> next;
    for (auto& v : out)
      for (auto& value : ax.values) {
        Variant nv = v;
        nv.settings.emplace_back(ax.node + "." + ax.param, value);
        next.push_back(nv);
      }
    out = next;
  }
  if (!doc.sweep.empty()) {
    int width = static_cast<int>(std::to_string(out.size()).size());
    for (std::size_t k = 0; k < out.size(); ++k) {
      std::string num = std::to_string(k + 1);
      out[k].name = "v" + std::string(std::max(0, width - static_cast<int>(num.size())), '0') + num;
    }
  }
  return out;
}


std::vector<Variant> expand_sweep(Plan& plan) {
  auto variants = sweep_variants(plan.doc);
  if (plan.doc.sweep.empty()) return variants;
  // The nodes a swept parameter reaches: the swept nodes and everything downstream, but
  // not the selection node (nor, through it, what comes after the choice).
  const std::size_t n = plan.nodes.size();
  std::vector<std::vector<std::size_t>> users(n);
  for (std::size_t k = 0; k < n; ++k)
    for (auto& kv : plan.nodes[k].inputs)
      for (auto& w : kv.second) users[w.node].push_back(k);
  std::vector<bool> cloned(n, false);
  std::function<void(std::size_t)> mark = [&](std::size_t k) {
    if (cloned[k] || is_sweep_select(plan.nodes[k])) return;
    cloned[k] = true;
    for (auto u : users[k]) mark(u);
  };
  for (auto& ax : plan.doc.sweep) mark(plan.index_of(ax.node));
  std::vector<PlanNode> out;
  std::vector<std::size_t> shared_index(n, std::string::npos);
  for (std::size_t k = 0; k < n; ++k)
    if (!cloned[k]) {
      shared_index[k] = out.size();
      out.push_back(plan.nodes[k]);
    }
  for (auto& o : out)
    for (auto& kv : o.inputs)
      for (auto& w : kv.second) w.node = shared_index[w.node];
  std::vector<std::vector<std::size_t>> clone_of(variants.size());  // per variant: original -> clone
  for (std::size_t vi = 0; vi < variants.size(); ++vi) {
    auto& v = variants[vi];
    std::vector<std::size_t>& clone_index = clone_of[vi];
    clone_index.assign(n, std::string::npos);
    for (std::size_t k = 0; k < n; ++k)
      if (cloned[k]) {
        clone_index[k] = out.size();
        PlanNode c = plan.nodes[k];
        c.decl.id += "@" + v.name;
        for (auto& s : v.settings) {
          auto dot = s.first.rfind('.');
          if (s.first.substr(0, dot) != plan.nodes[k].decl.id) continue;
          const std::string pname = s.first.substr(dot + 1);
          for (auto& ps : c.stage->spec.params)
            if (ps.name == pname) {
              std::string err;
              c.params[pname] = parse_param_value(ps, s.second, err);
            }
        }
        out.push_back(std::move(c));
      }
    for (std::size_t k = 0; k < n; ++k)
      if (cloned[k])
        for (auto& kv : out[clone_index[k]].inputs)
          for (auto& w : kv.second) {
            // Wires point into the original numbering here: remap to the clone or the shared node.
            std::size_t src = w.node;
            w.node = cloned[src] ? clone_index[src] : shared_index[src];
          }
    for (std::size_t k = 0; k < n; ++k)
      if (cloned[k]) v.nodes.push_back(out[clone_index[k]].decl.id);
  }
  // The selection takes each of its inputs from every variant, wire v from variant v.
  for (std::size_t k = 0; k < n; ++k) {
    if (!is_sweep_select(plan.nodes[k])) continue;
    auto& sel = out[shared_index[k]];
    for (auto& [port, wires] : sel.inputs) {
      std::vector<PlanWire> per_variant;
      for (auto& w0 : plan.nodes[k].inputs.at(port))
        for (std::size_t vi = 0; vi < variants.size(); ++vi)
          per_variant.push_back({cloned[w0.node] ? clone_of[vi][w0.node] : shared_index[w0.node], w0.port});
      wires = per_variant;
    }
    std::vector<std::string> names;
    for (auto& v : variants) names.push_back(v.name);
    for (auto& ps : sel.stage->spec.params)
      if (ps.name == "variants") {
        std::string err;
        sel.params["variants"] = parse_param_value(ps, join(names, ","), err);
      }
  }
  plan.nodes = std::move(out);
  // A new topological order over the expanded nodes.
  using G = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS>;
  G g(plan.nodes.size());
  for (std::size_t k = 0; k < plan.nodes.size(); ++k)
    for (auto& kv : plan.nodes[k].inputs)
      for (auto& w : kv.second) boost::add_edge(w.node, k, g);
  std::vector<std::size_t> rev;
  boost::topological_sort(g, std::back_inserter(rev));
  plan.order.assign(rev.rbegin(), rev.rend());
  return variants;
}


namespace {
// Node ids a graph file defines, with the prefixes of its includes (false: unreadable).
bool part_node_ids(const std::string& file, const std::string& prefix, std::set<std::string>& ids, int depth) {
  if (depth > 16) return false;
  std::string text;
  try {
    text = read_text_file(file);
  } catch (const std::exception&) {
    return false;
  }
  tinyxml2::XMLDocument xml;
  if (xml.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS || !xml.RootElement()) return false;
  for (auto* e = xml.RootElement()->FirstChildElement(); e; e = e->NextSiblingElement()) {
    std::string kind = e->Name();
    const char* id = e->Attribute(kind == "node" ? "id" : "file");
    if (!id) continue;
    if (kind == "node") ids.insert(prefix + id);
    if (kind == "include") {
      const char* pre = e->Attribute("prefix");
      fs::path path = id;
      if (path.is_relative()) path = fs::path(file).parent_path() / path;
      if (std::string(id).find("${") == std::string::npos)
        part_node_ids(path.string(), prefix + (pre ? pre : ""), ids, depth + 1);
    }
  }
  return true;
}
}  // namespace

PartInterface describe_part(const std::string& file, std::vector<Diagnostic>& diags) {
  PartInterface pi;
  pi.file = file;
  std::string text;
  try {
    text = read_text_file(file);
  } catch (const std::exception&) {
    diags.push_back({{file, 0}, "cannot read graph file '" + file + "'", false});
    return pi;
  }
  tinyxml2::XMLDocument xml;
  if (xml.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS) {
    diags.push_back({{file, xml.ErrorLineNum()}, std::string("malformed XML: ") + xml.ErrorName(), false});
    return pi;
  }
  auto* root = xml.RootElement();
  if (!root || std::string(root->Name()) != "graph") {
    diags.push_back({{file, root ? root->GetLineNum() : 1}, "the root element must be <graph>", false});
    return pi;
  }
  auto attr = [](const tinyxml2::XMLElement* e, const char* n) {
    const char* v = e->Attribute(n);
    return std::string(v ? v : "");
  };
  pi.name = attr(root, "name");
  pi.doc = attr(root, "doc");
  // The part's description: its doc attribute, else the comment before <graph>.
  for (auto* n = xml.FirstChild(); n && pi.doc.empty() && n != root; n = n->NextSibling())
    if (auto* c = n->ToComment()) pi.doc = trim(c->Value());
  std::set<std::string> declared = {"graph_dir"};
  for (auto* e = root->FirstChildElement("var"); e; e = e->NextSiblingElement("var")) {
    pi.vars.push_back({attr(e, "name"), attr(e, "value"), attr(e, "doc"), e->GetLineNum()});
    declared.insert(attr(e, "name"));
  }
  std::set<std::string> own, included, unread_prefixes, reported;
  for (auto* e = root->FirstChildElement("node"); e; e = e->NextSiblingElement("node")) own.insert(attr(e, "id"));
  // Every ${name} in every attribute value of the file, declared or not.
  std::function<void(const tinyxml2::XMLElement*)> scan = [&](const tinyxml2::XMLElement* e) {
    for (auto* a = e->FirstAttribute(); a; a = a->Next()) {
      std::string v = a->Value();
      for (std::size_t k = v.find("${"); k != std::string::npos; k = v.find("${", k + 2)) {
        auto end = v.find('}', k + 2);
        if (end == std::string::npos) break;
        auto name = v.substr(k + 2, end - k - 2);
        if (!declared.count(name) && reported.insert(name).second) pi.undeclared.push_back({name, "", "", e->GetLineNum()});
      }
    }
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) scan(c);
  };
  scan(root);
  for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
    std::string kind = e->Name();
    if (kind == "include") {
      std::string passed;
      for (auto* v = e->FirstChildElement("var"); v; v = v->NextSiblingElement("var"))
        passed += (passed.empty() ? "" : ", ") + attr(v, "name") + "=" + attr(v, "value");
      pi.includes.push_back({attr(e, "file"), attr(e, "prefix"), passed, e->GetLineNum()});
      // The node ids the include brings (read from its file, recursively); a file named
      // through a variable cannot be read here, so anything under its prefix counts as inside.
      auto f = attr(e, "file");
      fs::path path = f;
      if (path.is_relative()) path = fs::path(file).parent_path() / path;
      if (f.find("${") != std::string::npos || !part_node_ids(path.string(), attr(e, "prefix"), included, 0))
        unread_prefixes.insert(attr(e, "prefix"));
    } else if (kind == "node") {
      pi.nodes.push_back({attr(e, "id"), attr(e, "stage"), "", e->GetLineNum()});
    }
  }
  for (auto* e = root->FirstChildElement("node"); e; e = e->NextSiblingElement("node"))
    for (auto* in = e->FirstChildElement("input"); in; in = in->NextSiblingElement("input")) {
      std::istringstream ss(attr(in, "from"));
      std::string one;
      const std::string to = attr(e, "id") + "." + attr(in, "port");
      while (ss >> one) {
        if (one.find("${") != std::string::npos) {
          pi.inputs.push_back({to, one, "", in->GetLineNum()});
          continue;
        }
        auto node = one.substr(0, one.rfind('.'));
        bool inside = own.count(node) > 0 || included.count(node) > 0;
        for (auto& p : unread_prefixes) inside = inside || (!p.empty() && node.rfind(p, 0) == 0);
        if (!inside) pi.outside_wires.push_back({to, one, "", in->GetLineNum()});
      }
    }
  return pi;
}

}  // namespace ctx3d
