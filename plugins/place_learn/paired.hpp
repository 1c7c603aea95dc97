// Paired comparison of two place classifiers on the same rooms, for place.compare
// (plugins/place_learn/classify.cpp), header-only so the tests check the arithmetic on
// hand-computed cases.
//
// Per room i, a_i = 1 when method A names its place right, b_i likewise for B; the
// difference of accuracies is mean(a_i - b_i). Only the discordant rooms carry evidence:
//   b = rooms only A gets right, c = rooms only B gets right.
// McNemar's exact test: under "A and B are equally good", each of the n = b + c discordant
// rooms is A's with probability 1/2, so b ~ Binomial(n, 1/2); the two-sided p-value is
//   p = min(1, 2 * P(X <= min(b, c))),  X ~ Binomial(n, 1/2)     (p = 1 when n = 0).
// The interval of the difference is the percentile interval of the paired bootstrap over
// rooms (resample rooms with replacement, keep each room's pair of outcomes together):
//   exact:     the bootstrap distribution itself, not a sample of it. A resample of the
//              N rooms holds X rooms of kind "only A", Y of kind "only B" and N - X - Y
//              concordant ones, (X, Y, rest) ~ Multinomial(N; b/N, c/N, 1 - (b + c)/N), and
//              its difference is (X - Y) / N; the interval is its alpha/2 and 1 - alpha/2
//              quantiles (smallest v with P(D <= v) >= q). What infinitely many resamples
//              would give: no Monte Carlo error and no seed.
//   bootstrap: R resamples drawn with a seeded std::mt19937_64 (unbiased rejection for
//              the room index, so the draws do not depend on the standard library) and
//              the same quantile definition on their empirical distribution.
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

namespace ctx3d::place_paired {

struct PairedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// log C(n, k)
inline double log_choose(int n, int k) {
  return std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
}

// Two-sided exact McNemar p-value from the discordant counts.
inline double mcnemar_exact(int b, int c) {
  if (b < 0 || c < 0) throw PairedError("discordant counts must not be negative");
  const int n = b + c;
  if (n == 0) return 1.0;
  const int k = std::min(b, c);
  if (2 * k == n) return 1.0;  // b = c: the tail holds at least half the mass
  if (n <= 1000) {
    // C(n, j) / 2^n by the recurrence t_{j+1} = t_j (n - j) / (j + 1): exact for the small
    // counts of a room comparison (b = 4, c = 6 gives 0.75390625, not 0.7539062500000002).
    double t = std::ldexp(1.0, -n), s = 0;
    for (int j = 0; j <= k; ++j) {
      s += t;
      t = t * (n - j) / (j + 1);
    }
    return std::min(1.0, 2.0 * s);
  }
  // P(X <= k) summed in log space from the largest term (k < n/2, terms grow with j).
  const double ln2 = std::log(2.0);
  const double top = log_choose(n, k) - n * ln2;
  double s = 0;
  for (int j = 0; j <= k; ++j) s += std::exp(log_choose(n, j) - n * ln2 - top);
  return std::min(1.0, 2.0 * std::exp(top) * s);
}

struct Counts {
  int rooms = 0;    // N, rooms both methods were scored on
  int correct_a = 0, correct_b = 0;
  int only_a = 0;   // b
  int only_b = 0;   // c
  double acc_a() const { return rooms ? static_cast<double>(correct_a) / rooms : 0.0; }
  double acc_b() const { return rooms ? static_cast<double>(correct_b) / rooms : 0.0; }
  double diff() const { return rooms ? static_cast<double>(only_a - only_b) / rooms : 0.0; }
};

inline Counts count(const std::vector<bool>& a, const std::vector<bool>& b) {
  if (a.size() != b.size()) throw PairedError("the two methods are scored on different numbers of rooms");
  Counts k;
  k.rooms = static_cast<int>(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    k.correct_a += a[i], k.correct_b += b[i];
    k.only_a += a[i] && !b[i];
    k.only_b += !a[i] && b[i];
  }
  return k;
}

// The q-quantile (smallest value with cumulative probability >= q) of a discrete
// distribution given as value -> probability (a small tolerance absorbs rounding).
inline double quantile(const std::map<int, double>& dist, double q) {
  double cum = 0;
  for (auto& [v, pr] : dist) {
    cum += pr;
    if (cum >= q - 1e-12) return v;
  }
  return dist.rbegin()->first;
}

// The exact bootstrap distribution of X - Y (see above), as value -> probability.
inline std::map<int, double> exact_bootstrap_distribution(const Counts& k) {
  const int N = k.rooms;
  if (N <= 0) throw PairedError("no rooms");
  std::map<int, double> d;
  const double pa = static_cast<double>(k.only_a) / N, pb = static_cast<double>(k.only_b) / N,
               pc = static_cast<double>(N - k.only_a - k.only_b) / N;
  auto lg = [](double p, int e) { return e == 0 ? 0.0 : (p > 0 ? e * std::log(p) : -INFINITY); };
  const double lfN = std::lgamma(N + 1.0);
  for (int x = 0; x <= N; ++x) {
    if (x > 0 && pa == 0) break;
    for (int y = 0; x + y <= N; ++y) {
      if (y > 0 && pb == 0) break;
      const int z = N - x - y;
      if (z > 0 && pc <= 0) continue;
      double l = lfN - std::lgamma(x + 1.0) - std::lgamma(y + 1.0) - std::lgamma(z + 1.0) + lg(pa, x) + lg(pb, y) +
                 lg(std::max(pc, 0.0), z);
      if (std::isfinite(l)) d[x - y] += std::exp(l);
    }
  }
  return d;
}

struct Interval {
  double lo = 0, hi = 0;
};

// Percentile interval (level 1 - alpha) of the paired difference of accuracies, exact.
inline Interval exact_bootstrap_interval(const Counts& k, double alpha) {
  auto d = exact_bootstrap_distribution(k);
  return {quantile(d, alpha / 2) / k.rooms, quantile(d, 1 - alpha / 2) / k.rooms};
}

// An index in [0, n) from the engine without modulo bias.
inline std::size_t draw(std::mt19937_64& rng, std::size_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t v;
  do v = rng();
  while (v >= limit);
  return static_cast<std::size_t>(v % n);
}

// The same interval from R seeded resamples of the rooms' outcome pairs.
inline Interval sampled_bootstrap_interval(const std::vector<bool>& a, const std::vector<bool>& b, double alpha, int R,
                                           uint64_t seed) {
  if (a.size() != b.size() || a.empty()) throw PairedError("the bootstrap needs the same, non-empty rooms for both");
  if (R < 1) throw PairedError("at least one resample is needed");
  std::mt19937_64 rng(seed);
  const std::size_t N = a.size();
  std::map<int, double> d;
  for (int r = 0; r < R; ++r) {
    int s = 0;
    for (std::size_t i = 0; i < N; ++i) {
      auto j = draw(rng, N);
      s += static_cast<int>(a[j]) - static_cast<int>(b[j]);
    }
    d[s] += 1.0 / R;
  }
  const double n = static_cast<double>(N);
  return {quantile(d, alpha / 2) / n, quantile(d, 1 - alpha / 2) / n};
}

// The verdict in words, by McNemar's test at level alpha.
inline std::string verdict(const std::string& a, const std::string& b, const Counts& k, double p, double alpha) {
  if (p >= alpha) return "no significant difference";
  return k.only_a > k.only_b ? a + " beats " + b : b + " beats " + a;
}

}  // namespace ctx3d::place_paired
