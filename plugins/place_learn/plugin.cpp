// plugins/place_learn: the one exported symbol (stages in features.cpp, train.cpp, classify.cpp:
// place.classify and place.compare).
#include <cmath>

#include "ctx3d/plugin.hpp"
#include "stages.hpp"

namespace ctx3d::place_learn {

double cell_number(const Table& t, std::size_t row, std::size_t col, const std::string& where) {
  const std::string& s = t.rows[row][col];
  int sc = column_index(t, "scene");
  std::string room = sc >= 0 ? t.rows[row][static_cast<std::size_t>(sc)] : "row " + std::to_string(row + 1);
  double v = 0;
  std::size_t used = 0;
  try {
    v = std::stod(s, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != s.size() || !std::isfinite(v))
    throw Error(where + ": room '" + room + "': column '" + t.columns[col] + "' holds '" + s + "', not a finite number");
  return v;
}

}  // namespace ctx3d::place_learn

CTX3D_PLUGIN("place_learn", "1.0", ctx3d::place_learn::Features, ctx3d::place_learn::Train, ctx3d::place_learn::Classify,
            ctx3d::place_learn::Compare)
