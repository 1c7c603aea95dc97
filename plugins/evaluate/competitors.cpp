#include "competitors.hpp"

#include <algorithm>
#include <stdexcept>

#include <Eigen/Dense>

namespace ctx3d::eval {

namespace {
long cell(double v, double bin) { return static_cast<long>(std::floor(v / bin)); }
}  // namespace

void HeightModel::fit(const std::vector<float>& h, const std::vector<uint8_t>& pos, double bin) {
  bin_ = bin;
  cells_.clear();
  double P = 0;
  for (std::size_t k = 0; k < h.size(); ++k) {
    auto& c = cells_[cell(h[k], bin)];
    c.first += pos[k];
    c.second += 1;
    P += pos[k];
  }
  p0_ = h.empty() ? 0 : P / static_cast<double>(h.size());
  fitted_ = P > 0;
}

double HeightModel::operator()(float h) const {
  // One pseudo-candidate at the base rate: an empty bin scores the base rate, a bin seen
  // once is not taken at face value.
  auto it = cells_.find(cell(h, bin_));
  if (it == cells_.end()) return p0_;
  return (it->second.first + p0_) / (it->second.second + 1);
}

void HeightWallModel::fit(const std::vector<float>& h, const std::vector<float>& wall, const std::vector<uint8_t>& pos,
                          double hbin, double wbin) {
  hbin_ = hbin;
  wbin_ = wbin;
  height_.fit(h, pos, hbin);
  cells_.clear();
  for (std::size_t k = 0; k < h.size(); ++k) {
    auto& c = cells_[{cell(h[k], hbin), cell(wall[k], wbin)}];
    c.first += pos[k];
    c.second += 1;
  }
}

double HeightWallModel::operator()(float h, float wall) const {
  double prior = height_(h);
  auto it = cells_.find({cell(h, hbin_), cell(wall, wbin_)});
  if (it == cells_.end()) return prior;
  constexpr double kShrink = 2;  // pseudo-candidates at the height estimate
  return (it->second.first + kShrink * prior) / (it->second.second + kShrink);
}

void SupportBandModel::fit(const std::vector<float>& h, const std::vector<uint8_t>& pos, double q) {
  std::vector<float> ph;
  for (std::size_t k = 0; k < h.size() && k < pos.size(); ++k)
    if (pos[k]) ph.push_back(h[k]);
  fitted_ = !ph.empty();
  if (!fitted_) return;
  std::sort(ph.begin(), ph.end());
  // Nearest-rank quantiles: with q = 0 the band is the positives' whole range.
  auto at = [&](double f) {
    auto i = static_cast<std::size_t>(std::floor(f * static_cast<double>(ph.size() - 1) + 0.5));
    return static_cast<double>(ph[std::min(i, ph.size() - 1)]);
  };
  lo_ = at(q);
  hi_ = at(1 - q);
}

double SupportBandModel::operator()(float h, float horizontal) const {
  if (h >= lo_ && h <= hi_) return -static_cast<double>(horizontal);
  // Outside the band every cell ranks below every cell inside it (distances are capped at
  // a few metres by features.geometry), ordered by how far it is from the band.
  constexpr double kOutside = 1e3;
  return -kOutside - (h < lo_ ? lo_ - h : h - hi_);
}

std::vector<double> GeometryModel::expand(const std::vector<float>& row) const {
  const std::size_t m = mean_.size();
  if (row.size() != m) throw std::invalid_argument("geometry competitor: a row of " + std::to_string(row.size()) + " columns, fitted on " + std::to_string(m));
  std::vector<double> z(m);
  for (std::size_t k = 0; k < m; ++k) z[k] = (row[k] - mean_[k]) / sd_[k];
  std::vector<double> x = {1.0};
  for (std::size_t k = 0; k < m; ++k) x.push_back(z[k]);
  for (std::size_t k = 0; k < m; ++k) x.push_back(z[k] * z[k]);
  x.push_back(z[0] * z[1]);  // height x distance to a wall
  return x;
}

void GeometryModel::fit(const std::vector<std::vector<float>>& rows, const std::vector<uint8_t>& pos, double l2) {
  beta_.clear();
  std::size_t n = rows.size();
  double P = 0;
  for (auto y : pos) P += y;
  if (n == 0 || P == 0 || P == static_cast<double>(n)) return;
  // Every positive and an even share of the negatives (at most ~300k rows): with balanced
  // class weights the fit is the same in expectation and stays a few seconds.
  const std::size_t kMaxRows = 300000;
  std::size_t stride = std::max<std::size_t>(1, (n - static_cast<std::size_t>(P)) / kMaxRows + 1);
  std::vector<std::size_t> use;
  std::size_t neg_seen = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (pos[k] || (neg_seen++ % stride) == 0) use.push_back(k);
  const std::size_t m = rows[0].size();
  for (auto& r : rows)
    if (r.size() != m || m < 2) throw std::invalid_argument("geometry competitor: rows of unequal width (or under 2 columns)");
  mean_.assign(m, 0);
  sd_.assign(m, 0);
  for (auto k : use)
    for (std::size_t j = 0; j < m; ++j) mean_[j] += rows[k][j];
  for (auto& v : mean_) v /= static_cast<double>(use.size());
  for (auto k : use)
    for (std::size_t j = 0; j < m; ++j) sd_[j] += (rows[k][j] - mean_[j]) * (rows[k][j] - mean_[j]);
  for (auto& s : sd_) s = std::max(1e-6, std::sqrt(s / static_cast<double>(use.size())));
  double up = 0;
  for (auto k : use) up += pos[k];
  double un = static_cast<double>(use.size()) - up;
  double wp = 0.5 / up, wn = 0.5 / un;  // balanced: each class weighs one half
  const int d = static_cast<int>(2 * m + 2);
  Eigen::MatrixXd X(use.size(), d);
  Eigen::VectorXd y(use.size()), w(use.size());
  for (std::size_t i = 0; i < use.size(); ++i) {
    auto x = expand(rows[use[i]]);
    for (int j = 0; j < d; ++j) X(static_cast<Eigen::Index>(i), j) = x[j];
    y(static_cast<Eigen::Index>(i)) = pos[use[i]];
    w(static_cast<Eigen::Index>(i)) = pos[use[i]] ? wp : wn;
  }
  Eigen::VectorXd beta = Eigen::VectorXd::Zero(d);
  Eigen::MatrixXd pen = Eigen::MatrixXd::Identity(d, d) * l2;
  pen(0, 0) = 0;  // the intercept is not shrunk
  iterations_ = 0;
  for (int it = 0; it < 50; ++it) {
    Eigen::VectorXd eta = X * beta;
    Eigen::VectorXd mu = eta.unaryExpr([](double e) { return 1.0 / (1.0 + std::exp(-e)); });
    Eigen::VectorXd r = w.cwiseProduct(y - mu);
    Eigen::VectorXd g = X.transpose() * r - pen * beta;
    Eigen::VectorXd s = w.cwiseProduct(mu.cwiseProduct(Eigen::VectorXd::Ones(mu.size()) - mu)).cwiseMax(1e-12);
    Eigen::MatrixXd H = X.transpose() * s.asDiagonal() * X + pen;
    Eigen::VectorXd step = H.ldlt().solve(g);
    beta += step;
    iterations_ = it + 1;
    if (step.cwiseAbs().maxCoeff() < 1e-9) break;
  }
  beta_.assign(beta.data(), beta.data() + d);
}

double GeometryModel::operator()(const std::vector<float>& row) const {
  auto x = expand(row);
  double e = 0;
  for (std::size_t j = 0; j < x.size(); ++j) e += beta_[j] * x[j];
  return 1.0 / (1.0 + std::exp(-e));
}

}  // namespace ctx3d::eval
