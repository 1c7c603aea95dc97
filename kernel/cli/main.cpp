// ctx3d — the command line: run | validate | inspect | plugins | dot | report.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <unistd.h>
#include <tuple>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "ctx3d/kernel/graph.hpp"
#include "ctx3d/kernel/registry.hpp"
#include "ctx3d/kernel/report.hpp"
#include "ctx3d/kernel/run.hpp"
#include "ctx3d/kernel/util.hpp"

using namespace ctx3d;

namespace {

const char* kUsage =
    "usage: ctx3d COMMAND [options]\n"
    "\n"
    "commands:\n"
    "  run GRAPH        validate, then run a graph; prints where the results are\n"
    "  validate GRAPH   check a graph and report every error with file and line\n"
    "  inspect STAGE    a stage's ports and parameters (types, defaults, units, docs); FILE.xml: a graph part's interface\n"
    "  plugins          every stage with its library and version, and load problems\n"
    "  dot GRAPH        the graph in Graphviz format\n"
    "  slurm GRAPH      a Slurm job array that runs the graph in shards, and a job that gathers them\n"
    "  report RUN_DIR   one self-contained HTML page of a run: graph, timings, metrics, pictures\n"
    "  synthesize       synthetic scanned rooms with ground truth (runs graphs/synthesize.xml)\n"
    "  query SCENE      where should I look first? ranked places for an object (runs graphs/query.xml)\n"
    "  annotate SCENE   pick object centres in a viewer (shift+click); writes scene.annotate's file\n"
    "\n"
    "'ctx3d COMMAND --help' describes each command.\n";

const std::map<std::string, std::string> kHelp = {
    {"run",
     "usage: ctx3d run GRAPH [options]\n"
     "  --out DIR          run folder (default: runs/<graph name>); written as DIR.incomplete\n"
     "                     and renamed when the run succeeds (DIR.failed when it does not)\n"
     "  --set NAME=VALUE   set a graph variable; --set NODE.PARAM=VALUE sets a parameter\n"
     "  --jobs N           worker threads (default: all cores); results do not depend on it\n"
     "  --seed N           the graph seed (default: the graph's seed attribute, or 0)\n"
     "  --cache DIR        node-output cache (default: $CTX3D_CACHE or ~/.cache/ctx3d)\n"
     "  --no-cache         compute every node, store nothing\n"
     "  --no-stream        run node after node (a per-scene node waits for every scene of the\n"
     "                     one before it; more memory, the same results)\n"
     "  --window N         a streamed chain runs at most about N scenes ahead of a per-scene\n"
     "                     node that cannot start yet (waiting for a model), so memory does not\n"
     "                     grow with the number of scenes (default: 2 x jobs; 0: no limit)\n"
     "  --chunks N         hand a big scene's samples from features to prediction in chunks of\n"
     "                     about N rows while both run, never whole (the same results; the two\n"
     "                     ends of such a wire are not cached; e.g. 200000 for a whole floor)\n"
     "  --no-spill         hold every scene a gather reads one by one (a training set's balancing)\n"
     "                     in memory instead of in files in DIR.spill (more memory, the same results)\n"
     "  --explain          say for each node whether it would run or be reused, and why; run nothing\n"
     "  --shard I/N        compute only shard I (0..N-1) of the scenes of per-scene nodes into the\n"
     "                     cache, leaving what needs every scene; the same command without --shard\n"
     "                     then gathers them (see 'ctx3d slurm' and docs/scale.md)\n"
     "  --shard-by variant  with --shard: share out a sweep's variants instead (shard I computes\n"
     "                     variants I, I+N, ... whole); 'scenes' (the default) shares the scenes\n"
     "  --plugin-path P    load plugins from P too (a folder or a file; also $CTX3D_PLUGIN_PATH)\n"
     "  --progress / --no-progress   force progress bars on or off\n"},
    {"slurm",
     "usage: ctx3d slurm GRAPH --tasks N [--cache DIR] [--out DIR] [--scripts DIR] [--partition P]\n"
     "                   [--time T] [--cpus C] [--mem M] [--sbatch OPTION]... [--set NAME=VALUE]... [--seed N]\n"
     "  Writes a Slurm job array of N tasks, each running 'ctx3d run GRAPH --shard I/N' into the\n"
     "  shared cache, and a gather job (--dependency=afterok on the array) running the graph\n"
     "  without --shard, which reuses every shard's scenes and runs the rest into --out.\n"
     "  A graph with a <sweep> gets a second array between them, 'ctx3d run --shard I/M\n"
     "  --shard-by variant' (M = the smaller of N and the variants), so the variants' training\n"
     "  runs in parallel too.\n"
     "  DIR/submit.sh submits them. The cache must be on a file system every node sees.\n"
     "  --cpus: cores per task (default 2); --scripts: where the scripts go (default slurm/<graph name>).\n"},
    {"validate",
     "usage: ctx3d validate GRAPH [--print] [--set NAME=VALUE]... [--plugin-path P]\n"
     "  Checks the graph and its includes against the loaded stages; reports every error\n"
     "  as FILE:LINE: error: ...; exits 1 when the graph is invalid.\n"
     "  --print: list every node in run order with its parameters and inputs, as resolved.\n"},
    {"inspect", "usage: ctx3d inspect STAGE [--plugin-path P] | ctx3d inspect FILE.xml\n  Prints the stage's ports and parameters, or a graph part's interface: its variables, inputs and outputs, nodes and includes.\n"},
    {"plugins", "usage: ctx3d plugins [--plugin-path P]\n  Lists every stage with its library and version, the port types with the library that\n  defines each, and libraries that failed to load.\n"},
    {"dot", "usage: ctx3d dot GRAPH [-o FILE] [--set NAME=VALUE]...\n  Writes the graph in Graphviz format (stdout by default).\n"},
    {"synthesize",
     "usage: ctx3d synthesize [--out DIR] [--set rooms=N] [--set seed=S] [--set places=a,b] [--set remove=CLASS]\n"
     "                        [--set rooms_per_scene=N] [--set views=N] [--set leaf=M] [run options]\n"
     "  Runs graphs/synthesize.xml: DIR/scenes/*.pcd (sensor frame, pose in VIEWPOINT), sidecars\n"
     "  with the label legend and place, object tables, and DIR/scenes.txt, a scene list for\n"
     "  scene.read. Default DIR: synthetic. The same seed gives the same files.\n"},
    {"query",
     "usage: ctx3d query SCENE --model M [--top K] [--out DIR] [--object-class C] [--object-size D]\n"
     "                   [--reference floor|support] [run options]\n"
     "  Runs graphs/query.xml on one scan (.pcd/.ply) with a model from graphs/train_context.xml:\n"
     "  the K best distinct places to look for the object, best first, in DIR/proposals/<scene>.json\n"
     "  (position, probability, height of the surface below), and pictures with the places\n"
     "  numbered in DIR/pictures/. Give the object class, size and reference the model was\n"
     "  trained with (defaults: 'trash bin', 0.3, floor; graphs/demo.xml's). --top: 10.\n"
     "  Default DIR: runs/query.\n"},
    {"report",
     "usage: ctx3d report RUN_DIR [-o FILE]\n"
     "  Writes RUN_DIR/report.html (or FILE): the graph, its parameters, per-stage timings, the\n"
     "  metrics, the plots and heat maps, and a sweep's table with its best variant marked.\n"},
};

struct Args {
  std::string command, target, out, cache, dot_out;
  std::map<std::string, std::string> query;  // query's own flags, by graph variable
  Overrides ov;
  std::vector<std::string> plugin_paths;
  int jobs = 0;
  long long chunk_rows = 0;  // --chunks N
  int window = -1;           // --window N
  int shard_index = 0, shard_count = 0;  // --shard I/N
  bool shard_by_variant = false;         // --shard-by variant
  // ctx3d slurm: array size, sbatch settings, where the scripts go
  int tasks = 0, cpus = 2;
  std::string partition, time_limit, mem, script_dir;
  std::vector<std::string> sbatch_extra;
  long long seed = -1;
  bool no_cache = false, no_stream = false, no_spill = false, explain = false, help = false, print = false;
  int progress = -1;
  std::vector<std::string> errors;
};

namespace fs = std::filesystem;

// The bundled graphs: the source tree's, or share/ctx3d/graphs beside an installed binary.
std::string graph_dir() {
  std::error_code ec;
  auto exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    auto installed = (exe.parent_path() / CTX3D_INSTALLED_GRAPH_DIR).lexically_normal();
    if (fs::is_directory(installed, ec)) return installed.string();
  }
  return CTX3D_GRAPH_DIR;
}

