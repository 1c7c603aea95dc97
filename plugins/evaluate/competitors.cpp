#include "competitors.hpp"

#include <algorithm>
#include <cstdio>
#include <istream>
#include <ostream>
#include <sstream>
#include <limits>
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

std::vector<double> GeometryModel::expand(const float* row) const {
  const std::size_t m = mean_.size();
  std::vector<double> z(m);
  for (std::size_t k = 0; k < m; ++k) z[k] = (row[k] - mean_[k]) / sd_[k];
  std::vector<double> x = {1.0};
  for (std::size_t k = 0; k < m; ++k) x.push_back(z[k]);
  for (std::size_t k = 0; k < m; ++k) x.push_back(z[k] * z[k]);
  x.push_back(z[0] * z[1]);  // height x distance to a wall
  return x;
}

namespace {
// Every positive and an even share of the negatives (at most ~300k rows): with balanced
// class weights a fit is the same in expectation and stays a few seconds. Empty when the
// rows hold one class only.
std::vector<std::size_t> balanced_rows(const std::vector<uint8_t>& pos) {
  std::size_t n = pos.size();
  double P = 0;
  for (auto y : pos) P += y;
  if (n == 0 || P == 0 || P == static_cast<double>(n)) return {};
  const std::size_t kMaxRows = 300000;
  std::size_t stride = std::max<std::size_t>(1, (n - static_cast<std::size_t>(P)) / kMaxRows + 1);
  std::vector<std::size_t> use;
  std::size_t neg_seen = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (pos[k] || (neg_seen++ % stride) == 0) use.push_back(k);
  return use;
}

void check_width(const std::vector<std::vector<float>>& rows, std::size_t min_width, const char* who) {
  const std::size_t m = rows[0].size();
  for (auto& r : rows)
    if (r.size() != m || m < min_width)
      throw std::invalid_argument(std::string(who) + ": rows of unequal width (or under " + std::to_string(min_width) + " columns)");
}
}  // namespace

void GeometryModel::fit(const std::vector<std::vector<float>>& rows, const std::vector<uint8_t>& pos, double l2, std::size_t width) {
  beta_.clear();
  if (rows.size() != pos.size()) throw std::invalid_argument("geometry competitor: rows and labels differ in number");
  auto use = balanced_rows(pos);
  if (use.empty()) return;
  check_width(rows, std::max<std::size_t>(2, width), "geometry competitor");
  const std::size_t m = width ? width : rows[0].size();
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
    auto x = expand(rows[use[i]].data());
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
  if (row.size() != mean_.size())
    throw std::invalid_argument("geometry competitor: a row of " + std::to_string(row.size()) + " columns, fitted on " + std::to_string(mean_.size()));
  auto x = expand(row.data());
  double e = 0;
  for (std::size_t j = 0; j < x.size(); ++j) e += beta_[j] * x[j];
  return 1.0 / (1.0 + std::exp(-e));
}

std::size_t BinnedModel::bin_of(std::size_t column, float v) const {
  const auto& e = edges_[column];
  return static_cast<std::size_t>(std::lower_bound(e.begin(), e.end(), v) - e.begin());
}

