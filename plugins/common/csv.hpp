// Minimal CSV reading for the small knowledge-base tables (no quoting beyond "...", no
// embedded newlines): enough for the SUN RGB-D statistics and ctx3d's own kb.csv.
#pragma once

#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "ctx3d/data.hpp"
#include "ctx3d/kernel/util.hpp"

namespace ctx3d::csv {

// The kernel's CSV split, each cell trimmed of blanks.
inline std::vector<std::string> split(const std::string& line) {
  auto out = split_csv_line(line);
  for (auto& s : out) {
    auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
    s = b == std::string::npos ? "" : s.substr(b, e - b + 1);
  }
  return out;
}

struct File {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // source line of each row, for messages
  int column(const std::string& name) const {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return static_cast<int>(k);
    std::string have;
    for (auto& h : header) have += (have.empty() ? "" : ", ") + h;
    throw Error(path + ": no column '" + name + "' (columns: " + have + ")");
  }
};

// Reads a CSV with a header row; lines starting with '#' and blank lines are skipped.
inline File read(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open");
  File f;
  f.path = path;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line == "\r" || line[0] == '#') continue;
    auto cells = split(line);
    if (f.header.empty()) {
      f.header = cells;
      continue;
    }
    if (cells.size() != f.header.size())
      throw Error(path + ":" + std::to_string(n) + ": " + std::to_string(cells.size()) + " cells, the header has " +
                  std::to_string(f.header.size()));
    f.rows.push_back(std::move(cells));
    f.lines.push_back(n);
  }
  if (f.header.empty()) throw Error(path + ": empty file (no header row)");
  return f;
}

inline double number(const File& f, std::size_t row, int col) {
  const auto& s = f.rows[row][col];
  try {
    std::size_t used = 0;
    double v = std::stod(s, &used);
    if (used == s.size()) return v;
  } catch (...) {
  }
  throw Error(f.path + ":" + std::to_string(f.lines[row]) + ": column '" + f.header[col] + "' is not a number: '" + s + "'");
}

}  // namespace ctx3d::csv