Args parse_args(int argc, char** argv) {
  Args a;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= argc) {
        a.errors.push_back(s + " needs " + what);
        return "";
      }
      return argv[++i];
    };
    if (s == "--help" || s == "-h") a.help = true;
    else if (s == "--out" || s == "-o") (a.command == "dot" || a.command == "report" ? a.dot_out : a.out) = value("a folder");
    else if (s == "--cache") a.cache = value("a folder");
    else if (s == "--no-cache") a.no_cache = true;
    else if (s == "--no-stream") a.no_stream = true;
    else if (s == "--no-spill") a.no_spill = true;
    else if (s == "--explain") a.explain = true;
    else if (s == "--print" && a.command == "validate") a.print = true;
    else if (s == "--progress") a.progress = 1;
    else if (s == "--no-progress") a.progress = 0;
    else if (s == "--plugin-path") a.plugin_paths.push_back(value("a path"));
    else if (a.command == "query" && (s == "--model" || s == "--top" || s == "--object-class" || s == "--object-size" ||
                                      s == "--reference")) {
      // --object-class -> the graph variable object_class
      std::string var = s.substr(2);
      std::replace(var.begin(), var.end(), '-', '_');
      a.query[var] = value(s == "--model" ? "a model file" : s == "--top" ? "a number" : s == "--reference" ? "floor or support"
                                                                                    : "a value");
    }
    else if (s == "--jobs" || s == "-j") {
      auto v = value("a number");
      try { a.jobs = std::stoi(v); } catch (...) { a.errors.push_back("--jobs needs a number, got '" + v + "'"); }
      if (a.jobs < 1) a.errors.push_back("--jobs must be at least 1");
    } else if (s == "--chunks") {
      auto v = value("a number of rows");
      try { a.chunk_rows = std::stoll(v); } catch (...) { a.chunk_rows = -1; }
      if (a.chunk_rows < 1) a.errors.push_back("--chunks needs a whole number of rows of at least 1, got '" + v + "'");
    } else if (s == "--window") {
      auto v = value("a number of scenes");
      try { a.window = std::stoi(v); } catch (...) { a.window = -2; }
      if (a.window < 0) a.errors.push_back("--window needs a whole number of scenes (0: no limit), got '" + v + "'");
    } else if (a.command == "slurm" && (s == "--tasks" || s == "--cpus")) {
      auto v = value("a number");
      int n = 0;
      try { n = std::stoi(v); } catch (...) { n = 0; }
      if (n < 1) a.errors.push_back(s + " needs a whole number of at least 1, got '" + v + "'");
      (s == "--tasks" ? a.tasks : a.cpus) = n;
    } else if (a.command == "slurm" && s == "--partition") {
      a.partition = value("a partition");
    } else if (a.command == "slurm" && s == "--time") {
      a.time_limit = value("a time limit (e.g. 2:00:00)");
    } else if (a.command == "slurm" && s == "--mem") {
      a.mem = value("a memory size (e.g. 8G)");
    } else if (a.command == "slurm" && s == "--scripts") {
      a.script_dir = value("a folder");
    } else if (a.command == "slurm" && s == "--sbatch") {
      a.sbatch_extra.push_back(value("an sbatch option (e.g. --account=lab)"));
    } else if (s == "--shard") {
      auto v = value("I/N");
      auto slash = v.find('/');
      try {
        if (slash == std::string::npos) throw 0;
        std::size_t used = 0;
        a.shard_index = std::stoi(v.substr(0, slash), &used);
        if (used != slash) throw 0;
        a.shard_count = std::stoi(v.substr(slash + 1), &used);
        if (used != v.size() - slash - 1) throw 0;
      } catch (...) {
        a.errors.push_back("--shard needs I/N (shard I of N, counted from 0), got '" + v + "'");
      }
      if (a.shard_count < 0 || (slash != std::string::npos && a.shard_count == 0))
        a.errors.push_back("--shard I/N needs N of at least 1");
    } else if (s == "--shard-by") {
      auto v = value("scenes or variant");
      if (v == "variant" || v == "variants") a.shard_by_variant = true;
      else if (v == "scenes" || v == "scene") a.shard_by_variant = false;
      else
        a.errors.push_back("--shard-by takes 'scenes' or 'variant', got '" + v + "'" + did_you_mean(v, {"scenes", "variant"}));
    } else if (s == "--seed") {
      auto v = value("a number");
      try { a.seed = std::stoll(v); } catch (...) { a.errors.push_back("--seed needs a number, got '" + v + "'"); }
    } else if (s == "--set") {
      auto v = value("NAME=VALUE");
      auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0) {
        a.errors.push_back("--set needs NAME=VALUE, got '" + v + "'");
        continue;
      }
      auto name = v.substr(0, eq), val = v.substr(eq + 1);
      if (name.find('.') != std::string::npos) a.ov.params.emplace_back(name, val);
      else a.ov.vars[name] = val;
    } else if (s.size() > 1 && s[0] == '-') {
      std::vector<std::string> known{"--out", "--set", "--jobs", "--seed", "--cache", "--no-cache", "--no-stream", "--no-spill", "--window", "--chunks", "--explain", "--shard", "--shard-by",
                                     "--plugin-path", "--progress", "--no-progress", "--help"};
      if (a.command == "validate") known.push_back("--print");
      if (a.command == "slurm")
        known.insert(known.end(), {"--tasks", "--cpus", "--partition", "--time", "--mem", "--scripts", "--sbatch"});
      if (a.command == "query")
        known.insert(known.end(), {"--model", "--top", "--object-class", "--object-size", "--reference"});
      a.errors.push_back("unknown option '" + s + "'" + did_you_mean(s, known));
    } else if (a.command.empty()) {
      a.command = s;
    } else {
      pos.push_back(s);
    }
  }
  if (!pos.empty()) a.target = pos[0];
  if (pos.size() > 1) a.errors.push_back("unexpected argument '" + pos[1] + "'");
  if (a.shard_by_variant && a.shard_count == 0 && a.command != "slurm")
    a.errors.push_back("--shard-by variant shares out a sweep's variants among shards: it needs --shard I/N");
  return a;
}

