// The arithmetic of place.score, header-only so tests/test_place.cpp checks every method on
// hand-made knowledge bases and probabilities (docs/stages.md#place-score).
//
// A room is described by "features": one per context class i (its score Sc_i) and one per
// pair "a&b" of the knowledge base (Sc_ab = sqrt(Sc_a · Sc_b), the geometric mean: on the
// scale of the singles' scores, and 0 unless both have context). Then per place j:
//  thesis:      Spc_j = Σ_f w_fj Sc_f / Σ_f w_fj                          (eqs. 4.3, 4.4)
//  calibrated:  Sc_f from prior-corrected probabilities, standardised over reference
//               rooms, z_f = (Sc_f - mean_ref) / sd_ref; Spc_j = Σ_f (w_fj - mean_j' w_fj') z_f
//  presence:    eq. 4.4 on ground-truth presence (Sc = 1 present, 0 absent)
//  presence_nb: naive Bayes, uniform prior: log p(j | x) = Σ_i x_i log q_ij + (1 - x_i) log(1 - q_ij) + c,
//               q_ij = p(object i present | place j)
//  calibrated_nb: the calibrated z_i turned into π_i = P(i present | z_i) by a logistic
//               curve fitted on the reference rooms (their labels give presence), then
//               naive Bayes on soft presence: log p(j | room) = Σ_i log(π_i q_ij + (1 - π_i)(1 - q_ij)) + c
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/stage.hpp"

namespace ctx3d::place {

using Weights = std::map<std::string, std::map<std::string, double>>;  // object -> place -> value

struct Kb {
  Weights w;                    // object -> place -> p(place | object); "a&b" rows are pairs
  Weights q;                    // object -> place -> p(object present | place) (column likelihood)
  std::set<std::string> places;
};

inline std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// "a&b" -> (a, b); false for a single class.
inline bool split_pair(const std::string& o, std::string& a, std::string& b) {
  auto amp = o.find('&');
  if (amp == std::string::npos) return false;
  a = trim(o.substr(0, amp));
  b = trim(o.substr(amp + 1));
  return !a.empty() && !b.empty();
}

// A knowledge base from a table: columns object, place, weight (required), likelihood
// (optional; empty cells allowed); other columns (place.kb's source) are ignored.
inline Kb kb_from(const std::vector<std::string>& columns, const std::vector<std::vector<std::string>>& rows,
                  const std::string& where) {
  int co = -1, cp = -1, cw = -1, cq = -1;
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (columns[k] == "object") co = static_cast<int>(k);
    if (columns[k] == "place") cp = static_cast<int>(k);
    if (columns[k] == "weight") cw = static_cast<int>(k);
    if (columns[k] == "likelihood") cq = static_cast<int>(k);
  }
  if (co < 0 || cp < 0 || cw < 0) throw Error(where + ": a knowledge base needs the columns object, place, weight");
  Kb kb;
  auto number = [&](std::size_t r, int c, const char* what) {
    double v;
    try {
      v = std::stod(rows[r][c]);
    } catch (...) {
      throw Error(where + ": row " + std::to_string(r + 1) + ": " + what + " '" + rows[r][c] + "' is not a number");
    }
    return v;
  };
  for (std::size_t r = 0; r < rows.size(); ++r) {
    double v = number(r, cw, "weight");
    if (!std::isfinite(v) || v < 0) throw Error(where + ": row " + std::to_string(r + 1) + ": weight must be >= 0");
    kb.w[rows[r][co]][rows[r][cp]] = v;
    kb.places.insert(rows[r][cp]);
    if (cq >= 0 && !trim(rows[r][cq]).empty()) {
      double q = number(r, cq, "likelihood");
      if (!std::isfinite(q) || q < 0 || q > 1)
        throw Error(where + ": row " + std::to_string(r + 1) + ": likelihood must lie in [0, 1]");
      kb.q[rows[r][co]][rows[r][cp]] = q;
    }
  }
  if (kb.w.empty()) throw Error(where + ": the knowledge base is empty");
  return kb;
}

// Eq. 4.3: Sc = mean p(C) · |C| / |candidates|, C = the candidates with p >= threshold.
inline double thesis_sc(const std::vector<float>& p, double threshold) {
  double sum = 0, n = 0;
  for (float x : p)
    if (x >= threshold) sum += x, n += 1;
  return n > 0 ? (sum / n) * (n / static_cast<double>(p.size())) : 0.0;
}

