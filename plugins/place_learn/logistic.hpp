// Multinomial logistic regression with an L2 penalty, for place.train and place.classify
// (plugins/place_learn), header-only so the tests check the mathematics directly.
//
// Model: for K classes and D standardised columns z (training mean and sd; constant
// columns are dropped), s_k = b_k + w_k·z and p_k = exp(s_k) / Σ_l exp(s_l). Fitted by
// minimising
//     J = (1/n) Σ_i −log p_{y_i}(x_i)  +  (λ/2) Σ_k ||w_k||²
// (the intercepts b are not penalised) with Newton's method and a backtracking line
// search. The parametrisation is the symmetric one (every class has its weights), so the
// penalty treats all classes alike; J does not change when the same constant is added to
// every b_k, and the fit fixes Σ_k b_k = 0 (a rank-one term on the intercept block of the
// Hessian removes that direction, and b is centred after each step). For λ > 0 the
// minimum is then unique. Converged when max |∂J/∂θ| < tol.
//
// Cross-validation: stratified k folds (rooms of each class shuffled with a seeded
// Fisher-Yates shuffle of our own, so folds do not depend on the standard library, then
// dealt round-robin), standardisation refitted on each fold's training rows, accuracy of
// the pooled held-out predictions per λ; the best λ wins, ties go to the larger λ
// (cross_validate chooses by accuracy; select_lambda(cv, Select::log_loss) by log-loss).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace ctx3d::place_lr {

constexpr const char* kFormat = "ctx3d-place-lr/1";

using Matrix = std::vector<std::vector<double>>;  // rows of equal length

struct LrError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  double tol = 1e-9;      // on max |gradient|
  int max_iterations = 100;
  // > 0: standardised values are clamped to [-clip, clip], in the fit and in prediction, so
  // a column nearly constant on the training rows (a saturated score) cannot push a new
  // room's prediction to certainty from a value many training sds away. 0: no clamp.
  double clip = 0;
};

// A fitted model. columns/mean/sd describe the kept (non-constant) columns; source holds
// each one's index in the matrix it was fitted on (not serialised: a user of a loaded
// model maps columns by name).
struct Model {
  std::vector<std::string> places;    // class names, index = class id
  std::vector<std::string> columns;   // kept columns, in order
  std::vector<double> mean, sd;       // per kept column
  std::vector<std::string> dropped;   // constant on the training rows
  std::vector<std::size_t> source;    // index of each kept column in the fitted matrix
  double lambda = 0;
  double clip = 0;                    // Options::clip the model was fitted with
  Matrix weights;                     // K rows of 1 + D: intercept, then one per column
  int iterations = 0;
  bool converged = false;
  double objective = 0;
  double gradient_max = 0;

  std::size_t dim() const { return columns.size(); }
  double z(std::size_t j, double x) const {
    double v = (x - mean[j]) / sd[j];
    return clip > 0 ? std::clamp(v, -clip, clip) : v;
  }
  std::size_t classes() const { return places.size(); }
};

// ---- small numerics ----------------------------------------------------------------------
inline void softmax(std::vector<double>& s) {
  double m = *std::max_element(s.begin(), s.end()), z = 0;
  for (auto& v : s) z += (v = std::exp(v - m));
  for (auto& v : s) v /= z;
}