void load_plugins(Registry& reg, const Args& a) {
  reg.load_default();
  for (auto& p : a.plugin_paths) reg.load_path(p);
}

void print_problems(const Registry& reg) {
  for (auto& p : reg.problems()) std::cerr << p.file << ": warning: plugin not loaded: " << p.message << "\n";
}

// Parse and plan; prints diagnostics. Returns false on any error.
bool make_plan(const Args& a, const Registry& reg, Plan& plan) {
  std::vector<Diagnostic> diags;
  auto doc = parse_graph(a.target, a.ov, diags);
  if (a.seed >= 0) doc.seed = static_cast<uint64_t>(a.seed);
  bool parsed = std::none_of(diags.begin(), diags.end(), [](const Diagnostic& d) { return !d.warning; });
  bool ok = build_plan(doc, reg, a.ov, plan, diags) && parsed;
  std::stable_sort(diags.begin(), diags.end(), [](const Diagnostic& x, const Diagnostic& y) {
    return std::tie(x.loc.file, x.loc.line) < std::tie(y.loc.file, y.loc.line);
  });
  for (auto& d : diags) std::cerr << d.str() << "\n";
  std::size_t errors = 0;
  for (auto& d : diags) errors += !d.warning;
  if (!ok) {
    print_problems(reg);
    std::cerr << a.target << ": " << errors << " error" << (errors == 1 ? "" : "s") << "; nothing was run\n";
  }
  return ok;
}

