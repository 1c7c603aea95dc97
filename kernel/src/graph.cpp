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

// The files in a path's folder ("." for a bare name), sorted; false if the folder is not there.
bool folder_names(const fs::path& path, std::vector<std::string>& names) {
  std::error_code ec;
  auto dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) return false;
  for (auto& e : fs::directory_iterator(dir, ec)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return true;
}
// What to add to "'path' does not exist": the nearest name in its folder, for a typo in the
// last part, or that the folder is missing too.
std::string missing_file_hint(const fs::path& path) {
  std::vector<std::string> names;
  if (!folder_names(path, names))
    return " (folder '" + (path.has_parent_path() ? path.parent_path() : fs::path(".")).string() + "' does not exist either)";
  return did_you_mean(path.filename().string(), names);
}

// A variable's value. A part's declared <input> is a wire: its text is a list of absolute
// "node.port"s (already qualified in the includer's namespace), usable only in from="...".
struct Val {
  std::string text;
  bool wire = false;
  SrcLoc loc;  // where it was passed (an include's <var>/<input>), for messages
};
using Scope = std::map<std::string, Val>;

// One file being read (one include instance). Scope is lexical: the file sees only what it
// declares, and a literal wire names one of its own nodes or an <output> of one of its
// direct includes; checked when the file ends, since nodes may be declared after use.
struct Frame {
  std::string file, prefix;
  std::set<std::string> own;                     // full ids of this file's nodes
  std::map<std::string, std::string> visible;    // full "node.port" its includes export -> include file
  struct Literal {
    std::string node, port;  // full node id
    SrcLoc loc;
  };
  std::vector<Literal> literals;
};

struct Parser {
  const Overrides& ov;
  std::vector<Diagnostic>& diags;
  GraphDoc& doc;
  std::set<std::string> declared_vars;  // every <var> name of every file: what --set NAME may set
  std::vector<std::string> stack;       // include chain, for recursion detection
  std::vector<Frame> frames;            // every file read, for check_literals

  // A part included twice reports its errors once per include; say each one once.
  void error(const SrcLoc& loc, const std::string& msg) {
    for (auto& d : diags)
      if (d.loc.file == loc.file && d.loc.line == loc.line && d.message == msg) return;
    diags.push_back({loc, msg, false});
  }
  static std::string loc_text(const SrcLoc& l) { return fs::path(l.file).filename().string() + ":" + std::to_string(l.line); }

  static std::vector<std::string> names_of(const Scope& scope) {
    std::vector<std::string> names;
    for (auto& kv : scope)
      if (kv.first != "graph_dir") names.push_back(kv.first);
    return names;
  }

