#include "contact/obb.hpp"

#include <algorithm>
#include <cmath>

namespace bedsim::dem {
namespace {

// The separating-axis test in A's frame: R = R_A^T R_B (B's axes as columns), t = B's centre,
// AR = |R| + eps, ea, eb = inflated half extents. Axis k: 0-2 A's faces, 3-5 B's faces,
// 6 + 3 i + j the edge pair a_i x b_j. Returns |t . L| - r_A(L) - r_B(L), positive when axis k
// separates the boxes, with the projected radii written out per axis (Ericson 4.4.1); L is
// unit for the face axes and of length sin(a_i, b_j) for the edge axes.
struct Frame {
  double R[3][3], AR[3][3], t[3], ea[3], eb[3];
};

inline double excess(int k, const Frame& f) {
  const auto& R = f.R;
  const auto& AR = f.AR;
  const double* t = f.t;
  const double* a = f.ea;
  const double* b = f.eb;
  switch (k) {
    case 0:
    case 1:
    case 2: {
      const int i = k;
      return std::fabs(t[i]) - (a[i] + b[0] * AR[i][0] + b[1] * AR[i][1] + b[2] * AR[i][2]);
    }
    case 3:
    case 4:
    case 5: {
      const int j = k - 3;
      const double proj = t[0] * R[0][j] + t[1] * R[1][j] + t[2] * R[2][j];
      return std::fabs(proj) - (a[0] * AR[0][j] + a[1] * AR[1][j] + a[2] * AR[2][j] + b[j]);
    }
    case 6:
      return std::fabs(t[2] * R[1][0] - t[1] * R[2][0]) -
             (a[1] * AR[2][0] + a[2] * AR[1][0] + b[1] * AR[0][2] + b[2] * AR[0][1]);
    case 7:
      return std::fabs(t[2] * R[1][1] - t[1] * R[2][1]) -
             (a[1] * AR[2][1] + a[2] * AR[1][1] + b[0] * AR[0][2] + b[2] * AR[0][0]);
    case 8:
      return std::fabs(t[2] * R[1][2] - t[1] * R[2][2]) -
             (a[1] * AR[2][2] + a[2] * AR[1][2] + b[0] * AR[0][1] + b[1] * AR[0][0]);
    case 9:
      return std::fabs(t[0] * R[2][0] - t[2] * R[0][0]) -
             (a[0] * AR[2][0] + a[2] * AR[0][0] + b[1] * AR[1][2] + b[2] * AR[1][1]);
    case 10:
      return std::fabs(t[0] * R[2][1] - t[2] * R[0][1]) -
             (a[0] * AR[2][1] + a[2] * AR[0][1] + b[0] * AR[1][2] + b[2] * AR[1][0]);
    case 11:
      return std::fabs(t[0] * R[2][2] - t[2] * R[0][2]) -
             (a[0] * AR[2][2] + a[2] * AR[0][2] + b[0] * AR[1][1] + b[1] * AR[1][0]);
    case 12:
      return std::fabs(t[1] * R[0][0] - t[0] * R[1][0]) -
             (a[0] * AR[1][0] + a[1] * AR[0][0] + b[1] * AR[2][2] + b[2] * AR[2][1]);
    case 13:
      return std::fabs(t[1] * R[0][1] - t[0] * R[1][1]) -
             (a[0] * AR[1][1] + a[1] * AR[0][1] + b[0] * AR[2][2] + b[2] * AR[2][0]);
    default:
      return std::fabs(t[1] * R[0][2] - t[0] * R[1][2]) -
             (a[0] * AR[1][2] + a[1] * AR[0][2] + b[0] * AR[2][1] + b[1] * AR[2][0]);
  }
}

inline bool separates(int k, const Frame& f) { return excess(k, f) > 0.0; }

// The gap between the boxes along separating axis k (a lower bound on their distance).
inline double gap_along(int k, const Frame& f) {
  if (k < 6) return excess(k, f);
  const int i = (k - 6) / 3, j = (k - 6) % 3;
  const double sin2 = 1.0 - f.R[i][j] * f.R[i][j];
  return sin2 > 1e-12 ? excess(k, f) / std::sqrt(sin2) : 0.0;  // degenerate axis: no claim
}

}  // namespace

bool obb_overlap(const Vec3& half_a, const Pose& pa, const Vec3& half_b, const Pose& pb,
                 std::uint8_t& cached_axis, double margin, double* gap) {
  // Near-parallel edges make a_i x b_j nearly zero; the epsilon keeps round-off in R from
  // turning such a degenerate axis into a false separation.
  constexpr double kEps = 1e-12;
  Frame f{};
  const Mat3 R = pa.rotation.transpose() * pb.rotation;
  const Vec3 t = pa.rotation.transpose() * (pb.position - pa.position);
  for (int i = 0; i < 3; ++i) {
    f.t[i] = t[i];
    f.ea[i] = half_a[i] + margin;
    f.eb[i] = half_b[i] + margin;
    for (int j = 0; j < 3; ++j) {
      f.R[i][j] = R(i, j);
      f.AR[i][j] = std::fabs(R(i, j)) + kEps;
    }
  }
  const int first = cached_axis < 15 ? cached_axis : 0;
  if (separates(first, f)) {
    if (gap) *gap = gap_along(first, f);
    return false;
  }
  // All 15 axes in order, written out (the cached one again: cheaper than a test to skip it).
  int k = -1;
  if (separates(0, f)) {
    k = 0;
  } else if (separates(1, f)) {
    k = 1;
  } else if (separates(2, f)) {
    k = 2;
  } else if (separates(3, f)) {
    k = 3;
  } else if (separates(4, f)) {
    k = 4;
  } else if (separates(5, f)) {
    k = 5;
  } else if (separates(6, f)) {
    k = 6;
  } else if (separates(7, f)) {
    k = 7;
  } else if (separates(8, f)) {
    k = 8;
  } else if (separates(9, f)) {
    k = 9;
  } else if (separates(10, f)) {
    k = 10;
  } else if (separates(11, f)) {
    k = 11;
  } else if (separates(12, f)) {
    k = 12;
  } else if (separates(13, f)) {
    k = 13;
  } else if (separates(14, f)) {
    k = 14;
  }
  if (k < 0) return true;
  cached_axis = static_cast<std::uint8_t>(k);
  if (gap) *gap = gap_along(k, f);
  return false;
}

}  // namespace bedsim::dem
