// ctx3d report RUN_DIR — one self-contained HTML page for a run folder: the graph, its
// parameters, per-stage timings, the metrics, every picture (PNG/SVG, embedded) and the
// small CSV tables (a sweep's table first, its best variant marked). The kernel knows only
// files and the manifest here; what the pictures show is the stages' business.
#include "ctx3d/kernel/report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <boost/archive/iterators/base64_from_binary.hpp>
#include <boost/archive/iterators/transform_width.hpp>
#include <nlohmann/json.hpp>

#include "ctx3d/kernel/util.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace ctx3d {
namespace {

std::string esc(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string base64(const std::string& bytes) {
  using namespace boost::archive::iterators;
  using It = base64_from_binary<transform_width<std::string::const_iterator, 6, 8>>;
  std::string out(It(bytes.begin()), It(bytes.end()));
  out.append((3 - bytes.size() % 3) % 3, '=');
  return out;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream o;
  if (v != 0 && (std::fabs(v) < 1e-3 || std::fabs(v) >= 1e6)) o.precision(3), o << std::scientific << v;
  else o.precision(4), o << v;
  return o.str();
}

std::string json_cell(const json& v) {
  if (v.is_number()) return num(v.get<double>());
  if (v.is_string()) return esc(v.get<std::string>());
  return esc(v.dump());
}

// A CSV file as a sortable table; rows marked "best" are highlighted.
std::string csv_table(const std::string& path, std::size_t max_rows) {
  std::ifstream in(path);
  std::string line, html = "<table class=\"sortable\">";
  std::size_t n = 0;
  bool header = true;
  int best_col = -1;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    auto cells = split_csv_line(line);
    if (header) {
      html += "<thead><tr>";
      for (std::size_t k = 0; k < cells.size(); ++k) {
        if (cells[k] == "best") best_col = static_cast<int>(k);
        html += "<th>" + esc(cells[k]) + "</th>";
      }
      html += "</tr></thead><tbody>";
      header = false;
      continue;
    }
    if (++n > max_rows) continue;
    bool best = best_col >= 0 && best_col < static_cast<int>(cells.size()) && cells[best_col] == "best";
    html += best ? "<tr class=\"best\">" : "<tr>";
    for (auto& c : cells) html += "<td>" + esc(c) + "</td>";
    html += "</tr>";
  }
  html += "</tbody></table>";
  if (n > max_rows) html += "<p class=\"note\">" + std::to_string(n - max_rows) + " more rows in the file.</p>";
  return html;
}

// Horizontal bars of each node's time, as inline SVG. With CPU times in the manifest
// (cpu_s, cores_used) a bar is the node's wall time and its dark part the share of the run's
// cores it kept busy (cores_used / jobs), so a stage that leaves cores idle shows a pale
// tail; without them (older manifests) a bar is the time inside Stage::run.
std::string timing_svg(const json& nodes, int jobs) {
  bool cpu = !nodes.empty();
  for (auto& n : nodes) cpu = cpu && n.contains("cpu_s");
  const char* key = cpu ? "wall_s" : "run_s";
  jobs = std::max(1, jobs);
  double mx = 1e-9;
  for (auto& n : nodes) mx = std::max(mx, n.value(key, 0.0));
  int row = 18, w = 860, label = 220, text = 190;
  std::ostringstream o;
  o << "<svg class=\"timing\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << row * nodes.size() + 24
    << "\" role=\"img\" aria-label=\"" << (cpu ? "wall time and cores used per node" : "run time per node") << "\">";
  int y = 4;
  for (auto& n : nodes) {
    double t = n.value(key, 0.0);
    double bw = (w - label - text) * t / mx;
    std::string status = n.value("status", "");
    o << "<text x=\"" << label - 6 << "\" y=\"" << y + 12 << "\" text-anchor=\"end\" font-size=\"12\">"
      << esc(n.value("id", "")) << "</text>";
    std::string fill = status == "reused" ? "#9bb" : status == "deferred" ? "#ccc" : "#37a";
    std::string note = status == "reused" ? " (cached)" : status == "deferred" ? " (left to the gather run)" : "";
    // (Below 50 ms the sampled helper CPU makes the ratio meaningless: no fill, no ratio.)
    if (cpu && status != "reused" && n.value("wall_s", 0.0) >= 0.05) {
      double cores = n.value("cores_used", 0.0), busy = std::min(1.0, std::max(0.0, cores / jobs));
      o << "<rect x=\"" << label << "\" y=\"" << y + 2 << "\" width=\"" << std::max(1.0, bw) << "\" height=\"" << row - 5
        << "\" fill=\"#cde\"><title>idle cores</title></rect>";
      o << "<rect x=\"" << label << "\" y=\"" << y + 2 << "\" width=\"" << std::max(1.0, bw * busy) << "\" height=\""
        << row - 5 << "\" fill=\"" << fill << "\"><title>" << num(n.value("cpu_s", 0.0)) << " s CPU</title></rect>";
      std::ostringstream c;
      c.precision(2);
      c << std::fixed << cores;
      note = ", " + c.str() + " of " + std::to_string(jobs) + " cores";
    } else {
      o << "<rect x=\"" << label << "\" y=\"" << y + 2 << "\" width=\"" << std::max(1.0, bw) << "\" height=\"" << row - 5
        << "\" fill=\"" << fill << "\"/>";
    }
    o << "<text x=\"" << label + bw + 4 << "\" y=\"" << y + 12 << "\" font-size=\"11\">" << num(t) << " s" << note
      << "</text>";
    y += row;
  }
  o << "</svg>";
  return o.str();
}

const char* kStyle = R"(
body{font-family:sans-serif;margin:24px;max-width:1400px;color:#222}
h1{margin-bottom:4px} h2{border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:32px}
table{border-collapse:collapse;margin:8px 0;font-size:13px} th,td{border:1px solid #ccc;padding:3px 7px;text-align:left}
th{background:#eef;cursor:pointer} tr.best td{background:#dfd;font-weight:bold}
.meta td:first-child{font-weight:bold} .note{color:#666;font-size:12px}
figure{display:inline-block;margin:8px;vertical-align:top} figure img{max-width:660px;border:1px solid #ddd}
figcaption{font-size:12px;color:#444} pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}
.failed{color:#b00} details{margin:6px 0}
)";

// Sorts a table by a clicked header; marks the page ready (the tests look for it).
const char* kScript = R"(
document.querySelectorAll('table.sortable th').forEach(function(th){
  th.addEventListener('click',function(){
    var table=th.closest('table'),body=table.tBodies[0],col=Array.prototype.indexOf.call(th.parentNode.children,th);
    var rows=Array.prototype.slice.call(body.rows),asc=th.dataset.asc!=='1';
    rows.sort(function(a,b){var x=a.cells[col].textContent,y=b.cells[col].textContent,nx=parseFloat(x),ny=parseFloat(y);
      var c=(!isNaN(nx)&&!isNaN(ny))?nx-ny:x.localeCompare(y);return asc?c:-c;});
    rows.forEach(function(r){body.appendChild(r);});th.dataset.asc=asc?'1':'0';});
});
document.body.setAttribute('data-report-ready','1');
)";

}  // namespace

std::string write_report(const std::string& run_dir, const std::string& out_file) {
  fs::path dir(run_dir);
  auto manifest_path = dir / "manifest.json";
  if (!fs::exists(manifest_path))
    throw Error(run_dir + ": no manifest.json (is this a ctx3d run folder? a run that is still going is named *.incomplete)");
  json m;
  try {
    m = json::parse(read_text_file(manifest_path.string()));
  } catch (const json::exception& e) {
    throw Error(manifest_path.string() + ": not valid JSON: " + e.what());
  }
  std::string name = m["graph"].value("name", "run");
  std::ostringstream h;
  h << "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ctx3d report: " << esc(name)
    << "</title><style>" << kStyle << "</style></head><body>";
  std::string status = m.value("status", "?");
  h << "<h1>ctx3d run: " << esc(name) << "</h1>";
  h << "<table class=\"meta\">";
  auto meta = [&](const std::string& k, const std::string& v) { h << "<tr><td>" << k << "</td><td>" << v << "</td></tr>"; };
  meta("status", status == "complete" ? "complete" : "<span class=\"failed\">" + esc(status) + "</span>");
  meta("graph", esc(m["graph"].value("file", "")));
  meta("command", esc(m.value("command", "")));
  meta("started", esc(m.value("started", "")));
  meta("wall time", num(m.value("wall_s", 0.0)) + " s");
  meta("jobs, seed", esc(m["jobs"].dump() + ", " + m["seed"].dump()));
  meta("ctx3d", esc(m.value("ctx3d_version", "")));
  h << "</table>";

  // Sweep first: it is what a sweep's reader came for.
  if (fs::exists(dir / "sweep.csv")) {
    h << "<h2>Sweep</h2><p class=\"note\">One row per variant; the best by the graph's objective is marked.</p>";
    h << csv_table((dir / "sweep.csv").string(), 1000);
  }

  // Then the evidence: every "*competitors.csv" an evaluator wrote (the model beside the
  // rankings that need no context, with paired differences), with the verdict and any
  // calibration note of its metrics file. A claim counts only beside this table.
  {
    std::vector<fs::path> comp;
    for (auto& e : fs::directory_iterator(dir)) {
      auto f = e.path().filename().string();
      if (e.is_regular_file() && f.size() >= 15 && f.compare(f.size() - 15, 15, "competitors.csv") == 0) comp.push_back(e.path());
    }
    std::sort(comp.begin(), comp.end());
    if (!comp.empty())
      h << "<h2>Model vs competitors</h2><p class=\"note\">Each row ranks the same candidates; 'model - it' is the paired "
           "difference over bootstrap resamples of scenes (95% interval). The random row is an expected value, not a run.</p>";
    for (auto& c : comp) {
      std::string prefix = c.filename().string().substr(0, c.filename().string().size() - 15);
      h << "<h3>" << esc(prefix.empty() ? "held-out scenes" : prefix) << "</h3>";
      auto mj = dir / (prefix + "metrics.json");
      if (fs::exists(mj)) {
        try {
          auto j = json::parse(read_text_file(mj.string()));
          if (j.contains("verdict")) h << "<p><b>" << esc(j["verdict"].get<std::string>()) << "</b></p>";
          if (j.contains("calibration") && j["calibration"].contains("note"))
            h << "<p class=\"failed\">" << esc(j["calibration"]["note"].get<std::string>()) << "</p>";
        } catch (const json::exception&) {
        }
      }
      h << csv_table(c.string(), 100);
    }
  }

  // Metrics: gathered results (one value set per node) first, open; per-scene and long
  // tables folded away.
  const json& nodes = m["nodes"];
  std::ostringstream summary, detail;
  for (auto& n : nodes) {
    const json& mt = n["metrics"];
    if (!mt.is_object() || mt.empty()) continue;
    bool single = mt.size() == 1 && mt.contains("_");
    bool open = single && mt["_"].size() <= 60;
    std::ostringstream t;
    if (single) {
      t << "<table class=\"sortable\"><thead><tr><th>metric</th><th>value</th></tr></thead><tbody>";
      for (auto& [k, v] : mt["_"].items()) t << "<tr><td>" << esc(k) << "</td><td>" << json_cell(v) << "</td></tr>";
      t << "</tbody></table>";
    } else {  // per scene: a row per scene, a column per metric
      std::vector<std::string> cols;
      for (auto& [scene, vals] : mt.items())
        for (auto& [k, v] : vals.items())
          if (std::find(cols.begin(), cols.end(), k) == cols.end()) cols.push_back(k);
      t << "<table class=\"sortable\"><thead><tr><th>scene</th>";
      for (auto& c : cols) t << "<th>" << esc(c) << "</th>";
      t << "</tr></thead><tbody>";
      for (auto& [scene, vals] : mt.items()) {
        t << "<tr><td>" << esc(scene) << "</td>";
        for (auto& c : cols) t << "<td>" << (vals.contains(c) ? json_cell(vals[c]) : "") << "</td>";
        t << "</tr>";
      }
      t << "</tbody></table>";
    }
    std::string title = esc(n.value("id", "")) + " <span class=\"note\">(" + esc(n.value("stage", "")) + ")</span>";
    if (open) summary << "<h3>" << title << "</h3>" << t.str();
    else detail << "<details><summary>" << title << "</summary>" << t.str() << "</details>";
  }

  // Pictures and tables written by the stages.
  std::vector<fs::path> plots, pictures, tables;
  for (auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    auto ext = e.path().extension().string();
    bool plot = fs::relative(e.path(), dir).string().rfind("plots", 0) == 0;
    if (ext == ".png" || ext == ".svg") (plot ? plots : pictures).push_back(e.path());
    auto fname = e.path().filename().string();
    bool competitors = fname.size() >= 15 && fname.compare(fname.size() - 15, 15, "competitors.csv") == 0;
    if (ext == ".csv" && fname != "sweep.csv" && !(competitors && e.path().parent_path() == dir)) tables.push_back(e.path());
  }
  std::sort(plots.begin(), plots.end());
  std::sort(pictures.begin(), pictures.end());
  std::sort(tables.begin(), tables.end());
  auto figures = [&](const std::vector<fs::path>& list, std::size_t max) {
    std::size_t shown = 0, skipped = 0;
    for (auto& p : list) {
      // A PNG with an SVG twin (the plots write both): show the SVG once.
      if (p.extension() == ".png" && fs::exists(fs::path(p).replace_extension(".svg"))) continue;
      if (shown >= max) {
        ++skipped;
        continue;
      }
      ++shown;
      std::string mime = p.extension() == ".png" ? "image/png" : "image/svg+xml";
      auto rel = fs::relative(p, dir).string();
      h << "<figure><img alt=\"" << esc(rel) << "\" src=\"data:" << mime << ";base64," << base64(read_text_file(p.string()))
        << "\"><figcaption>" << esc(rel) << "</figcaption></figure>";
    }
    if (skipped) h << "<p class=\"note\">" << skipped << " more pictures in the run folder.</p>";
  };
  if (!plots.empty()) {
    h << "<h2>Plots</h2>";
    figures(plots, 40);
  }
  h << "<h2>Metrics</h2>" << (summary.str().empty() ? "<p class=\"note\">No node reported metrics.</p>" : summary.str());
  h << "<h2>Pictures</h2>";
  if (pictures.empty()) h << "<p class=\"note\">The run wrote no pictures.</p>";
  figures(pictures, 80);
  if (!detail.str().empty()) h << "<h2>Per-scene metrics</h2>" << detail.str();

  if (!tables.empty()) {
    h << "<h2>Tables</h2>";
    for (auto& p : tables) {
      auto rel = fs::relative(p, dir).string();
      bool small = fs::file_size(p) < 4000;
      h << "<details" << (small ? " open" : "") << "><summary>" << esc(rel) << "</summary>" << csv_table(p.string(), 200)
        << "</details>";
    }
  }

  // Timings and parameters.
  int jobs = m.contains("jobs") && m["jobs"].is_number() ? m["jobs"].get<int>() : 1;
  h << "<h2>Stages</h2>";
  if (m.contains("cpu_s"))
    h << "<p class=\"note\">Bars: wall time per node; the dark part is the share of the " << jobs
      << " cores it kept busy (CPU time / wall time / jobs), the pale part idle cores. The run used " << num(m.value("cpu_s", 0.0))
      << " s of CPU in " << num(m.value("wall_s", 0.0)) << " s (" << num(m.value("cores_used", 0.0)) << " cores).</p>";
  h << timing_svg(nodes, jobs);
  h << "<table class=\"sortable\"><thead><tr><th>node</th><th>stage</th><th>status</th><th>items</th><th>run s</th>"
       "<th>wall s</th><th>CPU s</th><th>cores used</th><th>peak RSS MiB</th><th>warnings</th></tr></thead><tbody>";
  for (auto& n : nodes) {
    h << "<tr><td>" << esc(n.value("id", "")) << "</td><td>" << esc(n.value("stage", "")) << "</td><td>"
      << esc(n.value("status", "")) << "</td><td>" << json_cell(n.value("items", json(0))) << "</td><td>"
      << num(n.value("run_s", 0.0)) << "</td><td>" << num(n.value("wall_s", 0.0)) << "</td><td>"
      << (n.contains("cpu_s") ? num(n.value("cpu_s", 0.0)) : "–") << "</td><td>"
      << (n.contains("cores_used") ? num(n.value("cores_used", 0.0)) : "–") << "</td><td>"
      << num(n.value("peak_rss_mb", 0.0)) << "</td><td>" << (n.contains("warnings") ? n["warnings"].size() : 0) << "</td></tr>";
  }
  h << "</tbody></table>";
  for (auto& n : nodes) {
    h << "<details><summary>" << esc(n.value("id", "")) << ": parameters";
    if (n.contains("warnings") && !n["warnings"].empty()) h << " and warnings";
    h << "</summary><table><tbody>";
    const json params = n.value("params", json::object());  // (a stage may have none: no key)
    for (auto& [k, v] : params.items()) h << "<tr><td>" << esc(k) << "</td><td>" << json_cell(v) << "</td></tr>";
    h << "</tbody></table>";
    if (n.contains("warnings"))
      for (auto& w : n["warnings"]) h << "<p class=\"note\">warning: " << json_cell(w) << "</p>";
    h << "</details>";
  }

  h << "<h2>Graph</h2>";
  for (auto& s : m["graph"]["sources"])
    h << "<details><summary>" << esc(s.value("path", "")) << "</summary><pre>" << esc(s.value("text", "")) << "</pre></details>";
  h << "<script>" << kScript << "</script></body></html>\n";

  std::string out = out_file.empty() ? (dir / "report.html").string() : out_file;
  write_file_atomic(out, h.str());
  return out;
}

}  // namespace ctx3d
