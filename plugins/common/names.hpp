// A comma-separated list of names from a parameter ("height, free"): trimmed, empty ones dropped.
#pragma once

#include <string>
#include <vector>

#include "ctx3d/kernel/util.hpp"

namespace ctx3d {

inline std::vector<std::string> split_names(const std::string& s) {
  std::vector<std::string> out;
  for (auto& t : split(s, ','))
    if (auto n = trim(t); !n.empty()) out.push_back(n);
  return out;
}

}  // namespace ctx3d