// Platt probabilities are calibrated to the training prior pi_train (samples.balance keeps
// k = 2 negatives per positive: 1/3); in a room the prior of a candidate being context is
// pi_room. Bayes: odds' = odds · [pi_room / (1 - pi_room)] / [pi_train / (1 - pi_train)].
inline double prior_correct(double p, double pi_train, double pi_room) {
  if (p <= 0) return 0;
  if (p >= 1) return 1;
  double odds = p / (1 - p) * (pi_room / (1 - pi_room)) / (pi_train / (1 - pi_train));
  return odds / (1 + odds);
}

// The calibrated class score: the mean prior-corrected probability over every candidate,
// the expected share of the room's candidates that are the class's context (no threshold).
inline double calibrated_sc(const std::vector<float>& p, double pi_train, double pi_room) {
  if (p.empty()) return 0;
  double s = 0;
  for (float x : p) s += prior_correct(x, pi_train, pi_room);
  return s / static_cast<double>(p.size());
}

// The same from the room's k most likely candidates only (all of them if it has fewer):
// how strongly the room's best places look like the class's context, whatever its size.
// Prior correction is monotone, so the k highest corrected are the k highest p.
inline double calibrated_top_sc(const std::vector<float>& p, double pi_train, double pi_room, std::size_t k) {
  if (p.empty()) return 0;
  std::vector<float> top(p);
  k = std::min(k, top.size());
  std::nth_element(top.begin(), top.begin() + static_cast<long>(k - 1), top.end(), std::greater<float>());
  double s = 0;
  for (std::size_t i = 0; i < k; ++i) s += prior_correct(top[i], pi_train, pi_room);
  return s / static_cast<double>(k);
}

// A pair's score from its classes' scores: the geometric mean.
inline double pair_score(double a, double b) { return std::sqrt(std::max(0.0, a) * std::max(0.0, b)); }

// Mean and sample standard deviation (n - 1) of a feature over the reference rooms.
struct Standard {
  double mean = 0, sd = 0;
  std::size_t n = 0;
  bool usable() const { return n >= 2 && sd > 1e-12; }
  double z(double v) const { return usable() ? (v - mean) / sd : 0.0; }
};
inline Standard standard(const std::vector<double>& v) {
  Standard s;
  s.n = v.size();
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  if (v.size() < 2) return s;
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
  return s;
}

inline double value_of(const std::map<std::string, double>& v, const std::string& f) {
  auto it = v.find(f);
  return it == v.end() ? 0.0 : it->second;
}

// Eq. 4.4 normalised: Spc_j = Σ_f w_fj v_f / Σ_f w_fj (missing weights and values are 0).
inline std::map<std::string, double> thesis_places(const Kb& kb, const std::map<std::string, double>& v,
                                                   const std::vector<std::string>& features) {
  std::map<std::string, double> score;
  for (auto& p : kb.places) {
    double num = 0, den = 0;
    for (auto& f : features) {
      auto& row = kb.w.at(f);
      double w = row.count(p) ? row.at(p) : 0.0;
      num += w * value_of(v, f);
      den += w;
    }
    score[p] = den > 0 ? num / den : 0.0;
  }
  return score;
}

// Centred weights: c_fj = w_fj - mean of w_f over the places f has rows for (an object
// that is everywhere adds nothing); a place f has no row for gets no vote from f.
inline std::map<std::string, double> centred(const std::map<std::string, double>& row) {
  double m = 0;
  for (auto& [p, w] : row) m += w;
  m /= row.empty() ? 1.0 : static_cast<double>(row.size());
  std::map<std::string, double> c;
  for (auto& [p, w] : row) c[p] = w - m;
  return c;
}
// Spc_j = Σ_f c_fj z_f.
inline std::map<std::string, double> centred_places(const Kb& kb, const std::map<std::string, double>& z,
                                                    const std::vector<std::string>& features) {
  std::map<std::string, double> score;
  for (auto& p : kb.places) score[p] = 0;
  for (auto& f : features) {
    double zf = value_of(z, f);
    for (auto& [p, c] : centred(kb.w.at(f))) score[p] += c * zf;
  }
  return score;
}

// Log-likelihoods per place to posteriors (a uniform prior), without overflow.
inline std::map<std::string, double> posterior(const std::map<std::string, double>& logp) {
  double mx = -1e300, z = 0;
  for (auto& [p, l] : logp) mx = std::max(mx, l);
  for (auto& [p, l] : logp) z += std::exp(l - mx);
  std::map<std::string, double> post;
  for (auto& [p, l] : logp) post[p] = std::exp(l - mx) / z;
  return post;
}