std::string param_line(const ParamSpec& p) {
  std::ostringstream ss;
  ss << "  " << p.name << " : " << to_string(p.type);
  if (p.type == ParamType::List) ss << " of " << to_string(p.element);
  if (p.type == ParamType::Enum || (p.type == ParamType::List && !p.choices.empty())) ss << " {" << join(p.choices, ", ") << "}";
  ss << "  default " << (p.def ? (p.def->empty() ? "\"\"" : *p.def) : "(required)");
  if (!p.unit.empty()) ss << "  unit " << p.unit;
  if (p.min || p.max)
    ss << "  range [" << (p.min ? Param::format_number(*p.min) : "-inf") << ", "
       << (p.max ? Param::format_number(*p.max) : "inf") << "]";
  if (!p.doc.empty()) ss << "\n      " << p.doc;
  return ss.str();
}

// ctx3d inspect FILE.xml: what a graph part shows to the graph that includes it.
int inspect_part(const std::string& file) {
  std::vector<Diagnostic> diags;
  auto pi = describe_part(file, diags);
  for (auto& d : diags) std::cerr << d.str() << "\n";
  if (!diags.empty()) return 1;
  std::cout << file << (pi.name.empty() ? "" : " (graph '" + pi.name + "')") << "\n";
  if (!pi.doc.empty()) {
    std::istringstream ds(pi.doc);
    std::string line;
    while (std::getline(ds, line)) std::cout << "  " << trim(line) << "\n";
  }
  auto at = [](int line) { return "  (line " + std::to_string(line) + ")"; };
  std::cout << "\nvariables (set them in <include> or with --set):\n";
  if (pi.vars.empty()) std::cout << "  (none)\n";
  for (auto& v : pi.vars)
    std::cout << "  " << v.name << " = \"" << v.value << "\"" << at(v.line) << (v.doc.empty() ? "" : "\n      " + v.doc) << "\n";
  std::cout << "\ninputs (connect them with <input name=... from=\"node.port\"/> in the <include>):\n";
  if (pi.inputs.empty()) std::cout << "  (none)\n";
  for (auto& w : pi.inputs) std::cout << "  " << w.name << " : " << w.value << at(w.line) << (w.doc.empty() ? "" : "\n      " + w.doc) << "\n";
  std::cout << "\noutputs (what an includer may read, as <prefix><node>.<port>):\n";
  if (pi.outputs.empty()) std::cout << "  (none)\n";
  for (auto& o : pi.outputs)
    std::cout << "  " << o.name << " = " << o.value << at(o.line) << (o.doc.empty() ? "" : "\n      " + o.doc) << "\n";
  std::cout << "\nnodes:\n";
  for (auto& n : pi.nodes) std::cout << "  " << n.name << " : " << n.value << at(n.line) << "\n";
  if (!pi.includes.empty()) {
    std::cout << "\nincludes:\n";
    for (auto& i : pi.includes)
      std::cout << "  " << i.name << (i.value.empty() ? "" : " prefix " + i.value) << at(i.line)
                << (i.doc.empty() ? "" : "\n      passes " + i.doc) << "\n";
  }
  return 0;
}

