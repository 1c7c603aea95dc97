// G = X S^T for the fast predictor, with AVX2 and FMA. This file alone is compiled with
// -mavx2 -mfma (plugins/CMakeLists.txt) and is only called after a run-time check of the
// CPU. It shares no Eigen or PCL types with anything (raw float pointers only) and has no
// inline functions visible outside it, so the wider instructions cannot leak into code
// built for baseline x86-64 (docs/architecture.md, "Build flags").
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "svm_gemm.hpp"

namespace ctx3d::svm {

namespace {
inline float hsum(__m256 v) {
  __m128 lo = _mm256_castps256_ps128(v), hi = _mm256_extractf128_ps(v, 1);
  __m128 s = _mm_add_ps(lo, hi);
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
  return _mm_cvtss_f32(s);
}

// One R x Q block of dot products: R rows of x against Q rows of s.
template <int R, int Q>
void block(const float* x, const float* s, std::size_t dp, std::size_t m, float* g) {
  __m256 acc[R][Q];
  for (auto& r : acc)
    for (auto& a : r) a = _mm256_setzero_ps();
  for (std::size_t k = 0; k < dp; k += 8) {
    __m256 a[R];
    for (int r = 0; r < R; ++r) a[r] = _mm256_loadu_ps(x + r * dp + k);
    for (int q = 0; q < Q; ++q) {
      __m256 b = _mm256_loadu_ps(s + q * dp + k);
      for (int r = 0; r < R; ++r) acc[r][q] = _mm256_fmadd_ps(a[r], b, acc[r][q]);
    }
  }
  for (int r = 0; r < R; ++r)
    for (int q = 0; q < Q; ++q) g[r * m + q] = hsum(acc[r][q]);
}

// R rows of x against mj rows of s; g has row stride ldg.
template <int R>
void rows(const float* x, const float* s, std::size_t mj, std::size_t dp, std::size_t ldg, float* g) {
  std::size_t j = 0;
  for (; j + 4 <= mj; j += 4) block<R, 4>(x, s + j * dp, dp, ldg, g + j);
  for (; j < mj; ++j) block<R, 1>(x, s + j * dp, dp, ldg, g + j);
}
}  // namespace

// x: n rows, s: m rows, both with stride `dp` floats (a multiple of 8, zero padded);
// g: n x m, row-major. 3 x 4 register blocks (12 accumulators, 3 + 1 operands: the 16
// ymm registers), 8 lanes along the feature axis.
void gemm_xst_avx2(const float* x, std::size_t n, const float* s, std::size_t m, std::size_t dp, float* g) {
  // Panels of support vectors small enough to stay in L2 while every row of x passes over
  // them: s is then read from L3 once per call instead of once per 3 rows.
  const std::size_t panel = std::max<std::size_t>(4, (96 * 1024 / (dp * sizeof(float))) / 4 * 4);
  for (std::size_t j0 = 0; j0 < m; j0 += panel) {
    std::size_t mj = std::min(panel, m - j0);
    std::size_t i = 0;
    for (; i + 3 <= n; i += 3) rows<3>(x + i * dp, s + j0 * dp, mj, dp, m, g + i * m + j0);
    for (; i < n; ++i) rows<1>(x + i * dp, s + j0 * dp, mj, dp, m, g + i * m + j0);
  }
}

namespace {
// exp(x) for x <= 0 in float, 8 lanes: x = n ln2 + r (|r| <= ln2 / 2, ln2 split in two
// for the reduction), a degree-6 polynomial for exp(r), 2^n through the exponent bits.
// Relative error about 2e-7; below -87 the result is flushed to 0.
inline __m256 exp_neg(__m256 x) {
  const __m256 lo = _mm256_set1_ps(-87.0f);
  __m256 under = _mm256_cmp_ps(x, lo, _CMP_LT_OQ);
  x = _mm256_max_ps(x, lo);
  __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(5.0000001201e-1f));
  p = _mm256_fmadd_ps(_mm256_mul_ps(p, r), r, _mm256_add_ps(r, _mm256_set1_ps(1.0f)));
  __m256i e = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_andnot_ps(under, _mm256_mul_ps(p, _mm256_castsi256_ps(e)));
}
}  // namespace

// d[r] = sum_j coef[j] exp(-gamma max(0, xx[r] + ss[j] - 2 g[r m + j])): the rest of the
// RBF decision function in one pass over g, instead of five Eigen passes.
void rbf_sum_avx2(const float* g, std::size_t n, std::size_t m, const float* xx, const float* ss, const float* coef,
                  float gamma, float* d) {
  const __m256 ng = _mm256_set1_ps(-gamma), two = _mm256_set1_ps(2.0f), zero = _mm256_setzero_ps();
  for (std::size_t r = 0; r < n; ++r) {
    const float* gr = g + r * m;
    const __m256 x2 = _mm256_set1_ps(xx[r]);
    __m256 acc0 = zero, acc1 = zero;
    std::size_t j = 0;
    for (; j + 16 <= m; j += 16) {
      __m256 t0 = _mm256_fnmadd_ps(two, _mm256_loadu_ps(gr + j), _mm256_add_ps(x2, _mm256_loadu_ps(ss + j)));
      __m256 t1 = _mm256_fnmadd_ps(two, _mm256_loadu_ps(gr + j + 8), _mm256_add_ps(x2, _mm256_loadu_ps(ss + j + 8)));
      acc0 = _mm256_fmadd_ps(_mm256_loadu_ps(coef + j), exp_neg(_mm256_mul_ps(_mm256_max_ps(t0, zero), ng)), acc0);
      acc1 = _mm256_fmadd_ps(_mm256_loadu_ps(coef + j + 8), exp_neg(_mm256_mul_ps(_mm256_max_ps(t1, zero), ng)), acc1);
    }
    float sum = hsum(_mm256_add_ps(acc0, acc1));
    for (; j < m; ++j) {
      float t = xx[r] + ss[j] - 2.0f * gr[j];
      sum += coef[j] * ::expf((t > 0 ? t : 0.0f) * -gamma);  // libm, not an inline instantiation
    }
    d[r] = sum;
  }
}

}  // namespace ctx3d::svm