void BinnedModel::fit(const std::vector<std::vector<float>>& rows, const std::vector<uint8_t>& pos, int bins, double smooth,
                      std::size_t width) {
  beta_.clear();
  if (rows.size() != pos.size()) throw std::invalid_argument("geometry_bins competitor: rows and labels differ in number");
  if (bins < 2) throw std::invalid_argument("geometry_bins competitor: under 2 bins per column");
  auto use = balanced_rows(pos);
  if (use.empty()) return;
  check_width(rows, std::max<std::size_t>(1, width), "geometry_bins competitor");
  const std::size_t m = width ? width : rows[0].size();
  // Edges: interior quantiles of every used row and of the positives, merged, and the
  // positives' own extremes, so a band's first and last bins hold no cell beyond it.
  edges_.assign(m, {});
  offset_.assign(m, 0);
  std::size_t d = 1;
  for (std::size_t j = 0; j < m; ++j) {
    std::vector<float> all, p;
    for (auto k : use) {
      all.push_back(rows[k][j]);
      if (pos[k]) p.push_back(rows[k][j]);
    }
    auto& e = edges_[j];
    for (auto* v : {&all, &p}) {
      std::sort(v->begin(), v->end());
      for (int q = 1; q < bins; ++q) e.push_back((*v)[static_cast<std::size_t>(q) * (v->size() - 1) / static_cast<std::size_t>(bins)]);
    }
    e.push_back(std::nextafter(p.front(), -std::numeric_limits<float>::infinity()));
    e.push_back(p.back());
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    offset_[j] = d;
    d += e.size() + 1;
  }
  // One-hot rows: the intercept and one bin per column.
  const std::size_t n = use.size(), w1 = m + 1;
  std::vector<uint32_t> idx(n * w1);
  std::vector<double> y(n), w(n);
  double up = 0;
  for (auto k : use) up += pos[k];
  const double wp = 0.5 / up, wn = 0.5 / (static_cast<double>(n) - up);  // balanced: each class weighs one half
  for (std::size_t i = 0; i < n; ++i) {
    const auto& r = rows[use[i]];
    idx[i * w1] = 0;
    for (std::size_t j = 0; j < m; ++j) idx[i * w1 + 1 + j] = static_cast<uint32_t>(offset_[j] + bin_of(j, r[j]));
    y[i] = pos[use[i]];
    w[i] = pos[use[i]] ? wp : wn;
  }
  // Penalty: adjacent bins of a column tied by `smooth`; a small ridge on every bin fixes
  // the level each column's profile shares with the intercept.
  Eigen::MatrixXd pen = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(d));
  for (std::size_t j = 0; j < m; ++j) {
    auto a = static_cast<Eigen::Index>(offset_[j]);
    auto nb = static_cast<Eigen::Index>(edges_[j].size() + 1);
    for (Eigen::Index b = 0; b < nb; ++b) pen(a + b, a + b) += 1e-3 * smooth + 1e-9;
    for (Eigen::Index b = 0; b + 1 < nb; ++b) {
      pen(a + b, a + b) += smooth;
      pen(a + b + 1, a + b + 1) += smooth;
      pen(a + b, a + b + 1) -= smooth;
      pen(a + b + 1, a + b) -= smooth;
    }
  }
  auto eta_of = [&](const Eigen::VectorXd& beta, std::size_t i) {
    double e = 0;
    for (std::size_t a = 0; a < w1; ++a) e += beta(idx[i * w1 + a]);
    return e;
  };
  auto objective = [&](const Eigen::VectorXd& beta) {  // penalised weighted log-likelihood
    double ll = 0;
    for (std::size_t i = 0; i < n; ++i) {
      double e = eta_of(beta, i);
      ll += w[i] * (y[i] * e - (e > 0 ? e + std::log1p(std::exp(-e)) : std::log1p(std::exp(e))));
    }
    return ll - 0.5 * beta.dot(pen * beta);
  };
  Eigen::VectorXd beta = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(d));
  double f = objective(beta);
  iterations_ = 0;
  for (int it = 0; it < 50; ++it) {
    Eigen::VectorXd g = -pen * beta;
    Eigen::MatrixXd H = pen;
    for (std::size_t i = 0; i < n; ++i) {
      double mu = 1.0 / (1.0 + std::exp(-eta_of(beta, i)));
      double r = w[i] * (y[i] - mu), s = std::max(1e-12, w[i] * mu * (1 - mu));
      const uint32_t* ix = &idx[i * w1];
      for (std::size_t a = 0; a < w1; ++a) {
        g(ix[a]) += r;
        for (std::size_t b = 0; b < w1; ++b) H(ix[a], ix[b]) += s;
      }
    }
    Eigen::VectorXd step = H.ldlt().solve(g);
    // Newton with step halving: a bin that holds one class only cannot run away.
    double t = 1, fn = f;
    bool improved = false;
    Eigen::VectorXd next = beta;
    for (int h = 0; h < 30 && !improved; ++h) {
      next = beta + t * step;
      fn = objective(next);
      improved = fn >= f - 1e-15;
      if (!improved) t *= 0.5;
    }
    iterations_ = it + 1;
    if (!improved) break;  // no step helps: keep the best point
    beta = next;
    bool done = (t * step).cwiseAbs().maxCoeff() < 1e-8 || fn - f < 1e-12;
    f = fn;
    if (done) break;
  }
  beta_.assign(beta.data(), beta.data() + d);
}

double BinnedModel::logit(const std::vector<float>& row) const {
  if (row.size() != edges_.size())
    throw std::invalid_argument("geometry_bins competitor: a row of " + std::to_string(row.size()) + " columns, fitted on " +
                                std::to_string(edges_.size()));
  double e = beta_[0];
  for (std::size_t j = 0; j < row.size(); ++j) e += beta_[offset_[j] + bin_of(j, row[j])];
  return e;
}

