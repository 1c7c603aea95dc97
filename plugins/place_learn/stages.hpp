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
  // Ports and parameters, used by spec() and run().
  static constexpr Gather<Probabilities> kProbabilities{"probabilities"};
  static constexpr Gather<Scene> kScenes{"scenes"};
  static constexpr Out<Table> kFeatures{"features"};
  static constexpr Par<std::string> kPrefix{"prefix"};
  static constexpr Par<long long> kMinPoints{"min_points"};
  static constexpr Par<std::vector<std::string>> kClasses{"classes"};

  static StageSpec spec();
  void run(Context& ctx) override;
};

class Train : public Stage {
 public:
  // Ports and parameters, used by spec() and run().
  static constexpr In<Table> kFeatures{"features"};
  static constexpr Out<Model> kModel{"model"};
  static constexpr Par<std::vector<std::string>> kColumns{"columns"};
  static constexpr Par<std::vector<double>> kLambda{"lambda"};
  static constexpr Par<std::string> kSelect{"select"};
  static constexpr Par<int> kFolds{"folds"};
  static constexpr Par<double> kClip{"clip"};
  static constexpr Par<std::string> kPrefix{"prefix"};

  static StageSpec spec();
  void run(Context& ctx) override;
};

class Classify : public Stage {
 public:
  // Ports and parameters, used by spec() and run().
  static constexpr In<Model> kModel{"model"};
  static constexpr In<Table> kFeatures{"features"};
  static constexpr Out<Table> kPlaces{"places"};
  static constexpr Out<Metrics> kMetrics{"metrics"};
  static constexpr Par<std::string> kPrefix{"prefix"};

  static StageSpec spec();
  void run(Context& ctx) override;
};

class Compare : public Stage {
 public:
  // Ports and parameters, used by spec() and run().
  static constexpr Gather<Table> kPlaces{"places"};
  static constexpr Out<Table> kPaired{"paired"};
  static constexpr Out<Metrics> kMetrics{"metrics"};
  static constexpr Par<std::vector<std::string>> kMethods{"methods"};
  static constexpr Par<std::string> kReference{"reference"};
  static constexpr Par<std::vector<std::string>> kPairs{"pairs"};
  static constexpr Par<double> kAlpha{"alpha"};
  static constexpr Par<std::string> kInterval{"interval"};
  static constexpr Par<int> kResamples{"resamples"};
  static constexpr Par<std::string> kPrefix{"prefix"};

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