int cmd_inspect(const Args& a, const Registry& reg) {
  if (a.target.size() > 4 && a.target.compare(a.target.size() - 4, 4, ".xml") == 0) return inspect_part(a.target);
  const StageInfo* s = reg.find(a.target);
  if (!s) {
    std::cerr << "ctx3d: unknown stage '" << a.target << "'" << did_you_mean(a.target, reg.stage_names()) << "\n";
    print_problems(reg);
    return 1;
  }
  auto& sp = s->spec;
  std::cout << sp.name << " (version " << sp.version << ", plugin " << s->plugin->name << " " << s->plugin->version
            << ")\n  " << sp.doc << "\n  library: " << s->plugin->file << "\n";
  if (!sp.cacheable) std::cout << "  not cacheable\n";
  if (sp.cacheable && !sp.stored) std::cout << "  not stored in the cache: remade from its inputs each run, the nodes after it reused\n";
  std::cout << "\ninputs:\n";
  if (sp.inputs.empty()) std::cout << "  (none: a source)\n";
  for (auto& p : sp.inputs)
    std::cout << "  " << p.name << " : " << p.type << (p.gather ? (p.one_by_one ? "  [gathers every scene, one at a time]" : "  [gathers every scene]") : "  [per scene]")
              << (p.optional ? "  (optional)" : "") << (p.chunks ? "  [may come in chunks]" : "") << "\n      " << p.doc << "\n";
  std::cout << "\noutputs:\n";
  for (auto& p : sp.outputs)
    std::cout << "  " << p.name << " : " << p.type << (p.many ? "  [one per scene]" : "") << (p.optional ? "  (optional)" : "")
              << (p.chunks ? "  [may go in chunks]" : "") << "\n      " << p.doc << "\n";
  std::cout << "\nparameters:\n";
  if (sp.params.empty()) std::cout << "  (none)\n";
  for (auto& p : sp.params) std::cout << param_line(p) << "\n";
  return 0;
}

int cmd_plugins(const Registry& reg) {
  std::size_t w = 5;
  for (auto& n : reg.stage_names()) w = std::max(w, n.size());
  std::cout << std::string("stage") + std::string(w - 5 + 2, ' ') << "plugin (version)  library\n";
  for (auto& n : reg.stage_names()) {
    auto* s = reg.find(n);
    std::cout << n << std::string(w - n.size() + 2, ' ') << s->plugin->name << " (" << s->plugin->version << ")  "
              << s->plugin->file << "\n";
  }
  if (reg.stage_names().empty()) std::cout << "(no stages loaded; plugin folder: " << default_plugin_dir() << ")\n";
  // Port types come from libraries too (the kernel defines none): by defining library.
  std::map<std::string, std::vector<std::string>> by_lib;
  for (auto& t : known_types()) by_lib[type_library(t)].push_back(t);
  if (!by_lib.empty()) std::cout << "\nport types  library\n";
  for (auto& [file, names] : by_lib) {
    std::vector<std::string> sorted = names;
    std::sort(sorted.begin(), sorted.end());
    std::cout << join(sorted, ", ") << "  " << file << "\n";
  }
  for (auto& p : reg.problems()) std::cout << "not loaded: " << p.file << ": " << p.message << "\n";
  return 0;
}

