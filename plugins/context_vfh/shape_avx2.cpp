// See shape_avx2.hpp. Every operation is the one the scalar path (context_vfh.cpp,
// pair_features) does, in the same order, lane by lane: IEEE add, mul, div and sqrt give
// the same bits in a vector lane as in a scalar register, and without FMA nothing is
// contracted. What a lane cannot decide the same way (PCL's acos tie-break, f0 near a bin
// edge, zero or non-finite input) goes back to the scalar path as kScalar.
#include "shape_avx2.hpp"

#include <immintrin.h>

#include <cmath>

namespace ctx3d::vfh {

namespace {

inline __m256 dot4(__m256 ax, __m256 ay, __m256 az, __m256 bx, __m256 by, __m256 bz) {
  // (x + z) + y, as Eigen's 4-float reduction orders it
  return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(ax, bx), _mm256_mul_ps(az, bz)), _mm256_mul_ps(ay, by));
}
inline __m256 blend(__m256 a, __m256 b, __m256 take_b) { return _mm256_blendv_ps(a, b, take_b); }

// floor(45 ((f + pi) d_pi)) in double, clamped to [0, 44], for 4 lanes.
inline __m128i bin4(__m128 f, __m256d d_pi) {
  __m256d t = _mm256_mul_pd(_mm256_set1_pd(45.0), _mm256_mul_pd(_mm256_add_pd(_mm256_cvtps_pd(f), _mm256_set1_pd(M_PI)), d_pi));
  __m128i b = _mm256_cvttpd_epi32(_mm256_floor_pd(t));
  return _mm_max_epi32(_mm_min_epi32(b, _mm_set1_epi32(44)), _mm_setzero_si128());
}
inline void bins8(__m256 f, __m256d d_pi, int32_t* out) {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), bin4(_mm256_castps256_ps128(f), d_pi));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 4), bin4(_mm256_extractf128_ps(f, 1), d_pi));
}

// The f0 bin from atan2(y, x) evaluated close (same polynomial as context_vfh.cpp's
// atan2_close), or -2 where an edge is within `edge` radians or the input is zero or not
// finite.
inline __m128i f0_bin4(__m128 yf, __m128 xf, __m256d d_pi, __m256d edge) {
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d y = _mm256_cvtps_pd(yf), x = _mm256_cvtps_pd(xf);
  __m256d ax = _mm256_andnot_pd(sign, x), ay = _mm256_andnot_pd(sign, y);
  __m256d mn = _mm256_min_pd(ax, ay), mx = _mm256_max_pd(ax, ay);
  __m256d a = _mm256_div_pd(mn, mx), s = _mm256_mul_pd(a, a);
  __m256d r = _mm256_set1_pd(-0.0040545670071650093);
  const double c[] = {0.021862957571515521, -0.05591232719782574, 0.096421974482630721, -0.13908629647741594,
                      0.1994656568665247,   -0.33329860789833332, 0.99999933558101894};
  for (double k : c) r = _mm256_add_pd(_mm256_mul_pd(r, s), _mm256_set1_pd(k));
  r = _mm256_mul_pd(r, a);
  r = _mm256_blendv_pd(r, _mm256_sub_pd(_mm256_set1_pd(M_PI_2), r), _mm256_cmp_pd(ay, ax, _CMP_GT_OQ));
  r = _mm256_blendv_pd(r, _mm256_sub_pd(_mm256_set1_pd(M_PI), r), _mm256_cmp_pd(x, _mm256_setzero_pd(), _CMP_LT_OQ));
  r = _mm256_blendv_pd(r, _mm256_xor_pd(r, sign), _mm256_cmp_pd(y, _mm256_setzero_pd(), _CMP_LT_OQ));
  __m256d t = _mm256_mul_pd(_mm256_set1_pd(45.0), _mm256_mul_pd(_mm256_add_pd(r, _mm256_set1_pd(M_PI)), d_pi));
  __m256d dist = _mm256_mul_pd(_mm256_andnot_pd(sign, _mm256_sub_pd(t, _mm256_round_pd(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC))),
                               _mm256_set1_pd(2 * M_PI / 45));
  // ok: far from an edge (false for NaN) and |x| + |y| > 0 (false for zero and NaN)
  __m256d ok = _mm256_and_pd(_mm256_cmp_pd(dist, edge, _CMP_GT_OQ),
                             _mm256_cmp_pd(_mm256_add_pd(ax, ay), _mm256_setzero_pd(), _CMP_GT_OQ));
  __m128i b = _mm256_cvttpd_epi32(_mm256_floor_pd(t));
  b = _mm_max_epi32(_mm_min_epi32(b, _mm_set1_epi32(44)), _mm_setzero_si128());
  __m128i okm = _mm256_cvtpd_epi32(_mm256_and_pd(ok, _mm256_set1_pd(1.0)));  // 1 where ok
  okm = _mm_cmpeq_epi32(okm, _mm_set1_epi32(1));
  return _mm_blendv_epi8(_mm_set1_epi32(kScalar), b, okm);
}

}  // namespace

