// The geometric competitors of the context model, each fitted on the training candidates
// only (their labels and their features.geometry descriptors) and scored on the test
// candidates. A context claim counts only when the model beats the strongest of them:
//  - proximity:   minus the distance to the nearest off-surface scene point. No training;
//                 with the object present this is the detector's answer.
//  - height:      p(positive | height bin), counted on the training candidates.
//  - height_wall: p(positive | height bin, distance-to-vertical-surface bin), shrunk to
//                 the height estimate where a cell has few training candidates.
//  - height_support: the same table over the distance to a horizontal surface: "on a
//                 surface, at the heights where the training objects stood".
//  - support_band: a hand rule with one fitted quantity: inside the band of heights the
//                 training positives span (their quantiles q and 1 - q), nearer a horizontal
//                 surface ranks higher; outside it, nearer the band ranks higher, below every
//                 cell inside. Unlike height_support it does not prefer the heights that
//                 were common in training, so a test style that puts objects on surfaces at
//                 other heights of the band does not mislead it.
//  - geometry:    a logistic regression on height, distances to the nearest vertical and
//                 horizontal surfaces, free-space radius and local point count, with their
//                 squares and the height x wall-distance product (so a height band or a
//                 distance band can be learned), balanced classes, a small L2 penalty.
//  - geometry_bins: an additive logistic model over bins of each column (height, vertical,
//                 horizontal, free, count, and below when features.geometry wrote it): each
//                 column gets a free-form profile, not a parabola, so "0.5-1.4 m AND just
//                 above a surface AND a hand from a wall" is a sum of three log-odds and
//                 ranks highest, as a hand rule of bands would. Bin edges are quantiles of
//                 all training candidates and of the positives alone (resolution where the
//                 positives are) and the positives' extremes; adjacent bins are tied by a
//                 difference penalty. It ranks by its log-odds.
#pragma once

#include <cmath>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace ctx3d::eval {

// Columns of features.geometry's samples (their block names).
struct GeometryColumns {
  int height = -1, proximity = -1, vertical = -1, horizontal = -1, free = -1, count = -1, below = -1, extent = -1;
};

// Training material: one row of descriptors per training candidate, and its label.
struct TrainSet {
  std::vector<std::vector<float>> rows;  // height, vertical, horizontal, free, count
  std::vector<uint8_t> pos;
  std::vector<float> height;             // when only candidates (no descriptors) are given
  std::vector<uint8_t> height_pos;
};

class HeightModel {
 public:
  void fit(const std::vector<float>& h, const std::vector<uint8_t>& pos, double bin);
  double operator()(float h) const;
  bool fitted() const { return fitted_; }
  double base_rate() const { return p0_; }

 private:
  std::map<long, std::pair<double, double>> cells_;  // bin -> (positives, count)
  double bin_ = 0.05, p0_ = 0;
  bool fitted_ = false;
};

class HeightWallModel {
 public:
  void fit(const std::vector<float>& h, const std::vector<float>& wall, const std::vector<uint8_t>& pos, double hbin,
           double wbin);
  double operator()(float h, float wall) const;
  bool fitted() const { return height_.fitted(); }

 private:
  HeightModel height_;
  std::map<std::pair<long, long>, std::pair<double, double>> cells_;
  double hbin_ = 0.05, wbin_ = 0.1;
};

class SupportBandModel {
 public:
  // h: heights of the training candidates; pos: their labels; q: the share of the positives'
  // heights left out at each end of the band.
  void fit(const std::vector<float>& h, const std::vector<uint8_t>& pos, double q);
  double operator()(float h, float horizontal) const;
  bool fitted() const { return fitted_; }
  double low() const { return lo_; }
  double high() const { return hi_; }

 private:
  double lo_ = 0, hi_ = 0;
  bool fitted_ = false;
};

class GeometryModel {
 public:
  // rows: height, vertical, horizontal, free, count (5 values each), and optionally more
  // columns after them (the same number in every row): each enters with its square. width:
  // fit on the first `width` columns only (0: all), so rows made for another model serve.
  void fit(const std::vector<std::vector<float>>& rows, const std::vector<uint8_t>& pos, double l2, std::size_t width = 0);
  double operator()(const std::vector<float>& row) const;
  bool fitted() const { return !beta_.empty(); }
  const std::vector<double>& coefficients() const { return beta_; }
  int iterations() const { return iterations_; }

 private:
  std::vector<double> expand(const float* row) const;
  std::vector<double> mean_, sd_, beta_;
  int iterations_ = 0;
};

class BinnedModel {
 public:
  // rows: any number of columns (the same in every row); bins: quantiles per column taken
  // over all rows and again over the positives; smooth: the penalty on the difference of
  // adjacent bins' log-odds (classes weigh one half each, so it is relative to 1); width:
  // the first `width` columns only (0: all).
  void fit(const std::vector<std::vector<float>>& rows, const std::vector<uint8_t>& pos, int bins, double smooth,
           std::size_t width = 0);
  double operator()(const std::vector<float>& row) const;
  // The log-odds: the same ranking, without a float's saturation near probability 1.
  double logit(const std::vector<float>& row) const;
  bool fitted() const { return !beta_.empty(); }
  // Per column, the upper edges of its bins but the last (a value v falls in the first bin
  // whose edge is >= v), and each bin's coefficient.
  const std::vector<std::vector<float>>& edges() const { return edges_; }
  double coefficient(std::size_t column, std::size_t bin) const { return beta_[offset_[column] + bin]; }
  int iterations() const { return iterations_; }
  // A fitted model as text (exact: floats in hexadecimal), and back; read() throws
  // std::invalid_argument on text that write() did not make.
  void write(std::ostream& out) const;
  static BinnedModel read(std::istream& in);

 private:
  std::size_t bin_of(std::size_t column, float v) const;
  std::vector<std::vector<float>> edges_;
  std::vector<std::size_t> offset_;  // index of each column's first bin (0 is the intercept)
  std::vector<double> beta_;
  int iterations_ = 0;
};

// geometry.fit_bins's model payload, written by that stage and read by
// features.join_geometry: the format line, the columns, then the fits, each named by the
// scene it leaves out ("*": the fit on every scene).
constexpr const char* kBinsFormat = "ctx3d-geometry-bins/1";
std::string write_bins_payload(const std::vector<std::string>& columns,
                               const std::vector<std::pair<std::string, const BinnedModel*>>& fits);
// The fit named `id` (false when there is none) and the columns; throws
// std::invalid_argument on text write_bins_payload did not make.
bool read_bins_payload(const std::string& payload, const std::string& id, std::vector<std::string>& columns, BinnedModel& fit);

}  // namespace ctx3d::eval