double BinnedModel::operator()(const std::vector<float>& row) const { return 1.0 / (1.0 + std::exp(-logit(row))); }

namespace {
std::string hex(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}
double unhex(const std::string& t) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size() || t.empty()) throw std::invalid_argument("geometry_bins model: '" + t + "' is not a number");
  return v;
}
}  // namespace

// One line per column: "column <edges> e1 e2 ...", then "beta <d> b0 b1 ...".
void BinnedModel::write(std::ostream& out) const {
  out << "columns " << edges_.size() << "\n";
  for (const auto& e : edges_) {
    out << "column " << e.size();
    for (float v : e) out << ' ' << hex(v);
    out << "\n";
  }
  out << "beta " << beta_.size();
  for (double v : beta_) out << ' ' << hex(v);
  out << "\n";
}

BinnedModel BinnedModel::read(std::istream& in) {
  auto line_of = [&](const char* word, bool values) {
    std::string line;
    if (!std::getline(in, line)) throw std::invalid_argument(std::string("geometry_bins model: ends before '") + word + "'");
    std::istringstream ls(line);
    std::string w;
    long n = -1;
    ls >> w >> n;
    if (!ls || w != word || n < 0) throw std::invalid_argument(std::string("geometry_bins model: expected '") + word + " N', got '" + line + "'");
    std::vector<double> v;
    for (std::string t; ls >> t;) v.push_back(unhex(t));
    if (v.size() != (values ? static_cast<std::size_t>(n) : 0u))
      throw std::invalid_argument(std::string("geometry_bins model: '") + word + " " + std::to_string(n) + "' followed by " +
                                  std::to_string(v.size()) + " values");
    for (double x : v)
      if (!std::isfinite(x)) throw std::invalid_argument(std::string("geometry_bins model: a value of '") + word + "' is not finite");
    return std::make_pair(n, v);
  };
  BinnedModel m;
  const long columns = line_of("columns", false).first;
  std::size_t d = 1;
  for (long j = 0; j < columns; ++j) {
    auto e = line_of("column", true).second;
    if (!std::is_sorted(e.begin(), e.end())) throw std::invalid_argument("geometry_bins model: the edges of column " + std::to_string(j) + " are not sorted");
    m.edges_.emplace_back(e.begin(), e.end());
    m.offset_.push_back(d);
    d += e.size() + 1;
  }
  m.beta_ = line_of("beta", true).second;
  if (m.beta_.size() != d)
    throw std::invalid_argument("geometry_bins model: " + std::to_string(m.beta_.size()) + " coefficients for " + std::to_string(d) + " bins");
  return m;
}

std::string write_bins_payload(const std::vector<std::string>& columns,
                               const std::vector<std::pair<std::string, const BinnedModel*>>& fits) {
  std::ostringstream out;
  out << kBinsFormat << "\n";
  for (std::size_t k = 0; k < columns.size(); ++k) out << (k ? "," : "columns ") << columns[k];
  out << "\nfits " << fits.size() << "\n";
  for (const auto& [id, fit] : fits) {
    out << "fit " << id << "\n";
    fit->write(out);
  }
  return out.str();
}

bool read_bins_payload(const std::string& payload, const std::string& id, std::vector<std::string>& columns, BinnedModel& fit) {
  std::istringstream in(payload);
  std::string line;
  std::getline(in, line);
  if (line != kBinsFormat) throw std::invalid_argument("not " + std::string(kBinsFormat));
  std::getline(in, line);
  if (line.rfind("columns ", 0) != 0) throw std::invalid_argument("no columns line");
  columns.clear();
  std::istringstream cs(line.substr(8));
  for (std::string c; std::getline(cs, c, ',');)
    if (!c.empty()) columns.push_back(c);
  std::getline(in, line);
  std::size_t used = 0;
  const long fits = line.rfind("fits ", 0) == 0 ? std::stol(line.substr(5), &used) : 0;
  if (fits < 1 || used + 5 != line.size()) throw std::invalid_argument("no 'fits N' line (N >= 1)");
  for (long f = 0; f < fits; ++f) {
    if (!std::getline(in, line) || line.rfind("fit ", 0) != 0) throw std::invalid_argument("fit " + std::to_string(f) + " is missing");
    auto m = BinnedModel::read(in);
    if (m.edges().size() != columns.size())
      throw std::invalid_argument("a fit of " + std::to_string(m.edges().size()) + " columns, the model names " +
                                  std::to_string(columns.size()));
    if (line.substr(4) == id) {
      fit = std::move(m);
      return true;
    }
  }
  return false;
}

}  // namespace ctx3d::eval