  // ${name} substitution; an undefined name is an error at this line, and so is a wire
  // (an <input>) used outside from="...".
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
          error(loc, "undefined variable '${" + name + "}'" + did_you_mean(name, names_of(scope)) +
                         " (a file sees only the variables it declares: add <var name=\"" + name +
                         "\" value=... doc=...> and pass it at the <include>)");
        } else if (it->second.wire) {
          error(loc, "'${" + name + "}' is an <input> (a wire): use it as a whole from=\"${" + name + "}\"");
        } else {
          out += it->second.text;
        }
        i = end + 1;
      } else {
        out += in[i++];
      }
    }
    return out;
  }

  // The wires a from="..." names, as absolute "node.port"s: "${x}" of a declared input
  // gives the wires its includer passed; any other token is a node of this file (or an
  // output of one of its includes) and gets the file's prefix, checked when the file ends.
  std::vector<std::pair<std::string, std::string>> wires(const std::string& text, const Scope& scope, Frame& f,
                                                         const SrcLoc& loc, const std::string& what) {
    std::vector<std::pair<std::string, std::string>> out;
    std::istringstream ss(text);
    std::string tok;
    while (ss >> tok) {
      if (tok.size() > 3 && tok.compare(0, 2, "${") == 0 && tok.back() == '}' &&
          tok.find('}') == tok.size() - 1) {
        auto it = scope.find(tok.substr(2, tok.size() - 3));
        if (it != scope.end() && it->second.wire) {
          std::istringstream ws(it->second.text);
          std::string w;
          while (ws >> w) {
            auto dot = w.rfind('.');
            out.emplace_back(w.substr(0, dot), w.substr(dot + 1));
          }
          continue;
        }
      }
      auto one = subst(tok, scope, loc);
      auto dot = one.rfind('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == one.size()) {
        error(loc, what + ": from must be 'node.port', got '" + one + "'");
        continue;
      }
      auto node = one.substr(0, dot), port = one.substr(dot + 1);
      // The built-in node holding a sweep's selected outputs is never prefixed.
      std::string full = node == kSweepNode && f.prefix.empty() ? node : f.prefix + node;
      f.literals.push_back({full, port, loc});
      out.emplace_back(full, port);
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

  // The name `--set NAME.var=value` gives an include instance: its full prefix without a
  // trailing '.' ("removed_" -> "removed_", "train." -> "train"); "" for the top file and
  // includes without a prefix.
  static std::string instance_key(const std::string& prefix) {
    return !prefix.empty() && prefix.back() == '.' ? prefix.substr(0, prefix.size() - 1) : prefix;
  }

  const std::string* instance_set(const std::string& prefix, const std::string& name) {
    if (prefix.empty()) return nullptr;
    auto key = instance_key(prefix) + "." + name;
    for (auto& kv : ov.params)
      if (kv.first == key) {
        doc.instance_sets.insert(key);
        return &kv.second;
      }
    return nullptr;
  }

  std::string attr(const tinyxml2::XMLElement* e, const char* name) {
    const char* v = e->Attribute(name);
    return v ? v : "";
  }

  // Parse one file into doc. `prefix` renames the file's node ids (include ... prefix="train.");
  // `passed` holds what the includer passed (its <var>s and <input>s). Fills `exports` with the
  // file's <output>s (full "node.port") and `declared` with its variable and input names.
  // False when the file could not be read or parsed (reported).
  bool parse_file(const std::string& path, const Scope& passed, const std::string& prefix, const SrcLoc& from, bool top,
                  std::vector<std::string>& exports, std::set<std::string>& declared) {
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
    const std::string fname = fs::path(path).filename().string();
    Frame f;
    f.file = path;
    f.prefix = prefix;
    // Lexical scope: the file's own declarations and ${graph_dir} (its folder), nothing else.
    Scope scope;
    scope["graph_dir"] = {fs::path(abs).parent_path().string(), false, {}};
    // Declarations first, in order (a default may use an earlier variable), so they may be
    // used anywhere in the file.
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      std::string kind = e->Name();
      if (kind != "var" && kind != "input") continue;
      SrcLoc loc{path, e->GetLineNum()};
      bool is_input = kind == "input";
      check_attrs(e, is_input ? std::vector<std::string>{"name", "type", "doc", "optional"}
                              : std::vector<std::string>{"name", "value", "doc"},
                  loc);
      auto name = attr(e, "name");
      if (name.empty()) {
        error(loc, "<" + kind + "> needs a name");
        continue;
      }
      if (name == "graph_dir" || !declared.insert(name).second) {
        error(loc, name == "graph_dir" ? "'graph_dir' is built in (this file's folder)"
                                       : "'" + name + "' is declared twice in this file");
        continue;
      }
      auto p = passed.find(name);
      if (is_input) {
        // A wire from the includer: connected at the include with <input name=... from=...>.
        auto type = attr(e, "type");
        if (type.empty()) error(loc, "<input name=\"" + name + "\"> needs a type (a port type, e.g. scene)");
        Val v{"", true, loc};
        if (p != passed.end() && !p->second.wire) {
          error(p->second.loc, "'" + name + "' is an <input> of " + fname + " (a wire): connect it with <input name=\"" +
                                   name + "\" from=\"node.port\"/>, not <var>");
        } else if (p != passed.end() && trim(p->second.text).empty() && attr(e, "optional") != "true") {
          // Passed on from an optional input its own includer left unconnected: this file
          // needs the wire, so a graph that never connects it is an error here, not a node
          // that silently runs without it.
          error(p->second.loc, "'" + name + "' is passed to " + fname + ", which needs it (" + type +
                                   "), but it is an optional input of this file that its includer left unconnected: connect it there (or higher up)");
        } else if (p != passed.end()) {
          v = p->second;
          doc.interface_checks.push_back({v.text, type, name, fname, v.loc});
        } else if (attr(e, "optional") != "true") {
          error(top ? loc : from, top ? fname + " declares <input name=\"" + name + "\">: it is a part; include it from a graph that connects it"
                                      : "the include of " + fname + " does not connect its input '" + name + "' (" + type +
                                            "): add <input name=\"" + name + "\" from=\"node.port\"/>");
        }
        scope[name] = v;
        continue;
      }
      declared_vars.insert(name);
      doc.instance_vars[instance_key(prefix)].insert(name);
      if (p != passed.end() && p->second.wire)
        error(p->second.loc, "'" + name + "' is a <var> of " + fname + ", not an <input>: pass it with <var name=\"" + name +
                                 "\" value=.../>");
      // --set KEY.name (this include instance), then --set name (every file declaring it),
      // then the includer's value, then this file's default.
      if (auto* inst = instance_set(prefix, name)) scope[name] = {*inst, false, loc};
      else if (ov.vars.count(name)) scope[name] = {ov.vars.at(name), false, loc};
      else if (p != passed.end() && !p->second.wire) scope[name] = p->second;
      else scope[name] = {subst(attr(e, "value"), scope, loc), false, loc};
    }
    // What the includer passed must be declared here (the file's own declarations only: the
    // files it includes see only what it passes them).
    for (auto& [name, v] : passed)
      if (!declared.count(name)) {
        std::vector<std::string> names(declared.begin(), declared.end());
        error(v.loc, "<include file=\"" + fname + "\"> passes '" + name + "', which " + fname + " does not declare" +
                         did_you_mean(name, names) + " (declare it there with <var name=\"" + name +
                         "\" value=... doc=...> or <input name=\"" + name + "\" type=...>)");
      }
    if (top)
      for (auto& [k, v] : scope)
        if (!v.wire) doc.vars[k] = v.text;
    const std::vector<std::string> kinds = {"var", "input", "output", "include", "node", "sweep"};
    auto base_dir = fs::path(path).parent_path();
    std::vector<const tinyxml2::XMLElement*> outputs;
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      SrcLoc loc{path, e->GetLineNum()};
      std::string kind = e->Name();
      if (kind == "var" || kind == "input") continue;
      if (kind == "output") {
        outputs.push_back(e);
      } else if (kind == "include") {
        parse_include(e, scope, f, base_dir, loc);
      } else if (kind == "node") {
        parse_node(e, scope, f, loc);
      } else if (kind == "sweep") {
        parse_sweep(e, scope, prefix, loc);
      } else {
        error(loc, "unknown element <" + kind + ">" + did_you_mean(kind, kinds));
      }
    }
    // <output name=... from="node.port" doc=...>: what an includer may read.
    std::set<std::string> out_names;
    for (auto* e : outputs) {
      SrcLoc loc{path, e->GetLineNum()};
      check_attrs(e, {"name", "from", "doc"}, loc);
      auto name = attr(e, "name");
      if (name.empty()) error(loc, "<output> needs a name");
      else if (!out_names.insert(name).second) error(loc, "output '" + name + "' is declared twice in this file");
      auto w = wires(attr(e, "from"), scope, f, loc, "output '" + name + "'");
      if (w.size() != 1) {
        if (!w.empty()) error(loc, "output '" + name + "' must name one node.port");
        continue;
      }
      exports.push_back(w[0].first + "." + w[0].second);
    }
    frames.push_back(std::move(f));  // its wires are checked when every node is known
    stack.pop_back();
    return true;
  }

  // What to say when an include's file is missing. A file name built from one variable
  // (file="parts/train_objects_${train_objects}.xml") lists the values its folder allows and
  // the nearest of them; any other name gets the nearest file name in its folder.
  static std::string include_hint(const std::string& raw, const fs::path& p, const Scope& scope) {
    std::vector<std::string> files;
    if (!folder_names(p, files)) return missing_file_hint(p);
    std::string name = fs::path(raw).filename().string();
    auto open = name.find("${"), close = name.find('}', open == std::string::npos ? 0 : open);
    if (open != std::string::npos && close != std::string::npos && name.find("${", close) == std::string::npos) {
      std::string var = name.substr(open + 2, close - open - 2), head = name.substr(0, open), tail = name.substr(close + 1);
      std::vector<std::string> values;
      for (auto& fn : files)
        if (fn.size() > head.size() + tail.size() && fn.compare(0, head.size(), head) == 0 &&
            fn.compare(fn.size() - tail.size(), tail.size(), tail) == 0)
          values.push_back(fn.substr(head.size(), fn.size() - head.size() - tail.size()));
      auto it = scope.find(var);
      if (!values.empty() && it != scope.end()) {
        std::string list;
        for (auto& v : values) list += (list.empty() ? "" : ", ") + v;
        return ": variable '" + var + "' is '" + it->second.text + "', and its folder has " + list +
               did_you_mean(it->second.text, values);
      }
    }
    return missing_file_hint(p);
  }

  void parse_include(const tinyxml2::XMLElement* e, const Scope& scope, Frame& f, const fs::path& base_dir,
                     const SrcLoc& loc) {
    check_attrs(e, {"file", "prefix", "pass"}, loc);
    auto file = subst(attr(e, "file"), scope, loc);
    if (file.empty()) {
      error(loc, "<include> needs a file");
      return;
    }
    Scope sub;
    auto give = [&](const std::string& name, Val v, const SrcLoc& at) {
      if (!sub.emplace(name, std::move(v)).second) error(at, "'" + name + "' is passed twice to this include");
    };
    // pass="a b": the includer's own variables (or inputs) of the same names, passed on.
    std::istringstream ps(attr(e, "pass"));
    for (std::string name; ps >> name;) {
      auto it = scope.find(name);
      if (it == scope.end() || name == "graph_dir") {
        error(loc, "pass=\"" + name + "\": this file declares no variable or input '" + name + "'" +
                       did_you_mean(name, names_of(scope)));
        continue;
      }
      Val v = it->second;
      v.loc = loc;
      give(name, v, loc);
    }
    for (auto* v = e->FirstChildElement(); v; v = v->NextSiblingElement()) {
      SrcLoc vl{loc.file, v->GetLineNum()};
      std::string kind = v->Name();
      if (kind != "var" && kind != "input") {
        error(vl, "unknown element <" + kind + "> in <include> (<var name value> or <input name from>)");
        continue;
      }
      auto vn = attr(v, "name");
      if (vn.empty()) {
        error(vl, "<" + kind + "> in <include> needs a name");
        continue;
      }
      if (kind == "var") {
        check_attrs(v, {"name", "value"}, vl);
        give(vn, {subst(attr(v, "value"), scope, vl), false, vl}, vl);
      } else {
        check_attrs(v, {"name", "from"}, vl);
        std::string text;
        for (auto& [n, p] : wires(attr(v, "from"), scope, f, vl, "input '" + vn + "'"))
          text += (text.empty() ? "" : " ") + n + "." + p;
        give(vn, {text, true, vl}, vl);
      }
    }
    auto pre = subst(attr(e, "prefix"), scope, loc);
    if (!valid_prefix(pre))
      error(loc, "include prefix '" + pre +
                     "' may hold only letters, digits, '_', '-' and single '.' not at the start (e.g. \"train.\" or \"removed_\")");
    fs::path p = file;
    if (p.is_relative()) p = base_dir / p;
    std::error_code ec;
    if (!fs::exists(p, ec)) {
      error(loc, "included graph '" + p.string() + "' does not exist" + include_hint(attr(e, "file"), p, scope));
      return;
    }
    std::vector<std::string> exports;
    std::set<std::string> declared;
    parse_file(p.string(), sub, f.prefix + pre, loc, false, exports, declared);
    for (auto& w : exports) f.visible.emplace(w, p.filename().string());
  }

  // Every literal wire of a file names one of its nodes or an output of one of its includes.
  // A node that exists nowhere is left to build_plan ("no node 'x'"); one that exists out of
  // the file's sight is a scope error here.
  void check_literals(const Frame& f, const std::map<std::string, SrcLoc>& all) {
    auto rel = [&](const std::string& id) { return id.compare(0, f.prefix.size(), f.prefix) == 0 ? id.substr(f.prefix.size()) : id; };
    std::vector<std::string> names;
    for (auto& id : f.own) names.push_back(rel(id));
    for (auto& kv : f.visible) names.push_back(rel(kv.first.substr(0, kv.first.rfind('.'))));
    for (auto& l : f.literals) {
      if (f.own.count(l.node) || f.visible.count(l.node + "." + l.port)) continue;
      if (l.node == kSweepNode && f.prefix.empty()) continue;
      if (!all.count(l.node)) {
        // A name written for an including file's node ("k" in a part included as "p_": no
        // "p_k") is out of scope; a name that exists nowhere is build_plan's "no node".
        std::string raw = rel(l.node);
        for (std::size_t n = f.prefix.size(); n-- > 0 && !all.count(l.node);)
          if (all.count(f.prefix.substr(0, n) + raw)) {
            auto& at = all.at(f.prefix.substr(0, n) + raw);
            error(l.loc, "node '" + f.prefix.substr(0, n) + raw + "' (defined at " + loc_text(at) +
                             ") is out of this file's scope: a part reads its includer's nodes only through a declared"
                             " <input name=... type=...>");
            doc.unresolved.insert(l.node);
            break;
          }
        continue;
      }
      std::string shown = rel(l.node) + "." + l.port;
      std::string outs;
      for (auto& kv : f.visible)
        if (kv.first.compare(0, l.node.size() + 1, l.node + ".") == 0) outs += (outs.empty() ? "" : ", ") + rel(kv.first);
      if (!outs.empty())
        error(l.loc, "'" + shown + "' is not an output of the include that defines node '" + rel(l.node) +
                         "' (its outputs: " + outs + "); declare it there with <output name=... from=...>");
      else
        error(l.loc, "node '" + l.node + "' (defined at " + loc_text(all.at(l.node)) + ") is out of this file's scope" +
                         did_you_mean(rel(l.node), names) +
                         ": a part reads its includer's nodes only through a declared <input name=... type=...>, and an"
                         " includer reads a part's nodes only through the part's <output name=... from=...>");
    }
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

  void parse_node(const tinyxml2::XMLElement* e, const Scope& scope, Frame& f, const SrcLoc& loc) {
    const std::string& prefix = f.prefix;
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
        if (port.empty()) error(cl, "<input> needs a port");
        int count = 0;
        for (auto& [node, from_port] : wires(attr(c, "from"), scope, f, cl, "input '" + port + "'")) {
          ++count;
          InputWire w;
          w.port = port;
          w.from_node = node;
          w.from_port = from_port;
          w.loc = cl;
          n.inputs.push_back(w);
        }
        // Several sources may feed one (gather) port: from="a.out b.out". An optional <input>
        // of the part left unconnected gives none.
        if (!count && trim(attr(c, "from")).empty()) error(cl, "input '" + port + "' has no 'from'");
      } else {
        error(cl, "unknown element <" + kind + "> in <node>" + did_you_mean(kind, {"param", "input"}));
      }
    }
    f.own.insert(n.id);
    doc.nodes.push_back(std::move(n));
  }
};

}  // namespace