// A word for sh: single-quoted, so nothing in it is expanded.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// ctx3d slurm: the array script (one shard per task), the gather script and submit.sh.
// Every path is absolute: the jobs start in whatever folder Slurm gives them.
int cmd_slurm(const Args& a, const Plan& plan, const std::vector<Variant>& variants) {
  namespace fs = std::filesystem;
  if (a.tasks < 1) {
    std::cerr << "ctx3d: slurm needs --tasks N (the number of shards)\n" << kHelp.at("slurm");
    return 2;
  }
  if (a.no_cache) {
    std::cerr << "ctx3d: slurm: the shards hand their scenes to the gather job through the cache; drop --no-cache\n";
    return 2;
  }
  std::error_code ec;
  auto abs = [](const std::string& p) { return fs::absolute(p).lexically_normal().string(); };
  const std::string exe = fs::read_symlink("/proc/self/exe", ec).string();
  const std::string graph = abs(a.target);
  const std::string cache = abs(a.cache.empty() ? default_cache_dir() : a.cache);
  const std::string out = abs(a.out.empty() ? "runs/" + plan.doc.name : a.out);
  const std::string dir = abs(a.script_dir.empty() ? "slurm/" + plan.doc.name : a.script_dir);
  const std::string cwd = fs::current_path().string();
  if (ec || exe.empty()) {
    std::cerr << "ctx3d: slurm: cannot find this program's own path (/proc/self/exe)\n";
    return 1;
  }
  // #SBATCH lines are not shell words: a path with a space or a '%' (a Slurm file-name
  // pattern) would be cut or rewritten there.
  for (auto& p : {dir, cwd})
    if (p.find_first_of(" \t%\n") != std::string::npos) {
      std::cerr << "ctx3d: slurm: the folder '" << p << "' holds a space or '%', which #SBATCH lines cannot carry\n";
      return 2;
    }
  fs::create_directories(dir + "/logs");
  std::string common;
  for (auto& p : a.plugin_paths) common += " --plugin-path " + sh_quote(abs(p));
  for (auto& [k, v] : a.ov.vars) common += " --set " + sh_quote(k + "=" + v);
  for (auto& [k, v] : a.ov.params) common += " --set " + sh_quote(k + "=" + v);
  if (a.seed >= 0) common += " --seed " + std::to_string(a.seed);
  common += " --cache " + sh_quote(cache) + " --jobs \"${SLURM_CPUS_PER_TASK:-" + std::to_string(a.cpus) + "}\" --no-progress";
  auto header = [&](const std::string& name, const std::string& log) {
    std::string h = "#!/bin/sh\n";
    h += "#SBATCH --job-name=" + name + "\n";
    h += "#SBATCH --output=" + dir + "/logs/" + log + "\n";
    h += "#SBATCH --chdir=" + cwd + "\n";  // where ctx3d slurm ran: relative --set values mean the same
    h += "#SBATCH --cpus-per-task=" + std::to_string(a.cpus) + "\n";
    if (!a.partition.empty()) h += "#SBATCH --partition=" + a.partition + "\n";
    if (!a.time_limit.empty()) h += "#SBATCH --time=" + a.time_limit + "\n";
    if (!a.mem.empty()) h += "#SBATCH --mem=" + a.mem + "\n";
    for (auto& x : a.sbatch_extra) h += "#SBATCH " + x + "\n";
    return h;
  };
  const std::string name = "ctx3d-" + plan.doc.name;
  std::string array = header(name + "-shards", "shard-%a.log");
  array += "#SBATCH --array=0-" + std::to_string(a.tasks - 1) + "\n";
  array += "# Written by ctx3d slurm: shard $SLURM_ARRAY_TASK_ID of " + std::to_string(a.tasks) +
           " computes its scenes into the shared cache.\n";
  array += "exec " + sh_quote(exe) + " run " + sh_quote(graph) + " --shard \"$SLURM_ARRAY_TASK_ID/" +
           std::to_string(a.tasks) + "\" --out " + sh_quote(out + ".shards") + "/\"shard-$SLURM_ARRAY_TASK_ID\"" + common + "\n";
  // A sweep: its variants' nodes need every scene, so they would all run in the gather; a
  // second array shares them out, after the scenes are in the cache.
  const int vtasks = variants.size() > 1 ? std::min<int>(a.tasks, static_cast<int>(variants.size())) : 0;
  std::string varray;
  if (vtasks > 0) {
    varray = header(name + "-variants", "variants-%a.log");
    varray += "#SBATCH --array=0-" + std::to_string(vtasks - 1) + "\n";
    varray += "# Written by ctx3d slurm: task $SLURM_ARRAY_TASK_ID of " + std::to_string(vtasks) + " computes variants " +
              "$SLURM_ARRAY_TASK_ID, +" + std::to_string(vtasks) + ", ... of " + std::to_string(variants.size()) +
              " into the shared cache, reusing the scenes the shards stored.\n";
    varray += "exec " + sh_quote(exe) + " run " + sh_quote(graph) + " --shard \"$SLURM_ARRAY_TASK_ID/" +
              std::to_string(vtasks) + "\" --shard-by variant --out " + sh_quote(out + ".shards") +
              "/\"variants-$SLURM_ARRAY_TASK_ID\"" + common + "\n";
  }
  std::string gather = header(name + "-gather", "gather.log");
  gather += "# Written by ctx3d slurm: runs the graph again; every shard's scenes are reused from the cache.\n";
  gather += "exec " + sh_quote(exe) + " run " + sh_quote(graph) + " --out " + sh_quote(out) + common + "\n";
  std::string submit = "#!/bin/sh\n# Written by ctx3d slurm: submits the shards, then the gather once every shard succeeded.\nset -e\n";
  submit += "array=$(sbatch --parsable " + sh_quote(dir + "/array.sbatch") + ")\n";
  submit += "array=${array%%;*}\n";
  if (vtasks > 0) {
    submit += "variants=$(sbatch --parsable --dependency=afterok:$array --kill-on-invalid-dep=yes " +
              sh_quote(dir + "/variants.sbatch") + ")\n";
    submit += "variants=${variants%%;*}\n";
  }
  // The gather waits for the variants (which waited for the shards), or for the shards.
  submit += std::string("after=") + (vtasks > 0 ? "$variants" : "$array") + "\n";
  // Cancelled, not left pending forever, when a shard fails.
  submit += "gather=$(sbatch --parsable --dependency=afterok:$after --kill-on-invalid-dep=yes " +
            sh_quote(dir + "/gather.sbatch") + ")\n";
  submit += "gather=${gather%%;*}\n";
  submit += "echo \"submitted: shards $array (" + std::to_string(a.tasks) + " tasks), " +
            (vtasks > 0 ? "variants $variants (" + std::to_string(vtasks) + " tasks), " : std::string()) +
            "gather $gather; results in\" " +
            sh_quote(out) + "\n";
  write_file_atomic(dir + "/array.sbatch", array);
  write_file_atomic(dir + "/gather.sbatch", gather);
  if (vtasks > 0) write_file_atomic(dir + "/variants.sbatch", varray);
  else fs::remove(dir + "/variants.sbatch", ec);  // a graph that lost its sweep
  write_file_atomic(dir + "/submit.sh", submit);
  for (auto f : {"/array.sbatch", "/gather.sbatch", "/submit.sh", "/variants.sbatch"})
    if (fs::exists(dir + f))
      fs::permissions(dir + f, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec, fs::perm_options::add);
  std::cout << "ctx3d: " << a.tasks << " shards of " << plan.doc.name << " into the cache " << cache << "\n";
  if (vtasks > 0)
    std::cout << "ctx3d: then " << vtasks << " tasks share out its " << variants.size() << " sweep variants\n";
  std::cout << "scripts: " << dir << "/array.sbatch, " << (vtasks > 0 ? dir + "/variants.sbatch, " : "") << dir
            << "/gather.sbatch\n"
            << "submit: sh " << dir << "/submit.sh\n";
  return 0;
}

