// Class and place synonyms (graphs/labels/classes.csv, places.csv): what a dataset calls
// a class or a room type -> the name ctx3d's graphs use, so object_class="trash bin"
// finds ScanNet's "trash can", "garbagebin" and S3DIS's or SUN RGB-D's names alike.
// Rows are (dataset, dataset name, ctx3d name); dataset "*" applies to every dataset,
// and a dataset's own row wins over "*".
#pragma once

#include <cctype>
#include <map>
#include <string>
#include <utility>

#include "csv.hpp"

namespace ctx3d {

class LabelMap {
 public:
  // Case folded; '_', '-', '/' and runs of blanks become one space; trimmed.
  static std::string fold(const std::string& s) {
    std::string out;
    bool space = false;
    for (unsigned char c : s) {
      if (c == '_' || c == '-' || c == '/' || std::isspace(c)) {
        space = !out.empty();
        continue;
      }
      if (space) out += ' ';
      space = false;
      out += static_cast<char>(std::tolower(c));
    }
    return out;
  }

  // Reads a map with columns dataset, <from>, <to> (e.g. dataset_class, ctx3d_class).
  void read(const std::string& path, const std::string& from, const std::string& to) {
    auto f = csv::read(path);
    int cd = f.column("dataset"), cf = f.column(from), ct = f.column(to);
    for (std::size_t r = 0; r < f.rows.size(); ++r) {
      auto& row = f.rows[r];
      auto cell = [&](int c) -> const std::string& {
        if (c >= static_cast<int>(row.size()))
          throw Error(path + ":" + std::to_string(f.lines[r]) + ": expected " + std::to_string(f.header.size()) + " cells");
        return row[c];
      };
      if (fold(cell(ct)).empty())
        throw Error(path + ":" + std::to_string(f.lines[r]) + ": empty " + to);
      rows_[{fold(cell(cd)), fold(cell(cf))}] = cell(ct);
    }
    path_ = path;
  }

  bool empty() const { return rows_.empty(); }
  const std::string& path() const { return path_; }
  std::size_t size() const { return rows_.size(); }

  // The ctx3d name of `name` in `dataset`, or "" when the map has no row for it.
  std::string lookup(const std::string& dataset, const std::string& name) const {
    auto n = fold(name);
    auto it = rows_.find({fold(dataset), n});
    if (it == rows_.end()) it = rows_.find({"*", n});
    return it == rows_.end() ? std::string() : it->second;
  }
  // lookup(), or the name itself when there is no row.
  std::string map(const std::string& dataset, const std::string& name) const {
    auto m = lookup(dataset, name);
    return m.empty() ? name : m;
  }

 private:
  std::map<std::pair<std::string, std::string>, std::string> rows_;
  std::string path_;
};

}  // namespace ctx3d