GraphDoc parse_graph(const std::string& file, const Overrides& ov, std::vector<Diagnostic>& diags) {
  GraphDoc doc;
  doc.file = file;
  Parser p{ov, diags, doc, {}, {}};
  std::vector<std::string> exports;
  std::set<std::string> top_declared;
  p.parse_file(file, Scope{}, "", SrcLoc{}, true, exports, top_declared);
  std::map<std::string, SrcLoc> all;
  for (auto& n : doc.nodes) all.emplace(n.id, n.loc);
  for (auto& f : p.frames) p.check_literals(f, all);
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
        } else if (!spec.choices.empty() && std::find(spec.choices.begin(), spec.choices.end(), it) == spec.choices.end()) {
          error = "list element '" + it + "' is not one of {" + join(spec.choices, ", ") + "}" + did_you_mean(it, spec.choices);
          return {};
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
    if (doc.instance_sets.count(kv.first)) {
      // Taken by the parser as an include instance's variable; a node of that name with that
      // parameter would make it mean two things.
      if (it != ids.end() && plan.nodes[it->second].stage && find_param(plan.nodes[it->second].stage->spec, pname))
        error(loc, "--set " + kv.first + " is ambiguous: both the variable '" + pname + "' of the include instance '" + nid +
                       "' and the parameter of node '" + nid + "' (rename the prefix)");
      continue;
    }
    auto inst = doc.instance_vars.find(nid);
    if (it == ids.end() && inst != doc.instance_vars.end() && !nid.empty()) {
      std::vector<std::string> names(inst->second.begin(), inst->second.end());
      error(loc, "--set " + kv.first + ": the include instance '" + nid + "' declares no variable '" + pname + "'" +
                     did_you_mean(pname, names));
      continue;
    }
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
      if (it == ids.end() && doc.unresolved.count(w.from_node)) continue;  // a scope error, reported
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

  // A part's declared <input name type>: what its include connected gives that type.
  const auto types = doc.interface_checks.empty() ? std::vector<std::string>{} : known_types();
  for (auto& ic : doc.interface_checks) {
    std::istringstream ws(ic.wires);
    for (std::string w; ws >> w;) {
      auto dot = w.rfind('.');
      auto it = ids.find(w.substr(0, dot));
      if (it == ids.end() || !plan.nodes[it->second].stage) continue;  // reported where it is used
      auto& src = plan.nodes[it->second];
      const PortSpec* out = find_port(src.stage->spec.outputs, w.substr(dot + 1));
      if (out && !out->type.empty() && ic.type != "any" && out->type != ic.type)
        error(ic.loc, "type mismatch: '" + w + "' (stage " + src.stage->spec.name + ", defined at " + where(src.decl.loc) +
                          ") gives '" + out->type + "', but input '" + ic.name + "' of " + ic.part + " takes '" + ic.type + "'");
    }
    if (ic.type != "any" && std::find(types.begin(), types.end(), ic.type) == types.end())
      error(ic.loc, "input '" + ic.name + "' of " + ic.part + ": unknown type '" + ic.type + "'" + did_you_mean(ic.type, types));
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
      out.push_back({loc, "node '" + n.decl.id + "' (stage " + n.decl.stage + "): parameter '" + ps.name + "': '" +
                              path.string() + "' does not exist" + missing_file_hint(path), false});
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

std::string to_text(const Plan& plan) {
  std::ostringstream ss;
  for (auto i : plan.order) {
    auto& n = plan.nodes[i];
    ss << n.decl.id << " : " << n.decl.stage << "  (" << where(n.decl.loc) << ")\n";
    for (auto& [name, v] : n.params) ss << "  " << name << " = " << v.text() << "\n";
    for (auto& [port, wires] : n.inputs) {
      ss << "  " << port << " <-";
      for (auto& w : wires) ss << " " << plan.nodes[w.node].decl.id << "." << w.port;
      ss << "\n";
    }
  }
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
  for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
    std::string kind = e->Name();
    PartItem item{attr(e, kind == "node" ? "id" : kind == "include" ? "file" : "name"), "", attr(e, "doc"), e->GetLineNum()};
    if (kind == "var") {
      item.value = attr(e, "value");
      pi.vars.push_back(item);
    } else if (kind == "input") {
      item.value = attr(e, "type") + (attr(e, "optional") == "true" ? ", optional" : "");
      pi.inputs.push_back(item);
    } else if (kind == "output") {
      item.value = attr(e, "from");
      pi.outputs.push_back(item);
    } else if (kind == "node") {
      item.value = attr(e, "stage");
      pi.nodes.push_back(item);
    } else if (kind == "include") {
      item.value = attr(e, "prefix");
      std::string passed = attr(e, "pass");
      for (auto* v = e->FirstChildElement(); v; v = v->NextSiblingElement()) {
        bool wire = std::string(v->Name()) == "input";
        passed += (passed.empty() ? "" : ", ") + attr(v, "name") + (wire ? " <- " + attr(v, "from") : "=" + attr(v, "value"));
      }
      item.doc = passed;
      pi.includes.push_back(item);
    }
  }
  return pi;
}

}  // namespace ctx3d