// Naive Bayes on presence and absence, uniform prior over the places: the posterior per
// place. q is clamped to [1e-6, 1 - 1e-6]; every feature must have q for every place.
inline std::map<std::string, double> nb_places(const Kb& kb, const std::map<std::string, double>& x,
                                               const std::vector<std::string>& features) {
  std::map<std::string, double> logp;
  for (auto& p : kb.places) {
    double l = 0;
    for (auto& f : features) {
      double q = std::min(1 - 1e-6, std::max(1e-6, kb.q.at(f).at(p)));
      l += value_of(x, f) > 0.5 ? std::log(q) : std::log(1 - q);
    }
    logp[p] = l;
  }
  return posterior(logp);
}

// calibrated_nb: P(class present | standardised score z), a logistic curve fitted on the
// reference rooms, whose labels say whether each holds the class's context. Newton's
// method on the log-likelihood with an L2 penalty l2 on the slope (separable rooms keep a
// finite slope). Not usable (no vote) when the reference rooms are all one way.
struct Presence {
  double a = 0, b = 0;  // P = 1 / (1 + exp(-(a + b z)))
  bool usable = false;
  double p(double z) const { return 1 / (1 + std::exp(-(a + b * z))); }
};
inline Presence fit_presence(const std::vector<double>& z, const std::vector<int>& y, double l2) {
  Presence f;
  std::size_t pos = 0;
  for (int v : y) pos += v > 0;
  if (z.size() < 2 || pos == 0 || pos == y.size()) return f;
  f.a = std::log((pos + 0.5) / (y.size() - pos + 0.5));
  for (int it = 0; it < 100; ++it) {
    double ga = 0, gb = -l2 * f.b, haa = 0, hab = 0, hbb = l2;  // gradient, minus the Hessian
    for (std::size_t i = 0; i < z.size(); ++i) {
      double p = f.p(z[i]), r = (y[i] > 0 ? 1.0 : 0.0) - p, w = p * (1 - p);
      ga += r;
      gb += r * z[i];
      haa += w;
      hab += w * z[i];
      hbb += w * z[i] * z[i];
    }
    double det = haa * hbb - hab * hab;
    if (!(det > 1e-15)) break;
    double da = (hbb * ga - hab * gb) / det, db = (haa * gb - hab * ga) / det;
    f.a += da;
    f.b += db;
    if (std::fabs(da) + std::fabs(db) < 1e-10) break;
  }
  f.usable = std::isfinite(f.a) && std::isfinite(f.b);
  return f;
}

// Naive Bayes on soft presence (virtual evidence), uniform prior over the places:
// log p(j | room) = Σ_f log(π_f q_fj + (1 - π_f)(1 - q_fj)) + c, with π_f = P(f present),
// q clamped to [0.01, 0.99] so one object never rules a place out. The posterior per place.
inline std::map<std::string, double> soft_nb_places(const Kb& kb, const std::map<std::string, double>& pi,
                                                    const std::vector<std::string>& features) {
  std::map<std::string, double> logp;
  for (auto& p : kb.places) {
    double l = 0;
    for (auto& f : features) {
      auto it = pi.find(f);
      if (it == pi.end()) continue;
      double q = std::min(0.99, std::max(0.01, kb.q.at(f).at(p)));
      l += std::log(it->second * q + (1 - it->second) * (1 - q));
    }
    logp[p] = l;
  }
  return posterior(logp);
}

// Arg max; exact ties go to the alphabetically first place (deterministic).
inline std::string argmax(const std::map<std::string, double>& score) {
  std::string best;
  for (auto& [p, v] : score)
    if (best.empty() || v > score.at(best)) best = p;
  return best;
}

// Wilson score interval of k successes in n trials (z = 1.96: 95%).
inline std::pair<double, double> wilson(double k, double n, double z = 1.959963984540054) {
  if (n <= 0) return {0, 1};
  double p = k / n, z2 = z * z, d = 1 + z2 / n;
  double c = (p + z2 / (2 * n)) / d, h = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / d;
  return {std::max(0.0, c - h), std::min(1.0, c + h)};
}

// Ground-truth presence: the class's labels have at least min_points points in the cloud
// and in Scene::removed together (an object taken out by scene.remove_objects was there).
inline bool present(const Scene& s, const std::string& cls, std::size_t min_points) {
  std::set<uint32_t> labels;
  for (auto& [l, name] : s.classes)
    if (l != 0 && name == cls) labels.insert(l);
  if (labels.empty()) return false;
  std::size_t n = 0;
  for (auto& p : s.cloud->points) n += labels.count(p.label);
  if (s.removed)
    for (auto& p : s.removed->points) n += labels.count(p.label);
  return n >= min_points;
}

}  // namespace ctx3d::place
