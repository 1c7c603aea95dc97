// The object-centres file of scene.annotate and `ctx3d annotate`: one
// "x y z class radius" per line, '#' starts a comment, the class may contain spaces
// ("trash bin"). One parser for the stage that reads it and the tool that writes it.
#pragma once

#include <cstdio>
#include <istream>
#include <sstream>
#include <string>
#include <vector>

#include "ctx3d/data.hpp"

namespace ctx3d::centres {

struct Centre {
  double x = 0, y = 0, z = 0, radius = 0;
  std::string cls;
  int line = 0;  // 1-based line in the file it came from
};

// Throws Error("FILE:LINE: expected 'x y z class radius'") on a malformed line.
inline std::vector<Centre> parse(std::istream& in, const std::string& file) {
  std::vector<Centre> out;
  std::string line;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    if (auto h = line.find('#'); h != std::string::npos) line = line.substr(0, h);
    std::vector<std::string> words;
    std::istringstream ss(line);
    for (std::string w; ss >> w;) words.push_back(w);
    if (words.empty()) continue;
    Centre c;
    c.line = lineno;
    bool ok = words.size() >= 5;
    auto number = [&](const std::string& w, double& v) {
      try {
        std::size_t used = 0;
        v = std::stod(w, &used);
        return used == w.size();
      } catch (...) {
        return false;
      }
    };
    ok = ok && number(words[0], c.x) && number(words[1], c.y) && number(words[2], c.z) &&
         number(words.back(), c.radius) && c.radius >= 0;
    for (std::size_t k = 3; ok && k + 1 < words.size(); ++k) c.cls += (c.cls.empty() ? "" : " ") + words[k];
    if (!ok || c.cls.empty()) throw Error(file + ":" + std::to_string(lineno) + ": expected 'x y z class radius'");
    out.push_back(c);
  }
  return out;
}

inline std::string format(const std::vector<Centre>& cs) {
  std::string s = "# x y z class radius (m), written by ctx3d annotate\n";
  char buf[128];
  for (auto& c : cs) {
    std::snprintf(buf, sizeof buf, "%.5f %.5f %.5f ", c.x, c.y, c.z);
    s += buf + c.cls;
    std::snprintf(buf, sizeof buf, " %.4g\n", c.radius);
    s += buf;
  }
  return s;
}

}  // namespace ctx3d::centres