std::string command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

}  // namespace

// `ctx3d X ...` for a command the kernel does not know runs the program ctx3d-X beside this
// executable (git's scheme), so a tool that needs a viewer links it, not the kernel.
int run_tool(const std::string& command, int argc, char** argv) {
  std::error_code ec;
  auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return -1;
  auto tool = self.parent_path() / ("ctx3d-" + command);
  if (!std::filesystem::exists(tool)) return -1;
  std::vector<char*> args{const_cast<char*>(tool.c_str())};
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  execv(tool.c_str(), args.data());
  std::cerr << "ctx3d: cannot run " << tool << ": " << std::strerror(errno) << "\n";
  return 1;
}

int main(int argc, char** argv) {
  if (argc > 1 && argv[1][0] != '-' && !kHelp.count(argv[1]) && std::strcmp(argv[1], "help") != 0 &&
      std::strcmp(argv[1], "version") != 0) {
    int rc = run_tool(argv[1], argc, argv);
    if (rc >= 0) return rc;
    if (std::strcmp(argv[1], "annotate") == 0) {
      std::cerr << "ctx3d: annotate needs the program ctx3d-annotate beside ctx3d (built with PCL's viewer)\n";
      return 1;
    }
  }
  Args a = parse_args(argc, argv);
  if (a.command.empty() || a.command == "help") {
    std::cout << kUsage;
    return a.help || a.command == "help" ? 0 : 2;
  }
  if (a.command == "--version" || a.command == "version") {
    std::cout << "ctx3d " << CTX3D_VERSION << "\n" << kernel_fingerprint() << "\n";
    return 0;
  }
  auto h = kHelp.find(a.command);
  if (h == kHelp.end()) {
    std::vector<std::string> cmds;
    for (auto& kv : kHelp) cmds.push_back(kv.first);
    cmds.push_back("annotate");
    std::cerr << "ctx3d: unknown command '" << a.command << "'" << did_you_mean(a.command, cmds) << "\n" << kUsage;
    return 2;
  }
  if (a.help) {
    std::cout << h->second;
    return 0;
  }
  if (!a.errors.empty()) {
    for (auto& e : a.errors) std::cerr << "ctx3d: " << e << "\n";
    std::cerr << h->second;
    return 2;
  }
  if (a.command == "synthesize") {  // a fixed graph: the kernel knows nothing of rooms
    if (!a.target.empty()) {
      std::cerr << "ctx3d: synthesize takes no graph (set its variables with --set)\n" << h->second;
      return 2;
    }
    a.target = graph_dir() + "/synthesize.xml";
    if (a.out.empty()) a.out = "synthetic";
    a.command = "run";
  }
  bool query = a.command == "query";
  if (query) {  // a fixed graph; its flags become graph variables
    std::error_code ec;
    if (a.target.empty()) {
      std::cerr << "ctx3d: query needs a scene file (.pcd or .ply)\n" << h->second;
      return 2;
    }
    if (!std::filesystem::exists(a.target, ec)) {
      std::cerr << "ctx3d: query: scene file '" << a.target << "' does not exist\n";
      return 1;
    }
    if (std::filesystem::is_directory(a.target, ec)) {
      std::cerr << "ctx3d: query: '" << a.target << "' is a folder; give one scene file\n";
      return 1;
    }
    if (!a.query.count("model") || a.query["model"].empty()) {
      std::cerr << "ctx3d: query needs --model FILE (a model.ctx3d written by graphs/train_context.xml)\n" << h->second;
      return 2;
    }
    if (!std::filesystem::is_regular_file(a.query["model"], ec)) {
      std::cerr << "ctx3d: query: model file '" << a.query["model"] << "' does not exist\n";
      return 1;
    }
    if (a.query.count("top")) {
      auto& v = a.query["top"];
      std::size_t used = 0;
      long long k = 0;
      try { k = std::stoll(v, &used); } catch (...) { used = 0; }
      if (used != v.size() || k < 1) {
        std::cerr << "ctx3d: query: --top needs a whole number of at least 1, got '" << v << "'\n";
        return 2;
      }
    }
    if (a.query.count("object_size")) {
      auto& v = a.query["object_size"];
      std::size_t used = 0;
      double d = 0;
      try { d = std::stod(v, &used); } catch (...) { used = 0; }
      if (used != v.size() || !(d > 0)) {
        std::cerr << "ctx3d: query: --object-size needs a length in metres above 0, got '" << v << "'\n";
        return 2;
      }
    }
    if (a.query.count("reference") && a.query["reference"] != "floor" && a.query["reference"] != "support") {
      std::cerr << "ctx3d: query: --reference is floor or support, got '" << a.query["reference"] << "'\n";
      return 2;
    }
    // Absolute paths: the graph's relative paths would be read against its own folder.
    a.query["scene"] = std::filesystem::absolute(a.target).lexically_normal().string();
    a.query["model"] = std::filesystem::absolute(a.query["model"]).lexically_normal().string();
    for (auto& [var, val] : a.query) a.ov.vars[var] = val;
    a.target = graph_dir() + "/query.xml";
    a.command = "run";
  }
  if (a.command == "report") {
    if (a.target.empty()) {
      std::cerr << h->second;
      return 2;
    }
    try {
      std::cout << "report: " << write_report(a.target, a.dot_out) << "\n";
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "ctx3d: report: " << e.what() << "\n";
      return 1;
    }
  }
  Registry reg;
  load_plugins(reg, a);
  if (a.command == "plugins") return cmd_plugins(reg);
  if (a.target.empty()) {
    std::cerr << h->second;
    return 2;
  }
  if (a.command == "inspect") return cmd_inspect(a, reg);

  Plan plan;
  if (!make_plan(a, reg, plan)) return 1;
  auto variants = expand_sweep(plan);  // a sweep's variants share every node no swept parameter reaches
  if (a.command == "validate") {
    // A graph whose input files are missing would fail on its first scene: not valid.
    auto missing = check_input_paths(plan);
    for (auto& d : missing) std::cerr << d.str() << "\n";
    if (!missing.empty()) {
      std::cerr << a.target << ": " << missing.size() << " missing input file" << (missing.size() == 1 ? "" : "s") << "\n";
      return 1;
    }
    if (a.print) std::cout << to_text(plan);
    std::cout << a.target << ": valid (" << plan.nodes.size() << " nodes)\n";
    return 0;
  }
  if (a.command == "slurm") return cmd_slurm(a, plan, variants);
  if (a.command == "dot") {
    auto dot = to_dot(plan);
    if (a.dot_out.empty()) {
      std::cout << dot;
    } else {
      write_file_atomic(a.dot_out, dot);
      std::cout << a.dot_out << "\n";
    }
    return 0;
  }
  // run
  RunOptions opt;
  opt.out_dir = a.out.empty() ? "runs/" + plan.doc.name : a.out;
  if (a.out.empty() && a.shard_count > 0)  // shards of one graph must not share a run folder
    opt.out_dir += ".shard-" + std::to_string(a.shard_index) + "-of-" + std::to_string(a.shard_count) +
                   (a.shard_by_variant ? "-by-variant" : "");
  opt.shard_index = a.shard_index;
  opt.shard_count = a.shard_count;
  opt.shard_by_variant = a.shard_by_variant;
  opt.jobs = a.jobs;
  opt.cache_dir = a.cache;
  opt.use_cache = !a.no_cache;
  opt.stream = !a.no_stream;
  opt.spill = !a.no_spill;
  opt.window = a.window;
  opt.chunk_rows = static_cast<std::size_t>(std::max(0LL, a.chunk_rows));
  opt.progress = a.progress;
  opt.command_line = command_line(argc, argv);
  opt.overrides = a.ov;
  opt.variants = variants;
  if (variants.size() > 1) std::cerr << "ctx3d: sweep of " << variants.size() << " variants\n";
  if (a.explain) {
    for (auto& line : explain_plan(plan, opt)) std::cout << line << "\n";
    return 0;
  }
  auto res = run_plan(plan, opt);
  if (!res.ok) {
    std::cerr << "ctx3d: run failed: " << res.error << "\n";
    return 1;
  }
  if (query) {  // the files a robot (or a person) wants, found rather than guessed from the scene id
    for (auto folder : {"proposals", "pictures"}) {
      std::error_code ec;
      std::vector<std::string> files;
      for (auto& e : fs::directory_iterator(fs::path(res.out_dir) / folder, ec)) files.push_back(e.path().string());
      std::sort(files.begin(), files.end());
      for (auto& f : files) std::cout << (folder == std::string("proposals") ? "proposals: " : "picture: ") << f << "\n";
    }
  }
  std::cout << "results: " << res.out_dir << "\n";
  return 0;
}