// Solves A x = b for a symmetric positive definite A (n x n, row-major) by Cholesky;
// false when A is not positive definite.
inline bool cholesky_solve(std::vector<double> A, std::size_t n, std::vector<double>& x) {
  for (std::size_t j = 0; j < n; ++j) {
    double d = A[j * n + j];
    for (std::size_t k = 0; k < j; ++k) d -= A[j * n + k] * A[j * n + k];
    if (!(d > 0)) return false;
    d = std::sqrt(d);
    A[j * n + j] = d;
    for (std::size_t i = j + 1; i < n; ++i) {
      double v = A[i * n + j];
      for (std::size_t k = 0; k < j; ++k) v -= A[i * n + k] * A[j * n + k];
      A[i * n + j] = v / d;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {  // L y = b
    double v = x[i];
    for (std::size_t k = 0; k < i; ++k) v -= A[i * n + k] * x[k];
    x[i] = v / A[i * n + i];
  }
  for (std::size_t i = n; i-- > 0;) {  // L^T x = y
    double v = x[i];
    for (std::size_t k = i + 1; k < n; ++k) v -= A[k * n + i] * x[k];
    x[i] = v / A[i * n + i];
  }
  return true;
}

// Wilson score interval for k successes in n trials (z = 1.96: 95%).
inline std::pair<double, double> wilson(double k, double n, double z = 1.959963984540054) {
  if (n <= 0) return {0.0, 1.0};
  double p = k / n, z2 = z * z, den = 1 + z2 / n;
  double centre = (p + z2 / (2 * n)) / den;
  double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / den;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

// Shell-style glob on names: '*' any run, '?' one character.
inline bool glob_match(const std::string& pat, const std::string& s) {
  std::size_t p = 0, i = 0, star = std::string::npos, mark = 0;
  while (i < s.size()) {
    if (p < pat.size() && (pat[p] == '?' || pat[p] == s[i])) {
      ++p, ++i;
    } else if (p < pat.size() && pat[p] == '*') {
      star = p++, mark = i;
    } else if (star != std::string::npos) {
      p = star + 1, i = ++mark;
    } else {
      return false;
    }
  }
  while (p < pat.size() && pat[p] == '*') ++p;
  return p == pat.size();
}

// ---- the objective on standardised rows ------------------------------------------------------
// Z: n rows of D standardised values; theta: K * (1 + D), class-major (b_k, w_k).
struct Problem {
  const Matrix* Z = nullptr;
  const std::vector<int>* y = nullptr;
  std::size_t K = 0, D = 0;
  double lambda = 0;

  std::size_t P() const { return K * (1 + D); }
  void scores(const std::vector<double>& theta, const std::vector<double>& z, std::vector<double>& s) const {
    s.assign(K, 0.0);
    for (std::size_t k = 0; k < K; ++k) {
      const double* t = theta.data() + k * (1 + D);
      double v = t[0];
      for (std::size_t j = 0; j < D; ++j) v += t[1 + j] * z[j];
      s[k] = v;
    }
  }
  double objective(const std::vector<double>& theta) const {
    double loss = 0, pen = 0;
    std::vector<double> s;
    for (std::size_t i = 0; i < Z->size(); ++i) {
      scores(theta, (*Z)[i], s);
      double m = *std::max_element(s.begin(), s.end()), lse = 0;
      for (double v : s) lse += std::exp(v - m);
      loss += m + std::log(lse) - s[static_cast<std::size_t>((*y)[i])];
    }
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t j = 0; j < D; ++j) pen += theta[k * (1 + D) + 1 + j] * theta[k * (1 + D) + 1 + j];
    return loss / static_cast<double>(Z->size()) + 0.5 * lambda * pen;
  }
  // Gradient, and the Hessian when H is given (P x P, row-major).
  void derivatives(const std::vector<double>& theta, std::vector<double>& g, std::vector<double>* H) const {
    const std::size_t P = this->P(), W = 1 + D;
    const double inv_n = 1.0 / static_cast<double>(Z->size());
    g.assign(P, 0.0);
    if (H) H->assign(P * P, 0.0);
    std::vector<double> s, x(W);
    for (std::size_t i = 0; i < Z->size(); ++i) {
      scores(theta, (*Z)[i], s);
      softmax(s);
      x[0] = 1;
      for (std::size_t j = 0; j < D; ++j) x[1 + j] = (*Z)[i][j];
      const std::size_t yi = static_cast<std::size_t>((*y)[i]);
      for (std::size_t k = 0; k < K; ++k) {
        double r = (s[k] - (k == yi ? 1.0 : 0.0)) * inv_n;
        for (std::size_t j = 0; j < W; ++j) g[k * W + j] += r * x[j];
      }
      if (!H) continue;
      for (std::size_t k = 0; k < K; ++k)
        for (std::size_t l = k; l < K; ++l) {
          double a = (s[k] * ((k == l ? 1.0 : 0.0) - s[l])) * inv_n;
          if (a == 0) continue;
          for (std::size_t j = 0; j < W; ++j) {
            double axj = a * x[j];
            double* row = H->data() + (k * W + j) * P + l * W;
            for (std::size_t m = 0; m < W; ++m) row[m] += axj * x[m];
          }
        }
    }
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t j = 1; j < W; ++j) g[k * W + j] += lambda * theta[k * W + j];
    if (!H) return;
    for (std::size_t k = 0; k < K; ++k)  // the lower class blocks from the upper ones
      for (std::size_t l = 0; l < k; ++l)
        for (std::size_t j = 0; j < W; ++j)
          for (std::size_t m = 0; m < W; ++m) (*H)[(k * W + j) * P + l * W + m] = (*H)[(l * W + m) * P + k * W + j];
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t j = 1; j < W; ++j) (*H)[(k * W + j) * P + k * W + j] += lambda;
  }
};

