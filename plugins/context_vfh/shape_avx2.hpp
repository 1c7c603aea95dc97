// The shape bins of VFH's pair features for 8 blob points at a time, with AVX2. Only
// shape_avx2.cpp is built with -mavx2 (no -mfma: a fused multiply-add rounds once, PCL's
// baseline build rounds twice, and the bins must be PCL's). It takes raw float arrays and
// shares no Eigen or PCL types (docs/architecture.md, "Build flags"); context_vfh.cpp calls
// it after a run-time CPU check.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ctx3d::vfh {

constexpr int32_t kSkip = -1;    // PCL skips the pair (coincident points, parallel vectors)
constexpr int32_t kScalar = -2;  // too close to call here: the caller's scalar path decides

// For points i in [0, n8) (n8 = n rounded down to a multiple of 8): the bins (0..44) of
// f0, f1, f2 of pcl::computePairFeatures(p1, n1, p_i, n_i), binned as pcl::VFHEstimation
// bins them, or kSkip / kScalar in b0. Returns n8.
std::size_t shape_bins_avx2(const float* px, const float* py, const float* pz, const float* nx, const float* ny,
                            const float* nz, std::size_t n, const float p1[3], const float n1[3], double d_pi,
                            double edge, int32_t* b0, int32_t* b1, int32_t* b2);

inline bool have_avx2() { return __builtin_cpu_supports("avx2"); }

}  // namespace ctx3d::vfh
