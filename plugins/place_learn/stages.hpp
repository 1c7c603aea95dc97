// The stages of plugins/place_learn: learned place classification (issue #16).
//   place.features  — per-room feature vectors: context statistics per class, the room's
//                     geometry from its points, ground-truth presence per class
//   place.train     — multinomial logistic regression on chosen columns, λ by stratified CV
//   place.classify  — the model on held-out rooms: places, accuracy with a Wilson
//                     interval, recall per place, the most-frequent-place baseline
//   place.compare   — methods paired on the same rooms: McNemar's exact test on the
//                     discordant rooms, a paired bootstrap interval of the accuracy
//                     difference (paired.hpp), the verdict in words
// The mathematics is in logistic.hpp, room_features.hpp and paired.hpp (header-only, unit-tested).
#pragma once

#include <string>
#include <vector>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/stage.hpp"

namespace ctx3d::place_learn {

class Features : public Stage {
 public:
  static StageSpec spec();
  void run(Context& ctx) override;
};

class Train : public Stage {
 public:
  static StageSpec spec();
  void run(Context& ctx) override;
};

class Classify : public Stage {
 public:
  static StageSpec spec();
  void run(Context& ctx) override;
};

class Compare : public Stage {
 public:
  static StageSpec spec();
  void run(Context& ctx) override;
};

// Index of a column by name, -1 when absent.
inline int column_index(const Table& t, const std::string& name) {
  for (std::size_t k = 0; k < t.columns.size(); ++k)
    if (t.columns[k] == name) return static_cast<int>(k);
  return -1;
}

// A cell as a finite number, or an error naming the room and the column.
double cell_number(const Table& t, std::size_t row, std::size_t col, const std::string& where);

}  // namespace ctx3d::place_learn