// Standardised copy of the rows' kept columns.
inline Matrix standardise(const Matrix& X, const Model& m) {
  Matrix Z(X.size(), std::vector<double>(m.dim()));
  for (std::size_t i = 0; i < X.size(); ++i)
    for (std::size_t j = 0; j < m.dim(); ++j) Z[i][j] = m.z(j, X[i][m.source[j]]);
  return Z;
}

// The parameter vector of a model (class-major) and back.
inline std::vector<double> theta_of(const Model& m) {
  std::vector<double> t;
  for (auto& w : m.weights) t.insert(t.end(), w.begin(), w.end());
  return t;
}

// Fits on the rows X (n x C, columns named names) with classes y in [0, places.size()).
// Every class needs at least one row; lambda > 0.
inline Model fit(const Matrix& X, const std::vector<std::string>& names, const std::vector<int>& y,
                 const std::vector<std::string>& places, double lambda, const Options& opt = {}) {
  const std::size_t n = X.size(), K = places.size();
  if (n == 0) throw LrError("no training rows");
  if (y.size() != n) throw LrError("rows and classes differ in number");
  if (K < 2) throw LrError("at least two classes are needed");
  if (!(lambda > 0) || !std::isfinite(lambda)) throw LrError("lambda must be a positive number");
  std::vector<std::size_t> per(K, 0);
  for (int c : y) {
    if (c < 0 || static_cast<std::size_t>(c) >= K) throw LrError("a class index out of range");
    ++per[static_cast<std::size_t>(c)];
  }
  for (std::size_t k = 0; k < K; ++k)
    if (!per[k]) throw LrError("class '" + places[k] + "' has no training rows");
  Model m;
  m.places = places;
  m.lambda = lambda;
  m.clip = opt.clip;
  for (std::size_t c = 0; c < names.size(); ++c) {
    double lo = X[0][c], hi = X[0][c], sum = 0;
    for (auto& r : X) {
      if (r.size() != names.size()) throw LrError("a row of another length");
      if (!std::isfinite(r[c])) throw LrError("column '" + names[c] + "' holds a value that is not finite");
      lo = std::min(lo, r[c]), hi = std::max(hi, r[c]), sum += r[c];
    }
    if (lo == hi) {
      m.dropped.push_back(names[c]);
      continue;
    }
    double mu = sum / static_cast<double>(n), ss = 0;
    for (auto& r : X) ss += (r[c] - mu) * (r[c] - mu);
    double sd = std::sqrt(ss / static_cast<double>(n));
    if (!(sd > 0)) {
      m.dropped.push_back(names[c]);
      continue;
    }
    m.columns.push_back(names[c]);
    m.mean.push_back(mu);
    m.sd.push_back(sd);
    m.source.push_back(c);
  }
  const std::size_t D = m.dim(), W = 1 + D, P = K * W;
  Matrix Z = standardise(X, m);
  Problem pb{&Z, &y, K, D, lambda};
  std::vector<double> theta(P, 0.0), g, H, step, trial(P);
  double J = pb.objective(theta);
  for (m.iterations = 0; m.iterations <= opt.max_iterations; ++m.iterations) {
    pb.derivatives(theta, g, &H);
    double gmax = 0;
    for (double v : g) gmax = std::max(gmax, std::fabs(v));
    m.gradient_max = gmax;
    if (gmax < opt.tol) {
      m.converged = true;
      break;
    }
    if (m.iterations == opt.max_iterations) break;
    // J is flat along "every intercept + c": add (1/K) 1 1^T on the intercept block. The
    // gradient has no component along that direction (Σ_k ∂J/∂b_k = 0), so the step is the
    // Newton step restricted to Σ b = const.
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t l = 0; l < K; ++l) H[(k * W) * P + l * W] += 1.0 / static_cast<double>(K);
    step.assign(g.begin(), g.end());
    for (auto& v : step) v = -v;
    if (!cholesky_solve(H, P, step)) {
      // Numerically indefinite (extreme probabilities): fall back to a damped system.
      for (std::size_t q = 0; q < P; ++q) H[q * P + q] += 1e-8 + lambda;
      step.assign(g.begin(), g.end());
      for (auto& v : step) v = -v;
      if (!cholesky_solve(H, P, step)) {
        for (std::size_t q = 0; q < P; ++q) step[q] = -g[q];  // gradient step
      }
    }
    double slope = 0;
    for (std::size_t q = 0; q < P; ++q) slope += g[q] * step[q];
    if (!(slope < 0)) {
      for (std::size_t q = 0; q < P; ++q) step[q] = -g[q];
      slope = 0;
      for (double v : g) slope -= v * v;
    }
    double t = 1, Jt = J;
    bool moved = false;
    for (int half = 0; half < 60; ++half, t *= 0.5) {
      for (std::size_t q = 0; q < P; ++q) trial[q] = theta[q] + t * step[q];
      Jt = pb.objective(trial);
      if (Jt <= J + 1e-4 * t * slope) {
        moved = true;
        break;
      }
    }
    if (!moved) break;  // no decrease is representable any more: at the optimum to rounding
    theta.swap(trial);
    double bmean = 0;  // keep Σ b = 0 against rounding drift
    for (std::size_t k = 0; k < K; ++k) bmean += theta[k * W];
    bmean /= static_cast<double>(K);
    for (std::size_t k = 0; k < K; ++k) theta[k * W] -= bmean;
    J = pb.objective(theta);
  }
  if (!m.converged) {
    pb.derivatives(theta, g, nullptr);
    double gmax = 0;
    for (double v : g) gmax = std::max(gmax, std::fabs(v));
    m.gradient_max = gmax;
    m.converged = gmax < std::max(opt.tol, 1e-6);
  }
  m.objective = J;
  m.weights.assign(K, std::vector<double>(W));
  for (std::size_t k = 0; k < K; ++k)
    for (std::size_t j = 0; j < W; ++j) m.weights[k][j] = theta[k * W + j];
  return m;
}

