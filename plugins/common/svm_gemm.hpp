// The fast predictor's matrix product with wider vectors, chosen at run time.
#pragma once

#include <cstddef>

namespace ctx3d::svm {

// G = X S^T; rows of X (n) and S (m) have stride dp floats (a multiple of 8, zero padded).
// Needs AVX2 and FMA: call only when have_avx2_fma() says so.
void gemm_xst_avx2(const float* x, std::size_t n, const float* s, std::size_t m, std::size_t dp, float* g);
// d[r] = sum_j coef[j] exp(-gamma max(0, xx[r] + ss[j] - 2 g[r m + j])), g n x m row-major.
void rbf_sum_avx2(const float* g, std::size_t n, std::size_t m, const float* xx, const float* ss, const float* coef,
                  float gamma, float* d);

inline bool have_avx2_fma() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

}  // namespace ctx3d::svm