std::size_t shape_bins_avx2(const float* px, const float* py, const float* pz, const float* nx, const float* ny,
                            const float* nz, std::size_t n, const float p1[3], const float n1[3], double d_pi_in,
                            double edge_in, int32_t* b0, int32_t* b1, int32_t* b2) {
  const std::size_t n8 = n / 8 * 8;
  const __m256 p1x = _mm256_set1_ps(p1[0]), p1y = _mm256_set1_ps(p1[1]), p1z = _mm256_set1_ps(p1[2]);
  const __m256 n1x = _mm256_set1_ps(n1[0]), n1y = _mm256_set1_ps(n1[1]), n1z = _mm256_set1_ps(n1[2]);
  const __m256 sign = _mm256_set1_ps(-0.0f), zero = _mm256_setzero_ps();
  const __m256d d_pi = _mm256_set1_pd(d_pi_in), edge = _mm256_set1_pd(edge_in);
  for (std::size_t i = 0; i < n8; i += 8) {
    __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(px + i), p1x);
    __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(py + i), p1y);
    __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(pz + i), p1z);
    const __m256 m2x = _mm256_loadu_ps(nx + i), m2y = _mm256_loadu_ps(ny + i), m2z = _mm256_loadu_ps(nz + i);
    __m256 f3 = _mm256_sqrt_ps(dot4(dx, dy, dz, dx, dy, dz));
    __m256 skip = _mm256_cmp_ps(f3, zero, _CMP_EQ_OQ);
    __m256 angle1 = _mm256_div_ps(dot4(n1x, n1y, n1z, dx, dy, dz), f3);
    __m256 angle2 = _mm256_div_ps(dot4(m2x, m2y, m2z, dx, dy, dz), f3);
    __m256 a1 = _mm256_andnot_ps(sign, angle1), a2 = _mm256_andnot_ps(sign, angle2);
    // PCL: |a1 - a2| > 1e-5 ? a1 < a2 : acos(a1) > acos(a2); the tie (and NaN) goes scalar
    __m256 decided = _mm256_cmp_ps(_mm256_andnot_ps(sign, _mm256_sub_ps(a1, a2)), _mm256_set1_ps(1e-5f), _CMP_GT_OQ);
    __m256 swap = _mm256_cmp_ps(a1, a2, _CMP_LT_OQ);
    __m256 ux = blend(n1x, m2x, swap), uy = blend(n1y, m2y, swap), uz = blend(n1z, m2z, swap);
    __m256 tx = blend(m2x, n1x, swap), ty = blend(m2y, n1y, swap), tz = blend(m2z, n1z, swap);
    __m256 flip = _mm256_and_ps(swap, sign);
    dx = _mm256_xor_ps(dx, flip);
    dy = _mm256_xor_ps(dy, flip);
    dz = _mm256_xor_ps(dz, flip);
    __m256 f2 = blend(angle1, _mm256_xor_ps(angle2, sign), swap);
    __m256 vx = _mm256_sub_ps(_mm256_mul_ps(dy, uz), _mm256_mul_ps(dz, uy));
    __m256 vy = _mm256_sub_ps(_mm256_mul_ps(dz, ux), _mm256_mul_ps(dx, uz));
    __m256 vz = _mm256_sub_ps(_mm256_mul_ps(dx, uy), _mm256_mul_ps(dy, ux));
    __m256 vn = _mm256_sqrt_ps(dot4(vx, vy, vz, vx, vy, vz));
    skip = _mm256_or_ps(skip, _mm256_cmp_ps(vn, zero, _CMP_EQ_OQ));
    vx = _mm256_div_ps(vx, vn);
    vy = _mm256_div_ps(vy, vn);
    vz = _mm256_div_ps(vz, vn);
    __m256 wx = _mm256_sub_ps(_mm256_mul_ps(uy, vz), _mm256_mul_ps(uz, vy));
    __m256 wy = _mm256_sub_ps(_mm256_mul_ps(uz, vx), _mm256_mul_ps(ux, vz));
    __m256 wz = _mm256_sub_ps(_mm256_mul_ps(ux, vy), _mm256_mul_ps(uy, vx));
    __m256 f1 = dot4(vx, vy, vz, tx, ty, tz);
    __m256 y0 = dot4(wx, wy, wz, tx, ty, tz);
    __m256 x0 = dot4(ux, uy, uz, tx, ty, tz);
    __m256d d_pi_v = d_pi;
    _mm_storeu_si128(reinterpret_cast<__m128i*>(b0 + i),
                     f0_bin4(_mm256_castps256_ps128(y0), _mm256_castps256_ps128(x0), d_pi_v, edge));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(b0 + i + 4),
                     f0_bin4(_mm256_extractf128_ps(y0, 1), _mm256_extractf128_ps(x0, 1), d_pi_v, edge));
    bins8(f1, d_pi_v, b1 + i);
    bins8(f2, d_pi_v, b2 + i);
    // A skipped pair is skipped whatever else holds (the scalar path returns before the
    // tie-break matters only when f3 == 0; a tie with vn == 0 is left to it).
    int sk = _mm256_movemask_ps(skip), undecided = _mm256_movemask_ps(_mm256_andnot_ps(decided, _mm256_cmp_ps(zero, zero, _CMP_EQ_OQ)));
    if (sk | undecided)
      for (int l = 0; l < 8; ++l) {
        if (undecided >> l & 1) b0[i + l] = kScalar;
        else if (sk >> l & 1) b0[i + l] = kSkip;
      }
  }
  return n8;
}

}  // namespace ctx3d::vfh