// Class probabilities of one row of raw values in the model's column order.
inline std::vector<double> predict(const Model& m, const std::vector<double>& x) {
  std::vector<double> s(m.classes());
  for (std::size_t k = 0; k < m.classes(); ++k) {
    double v = m.weights[k][0];
    for (std::size_t j = 0; j < m.dim(); ++j) v += m.weights[k][1 + j] * m.z(j, x[j]);
    s[k] = v;
  }
  softmax(s);
  return s;
}
// The same for a row of the matrix the model was fitted on (or one with its columns).
inline std::vector<double> predict_row(const Model& m, const std::vector<double>& row) {
  std::vector<double> x(m.dim());
  for (std::size_t j = 0; j < m.dim(); ++j) x[j] = row[m.source[j]];
  return predict(m, x);
}
// Arg max; an exact tie goes to the lower class index.
inline int argmax(const std::vector<double>& p) {
  return static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
}

// ---- cross-validation -----------------------------------------------------------------
// Fold of each row: per class (in class order) its rows shuffled by a seeded Fisher-Yates
// shuffle, then dealt to folds 0, 1, ..., folds-1, 0, ... continuing across classes, so
// every fold's class counts differ by at most one from the even share.
inline std::vector<int> stratified_folds(const std::vector<int>& y, std::size_t K, int folds, uint64_t seed) {
  if (folds < 2) throw LrError("at least two folds are needed");
  std::mt19937_64 rng(seed);
  std::vector<int> fold(y.size(), -1);
  std::size_t next = 0;
  for (std::size_t k = 0; k < K; ++k) {
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (static_cast<std::size_t>(y[i]) == k) rows.push_back(i);
    for (std::size_t i = rows.size(); i > 1; --i) std::swap(rows[i - 1], rows[rng() % i]);
    for (auto r : rows) fold[r] = static_cast<int>(next++ % static_cast<std::size_t>(folds));
  }
  return fold;
}

// What chooses λ among the candidates: the highest CV accuracy (the default) or the lowest
// CV log-loss (mean −log p of the true place: rewards calibrated probabilities, and varies
// smoothly where accuracy moves in steps of one room). Ties go to the larger λ.
enum class Select { accuracy, log_loss };

struct CvResult {
  std::vector<double> lambdas, accuracy, log_loss;  // per candidate λ
  std::vector<int> fold;                            // per row
  std::size_t best = 0;                             // index into lambdas
  int folds = 0;
};

