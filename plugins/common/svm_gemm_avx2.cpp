// G = X S^T for the fast predictor, with AVX2 and FMA. This file alone is compiled with
// -mavx2 -mfma (plugins/CMakeLists.txt) and is only called after a run-time check of the
// CPU. It shares no Eigen or PCL types with anything (raw float pointers only) and has no
// inline functions visible outside it, so the wider instructions cannot leak into code
// built for baseline x86-64 (docs/architecture.md, "Build flags").
#include <immintrin.h>

#include <algorithm>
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

}  // namespace ctx3d::svm
