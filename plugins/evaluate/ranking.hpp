// Ranking metrics for the evaluator: E(f) (thesis eq. 3.3), AUROC and average precision
// of one ranking of candidates pooled over scenes, each scene carrying a weight. The
// candidates are sorted once; a bootstrap resample only changes the scene weights (how
// often each scene was drawn), so every resample is one linear pass, never a sort.
// Equal scores form groups that count by their expected value under random tie-breaking,
// so no order of equal scores is favoured (the height competitors have few distinct values).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

namespace ctx3d::eval {

inline const std::vector<double>& fractions() {
  static const std::vector<double> f = {0.01, 0.05, 0.10, 0.20};
  return f;
}

struct Summary {
  std::vector<double> E;  // at fractions()
  double auroc = NAN, ap = NAN, positives = 0, n = 0;
};

class Ranking {
 public:
  // score, label (1 positive, 0 negative) and scene index per candidate.
  Ranking(const std::vector<float>& score, const std::vector<uint8_t>& pos, const std::vector<uint32_t>& scene) {
    std::vector<uint32_t> order(score.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return score[a] > score[b]; });
    pos_.resize(order.size());
    scene_.resize(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      pos_[k] = pos[order[k]];
      scene_[k] = scene[order[k]];
      if (k + 1 == order.size() || score[order[k + 1]] != score[order[k]]) end_.push_back(static_cast<uint32_t>(k + 1));
    }
  }

  // Metrics with scene s counted weight[s] times (all ones: the plain pooled metrics).
  Summary summary(const std::vector<double>& weight, const std::vector<double>& fr = fractions()) const {
    Summary out;
    double n = 0, P = 0;
    for (std::size_t k = 0; k < pos_.size(); ++k) {
      double w = weight[scene_[k]];
      n += w;
      P += w * pos_[k];
    }
    out.n = n;
    out.positives = P;
    out.E.assign(fr.size(), NAN);
    if (P <= 0 || n <= 0) return out;
    double N = n - P;
    std::vector<double> want(fr.size()), got(fr.size(), 0);
    for (std::size_t i = 0; i < fr.size(); ++i) want[i] = fr[i] * n;
    double seen = 0, tp = 0, neg_seen = 0, ap = 0, auc = 0;
    std::size_t begin = 0;
    for (uint32_t end : end_) {
      double g = 0, p = 0;
      for (std::size_t k = begin; k < end; ++k) {
        double w = weight[scene_[k]];
        g += w;
        p += w * pos_[k];
      }
      begin = end;
      if (g <= 0) continue;
      double q = g - p;
      for (std::size_t i = 0; i < fr.size(); ++i) {
        double take = std::min(std::max(want[i] - seen, 0.0), g);
        got[i] += p * take / g;
      }
      // Negatives ranked below this group's positives, ties counting one half.
      auc += p * ((N - neg_seen - q) + 0.5 * q);
      neg_seen += q;
      seen += g;
      tp += p;
      ap += (p / P) * (tp / seen);
    }
    for (std::size_t i = 0; i < fr.size(); ++i) out.E[i] = got[i] / P;
    out.auroc = N > 0 ? auc / (P * N) : NAN;
    out.ap = ap;
    return out;
  }

 private:
  std::vector<uint8_t> pos_;
  std::vector<uint32_t> scene_;
  std::vector<uint32_t> end_;  // one past the last index of each group of equal scores
};

// Wilson score interval of x successes in n trials (95%).
inline std::pair<double, double> wilson(double x, double n, double z = 1.959963984540054) {
  if (n <= 0) return {NAN, NAN};
  double p = x / n, z2 = z * z;
  double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

// The 2.5% and 97.5% points of finite draws (the percentile interval).
inline std::pair<double, double> percentile95(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return {NAN, NAN};
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))]; };
  return {at(0.025), at(0.975)};
}

}  // namespace ctx3d::eval