inline std::size_t select_lambda(const CvResult& cv, Select by) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < cv.lambdas.size(); ++k) {
    bool better = by == Select::accuracy ? cv.accuracy[k] > cv.accuracy[best] : cv.log_loss[k] < cv.log_loss[best];
    bool tie = by == Select::accuracy ? cv.accuracy[k] == cv.accuracy[best] : cv.log_loss[k] == cv.log_loss[best];
    if (better || (tie && cv.lambdas[k] > cv.lambdas[best])) best = k;
  }
  return best;
}

// k-fold cross-validated accuracy and log-loss per λ on (X, y); folds is reduced to the number of rows
// when larger.
inline CvResult cross_validate(const Matrix& X, const std::vector<std::string>& names, const std::vector<int>& y,
                               const std::vector<std::string>& places, const std::vector<double>& lambdas, int folds,
                               uint64_t seed, const Options& opt = {}) {
  if (lambdas.empty()) throw LrError("no candidate lambda");
  CvResult cv;
  cv.folds = std::min<int>(folds, static_cast<int>(X.size()));
  cv.fold = stratified_folds(y, places.size(), cv.folds, seed);
  cv.lambdas = lambdas;
  for (double lambda : lambdas) {
    std::size_t correct = 0;
    double ll = 0;
    for (int f = 0; f < cv.folds; ++f) {
      Matrix Xt;
      std::vector<int> yt;
      for (std::size_t i = 0; i < X.size(); ++i)
        if (cv.fold[i] != f) Xt.push_back(X[i]), yt.push_back(y[i]);
      Model m = fit(Xt, names, yt, places, lambda, opt);
      for (std::size_t i = 0; i < X.size(); ++i) {
        if (cv.fold[i] != f) continue;
        auto p = predict_row(m, X[i]);
        correct += argmax(p) == y[i];
        ll -= std::log(std::max(p[static_cast<std::size_t>(y[i])], 1e-300));
      }
    }
    cv.accuracy.push_back(static_cast<double>(correct) / static_cast<double>(X.size()));
    cv.log_loss.push_back(ll / static_cast<double>(X.size()));
  }
  cv.best = select_lambda(cv, Select::accuracy);
  return cv;
}

// ---- serialisation (the model payload) --------------------------------------------------------
inline std::string to_payload(const Model& m) {
  nlohmann::json j;
  j["format"] = kFormat;
  j["places"] = m.places;
  j["columns"] = m.columns;
  j["mean"] = m.mean;
  j["sd"] = m.sd;
  j["dropped"] = m.dropped;
  j["lambda"] = m.lambda;
  if (m.clip > 0) j["clip"] = m.clip;
  j["weights"] = m.weights;
  j["iterations"] = m.iterations;
  j["converged"] = m.converged;
  return j.dump();
}

inline Model from_payload(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw LrError(std::string("the model payload is not JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", "") != kFormat)
    throw LrError(std::string("the model payload is not in the format ") + kFormat);
  Model m;
  try {
    m.places = j.at("places").get<std::vector<std::string>>();
    m.columns = j.at("columns").get<std::vector<std::string>>();
    m.mean = j.at("mean").get<std::vector<double>>();
    m.sd = j.at("sd").get<std::vector<double>>();
    m.dropped = j.value("dropped", std::vector<std::string>{});
    m.lambda = j.at("lambda").get<double>();
    m.clip = j.value("clip", 0.0);
    m.weights = j.at("weights").get<Matrix>();
    m.iterations = j.value("iterations", 0);
    m.converged = j.value("converged", true);
  } catch (const std::exception& e) {
    throw LrError(std::string("the model payload is incomplete: ") + e.what());
  }
  if (!(m.clip >= 0)) throw LrError("the model payload's clip is negative");
  if (m.places.size() < 2 || m.mean.size() != m.columns.size() || m.sd.size() != m.columns.size() ||
      m.weights.size() != m.places.size())
    throw LrError("the model payload's sizes disagree");
  for (auto& w : m.weights)
    if (w.size() != 1 + m.columns.size()) throw LrError("the model payload's sizes disagree");
  for (double s : m.sd)
    if (!(s > 0)) throw LrError("the model payload has a column with sd <= 0");
  for (std::size_t j2 = 0; j2 < m.columns.size(); ++j2) m.source.push_back(j2);
  return m;
}

}  // namespace ctx3d::place_lr
