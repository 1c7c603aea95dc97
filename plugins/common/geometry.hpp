// Small rigid-transform helpers on ctx3d::Mat4 (row-major 4x4), kept free of fixed-size
// Eigen members so nothing here depends on alignment flags.
#pragma once

#include <array>
#include <cmath>

#include "ctx3d/artifacts.hpp"

namespace ctx3d::geom {

using Vec3 = std::array<float, 3>;

inline Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += static_cast<double>(a[i * 4 + k]) * b[k * 4 + j];
      c[i * 4 + j] = static_cast<float>(s);
    }
  return c;
}
inline Vec3 apply(const Mat4& m, const Vec3& p) {
  return {m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3], m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
          m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11]};
}
inline Vec3 rotate(const Mat4& m, const Vec3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[4] * v[0] + m[5] * v[1] + m[6] * v[2],
          m[8] * v[0] + m[9] * v[1] + m[10] * v[2]};
}
// Inverse of a rigid transform [R t; 0 1] = [R^T, -R^T t].
inline Mat4 inverse_rigid(const Mat4& m) {
  Mat4 r = identity4();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i * 4 + j] = m[j * 4 + i];
  for (int i = 0; i < 3; ++i) r[i * 4 + 3] = -(r[i * 4 + 0] * m[3] + r[i * 4 + 1] * m[7] + r[i * 4 + 2] * m[11]);
  return r;
}
// Quaternion (w, x, y, z) and translation to a transform.
inline Mat4 from_quaternion(double w, double x, double y, double z, double tx, double ty, double tz) {
  double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (n == 0) n = 1;
  w /= n; x /= n; y /= n; z /= n;
  Mat4 m = identity4();
  m[0] = 1 - 2 * (y * y + z * z); m[1] = 2 * (x * y - w * z);     m[2] = 2 * (x * z + w * y);
  m[4] = 2 * (x * y + w * z);     m[5] = 1 - 2 * (x * x + z * z); m[6] = 2 * (y * z - w * x);
  m[8] = 2 * (x * z - w * y);     m[9] = 2 * (y * z + w * x);     m[10] = 1 - 2 * (x * x + y * y);
  m[3] = tx; m[7] = ty; m[11] = tz;
  return m;
}
inline bool is_identity(const Mat4& m, float eps = 1e-6f) {
  Mat4 i = identity4();
  for (int k = 0; k < 16; ++k)
    if (std::fabs(m[k] - i[k]) > eps) return false;
  return true;
}

}  // namespace ctx3d::geom
