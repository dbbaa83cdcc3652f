#include "contact/wall_contact.hpp"

#include <algorithm>
#include <cmath>

namespace bedsim::dem {

namespace {

// A corner of a flat's patch (below) or a point where an edge of the patch crosses the wall:
// its depth below the wall (m) and its position relative to the deepest point (m).
struct PatchVertex {
  double d;
  Vec3 y;
};

// The integrals over the part that penetrates (depth > 0) of a triangle of the patch in which
// the depth and the position vary linearly, in units of the patch's parameter area (the patch
// is the unit square between its four corners, cut into two triangles of area 1/2), added to
// the running sums: wet area, the integrals of depth, depth^2, depth x position, position, and
// position x position^T.
struct PatchSums {
  double area = 0.0, depth = 0.0, depth2 = 0.0;
  Vec3 depth_y = Vec3::Zero(), y = Vec3::Zero();
  Mat3 yy = Mat3::Zero();

  // A triangle over which depth and position are linear, of parameter area a (> 0). The
  // integrals of linear f, g over it: a (f1 + f2 + f3) / 3 and a / 12 (sum f_i g_i + sum f_i
  // sum g_i).
  void add_triangle(const PatchVertex& p, const PatchVertex& q, const PatchVertex& r, double a) {
    const double sd = p.d + q.d + r.d;
    const Vec3 sy = p.y + q.y + r.y;
    area += a;
    depth += a * sd / 3.0;
    depth2 += a / 12.0 * (p.d * p.d + q.d * q.d + r.d * r.d + sd * sd);
    depth_y += a / 12.0 * (p.d * p.y + q.d * q.y + r.d * r.y + sd * sy);
    y += a * sy / 3.0;
    yy += a / 12.0 * (p.y * p.y.transpose() + q.y * q.y.transpose() + r.y * r.y.transpose() +
                      sy * sy.transpose());
  }

  // The wet part of the triangle p, q, r of parameter area a: the triangle clipped to depth >= 0
  // (a triangle or a quadrilateral; the parameter area of each piece is a times its share of
  // the triangle's barycentric area, exact because the cut is a straight line in the parameters).
  void add_wet(const PatchVertex& p, const PatchVertex& q, const PatchVertex& r, double a) {
    const PatchVertex v[3] = {p, q, r};
    PatchVertex out[4];
    double w[4][3];  // barycentric coordinates of the clipped vertices
    int n = 0;
    for (int i = 0; i < 3; ++i) {
      const PatchVertex& s = v[i];
      const PatchVertex& e = v[(i + 1) % 3];
      if (s.d >= 0.0) {
        out[n] = s;
        w[n][0] = w[n][1] = w[n][2] = 0.0;
        w[n][i] = 1.0;
        ++n;
      }
      if ((s.d >= 0.0) != (e.d >= 0.0)) {
        const double t = s.d / (s.d - e.d);
        out[n] = PatchVertex{0.0, s.y + t * (e.y - s.y)};
        w[n][0] = w[n][1] = w[n][2] = 0.0;
        w[n][i] = 1.0 - t;
        w[n][(i + 1) % 3] = t;
        ++n;
      }
    }
    for (int k = 1; k + 1 < n; ++k) {
      // the fan's triangle (0, k, k + 1): its share of the barycentric area
      const double share = std::fabs((w[k][0] - w[0][0]) * (w[k + 1][1] - w[0][1]) -
                                     (w[k + 1][0] - w[0][0]) * (w[k][1] - w[0][1]));
      if (share > 0.0) add_triangle(out[0], out[k], out[k + 1], a * share);
    }
  }
};

// The contact of a flat face or straight side lying on a wall. The deepest point of a flat is
// not unique and jumps from one end of it to the other as the particle rocks through level: the
// torque of a single contact point there switches sign in one step, and pins lying on a floor
// or against a wall kept rocking (20-90 rad/s in the poured fixed bed). Over a flat the contact
// is instead an elastic (Winkler) foundation (Johnson, Contact Mechanics, 1985, section 4.3):
// a pressure k_n / A x depth over the part of the flat's patch that penetrates, A the patch's
// area. Its force k_n x (mean depth over the patch) acts at the resultant; all of it follows
// from one energy, k_n / 2 x (mean of depth^2), so a flat rocking on the wall does no net work
// over a cycle (the deepest point's depth at the resultant would: tests/dem/wall_contact_test);
// and the normal dashpot, c_n over the wet area, adds the torque -c_n J omega, which damps the
// rocking (J: the wet area's mean of (s x n)(s x n)^T, s from the resultant), and the tangential
// one, c_t over it, the torque -c_t (tr C - n^T C n) (omega . n) n against a spin about the
// normal, which the single point at the face's centre does not resist (C: the wet area's second
// moment about the resultant; WallPatch, applied in Engine::wall_contact).
//
// The patch is spanned by four material points: the support points in four directions tilted
// by kTilt from the flat's own normal towards the diagonals of a frame fixed in the particle,
// taken onto the flat's plane.
// The flat is told by the particle's c axis (the cylinders' axis): within 45 degrees of the
// wall, the side (normal: -m with its component along c removed; frame: c and the normal x
// c); otherwise the end facing the wall (normal: +-c; frame: the a and b axes). On a flat these
// are its extreme points (the ends of a side, four points of a face's rim), on a curved surface
// points within kTilt x (radius of curvature) of the normal's support point; the depth across
// the patch is taken as linear over the two triangles between them. A curved contact keeps the
// deepest point and its depth (exact there): the foundation enters, continuously, where the
// corners spread over 0.05-0.1 of the smallest semi-axis from the deepest point (radii of
// curvature of 50-100 of it: nearly flat) and the flat is tilted off the wall by less than 2
// kTilt (fully below kTilt, where the deepest point lies on the flat). kTilt: between depth /
// (length of a flat), so that a flat's far end lifts out of the wall before the foundation
// hands over, and sqrt(depth / radius of curvature): 1e-3 for overlaps of 0.1-10 um on
// millimetre particles.
template <class Support, class DepthOf>
void flat_on_wall(const Shape& A, const Mat3& R, const Support& support, const DepthOf& depth_of,
                  const Vec3& deepest, double depth, const Vec3& m, ContactPoint& out,
                  WallPatch* patch) {
  constexpr double kTilt = 1e-3;
  const Vec3 c = R.col(2);
  const double mc = m.dot(c);
  Vec3 normal, t1, t2;  // the flat's outward normal (towards the wall) and its frame
  double off;           // sine of the flat's tilt off the wall
  if (std::fabs(mc) <= std::sqrt(0.5)) {
    normal = (mc * c - m).normalized();
    t1 = c;
    t2 = normal.cross(c);
    off = std::fabs(mc);
  } else {
    normal = mc > 0.0 ? Vec3(-c) : c;
    t1 = R.col(0);
    t2 = R.col(1);
    off = std::sqrt(std::max(0.0, 1.0 - mc * mc));
  }
  const double tilted = std::clamp(2.0 - off / kTilt, 0.0, 1.0);
  if (!(tilted > 0.0)) return;
  // The corners are taken onto the flat's plane (through its support point, normal to
  // `normal`): a super-ellipsoid's flat rounds off towards its rim, by 0.11 um at the corners of
  // the paper's side, which would take 11 % off the mean depth of a level flat 1 um deep.
  const Vec3 centre = support(normal);
  PatchVertex corner[2][2];
  double spread = 0.0;  // farthest corner from the deepest point, m
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      Vec3 x = support(normal + kTilt * ((2.0 * i - 1.0) * t1 + (2.0 * j - 1.0) * t2));
      spread = std::max(spread, (x - deepest).norm());
      x += normal.dot(centre - x) * normal;
      corner[i][j] = PatchVertex{depth_of(x), x - deepest};
    }
  }
  const ShapeParams& p = A.params();
  const double size = std::min({p.a, p.b, p.c});
  const double flat =
      tilted * std::clamp((spread - 0.05 * size) / (0.05 * size), 0.0, 1.0);
  if (!(flat > 0.0)) return;
  PatchSums sums;
  sums.add_wet(corner[0][0], corner[1][0], corner[1][1], 0.5);
  sums.add_wet(corner[0][0], corner[1][1], corner[0][1], 0.5);
  if (!(sums.depth > 0.0 && sums.area > 0.0)) {
    // No corner below the wall (the deepest point lies between them, on a flat tilted by more
    // than kTilt): the foundation holds nothing.
    out.overlap *= 1.0 - flat;
    out.point = deepest + (0.5 * depth) * m;
    if (patch) patch->mean_square_depth = out.overlap * out.overlap;
    return;
  }
  const Vec3 at = sums.depth_y / sums.depth;  // the resultant, from the deepest point
  const Vec3 on_flat = at - m.dot(at) * m;    // at the deepest point's depth
  out.point = (1.0 - flat) * out.point + flat * (deepest + on_flat + (0.5 * depth) * m);
  out.overlap = (1.0 - flat) * depth + flat * sums.depth;
  if (patch) {
    patch->mean_square_depth = (1.0 - flat) * depth * depth + flat * sums.depth2;
    // The wet area's second moment about the resultant, turned into J = [n]x C [n]x^T.
    const Vec3 mean_y = sums.y / sums.area;
    const Mat3 C = sums.yy / sums.area - mean_y * mean_y.transpose() +
                   (mean_y - at) * (mean_y - at).transpose();
    Mat3 N;
    N << 0.0, -m[2], m[1], m[2], 0.0, -m[0], -m[1], m[0], 0.0;
    patch->rocking = flat * (N * C * N.transpose());
    patch->twist = flat * (C.trace() - m.dot(C * m));
  }
}

}  // namespace

ContactStatus plane_contact(const Shape& A, const Pose& pa, const Vec3& plane_point,
                            const Vec3& plane_normal, ContactPoint& out, WallPatch* patch) {
  const Mat3& R = pa.rotation;
  const Vec3& m = plane_normal;
  const auto support = [&](const Vec3& d) {
    return Vec3(pa.position + R * A.support(R.transpose() * d));
  };
  const Vec3 deepest = support(-m);
  const double depth = m.dot(plane_point - deepest);
  out.normal = -m;
  out.overlap = depth;
  out.point = deepest + (0.5 * depth) * m;
  if (patch) *patch = WallPatch{depth * depth, Mat3::Zero(), 0.0};
  if (!(depth > 0.0)) return ContactStatus::Separated;
  if (A.is_sphere()) return ContactStatus::Touching;
  flat_on_wall(A, R, support, [&](const Vec3& x) { return m.dot(plane_point - x); }, deepest,
               depth, m, out, patch);
  return out.overlap > 0.0 ? ContactStatus::Touching : ContactStatus::Separated;
}

ContactStatus cylinder_inside_contact(const Shape& A, const Pose& pa, const Vec3& axis_point,
                                      const Vec3& axis_dir, double radius, ContactPoint& out,
                                      WallPatch* patch) {
  Vec3 c = pa.position - axis_point;
  c -= c.dot(axis_dir) * axis_dir;
  const double cn = c.norm();
  // Start across the axis towards the centre (any direction if the centre is on the axis).
  Vec3 u;
  if (cn > 0.0) {
    u = c / cn;
  } else {
    const Vec3 helper = std::fabs(axis_dir[0]) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    u = axis_dir.cross(helper).normalized();
  }
  // Support ascent: x = support(u), u <- the radial direction of x. The distance of x from
  // the axis never decreases (|x_r| >= u_new . x_new = h(u_new) >= u_new . x_old = |x_r|), and
  // the offset of x across u shrinks by about (particle's radius of curvature) / radius per
  // step. Stop when offset^2 / (2 distance), the distance still to gain, is below tol.
  const double tol = 1e-12 * radius;
  Vec3 deepest = pa.position, radial = u;
  double dist = -INFINITY;
  for (int it = 0; it < 100; ++it) {
    const Vec3 x = pa.position + pa.rotation * A.support(pa.rotation.transpose() * u);
    Vec3 r = x - axis_point;
    r -= r.dot(axis_dir) * axis_dir;
    const double len = r.norm();
    if (!(len > 0.0)) break;
    if (len > dist) {
      dist = len;
      deepest = x;
      radial = r / len;
    }
    const double offset = (r - r.dot(u) * u).norm();
    if (offset * offset <= 2.0 * len * tol) break;
    u = r / len;
  }
  const double depth = dist - radius;
  out.normal = radial;
  out.overlap = depth;
  out.point = deepest - (0.5 * depth) * radial;
  if (patch) *patch = WallPatch{depth * depth, Mat3::Zero(), 0.0};
  if (!(depth > 0.0)) return ContactStatus::Separated;
  if (A.is_sphere()) return ContactStatus::Touching;
  // A flat face or straight side against the wall (flat_on_wall): the wall's normal at the
  // deepest point, the corners' depths against the curved wall.
  const Mat3& R = pa.rotation;
  const auto support = [&](const Vec3& d) {
    return Vec3(pa.position + R * A.support(R.transpose() * d));
  };
  const auto depth_of = [&](const Vec3& x) {
    Vec3 r = x - axis_point;
    r -= r.dot(axis_dir) * axis_dir;
    return r.norm() - radius;
  };
  flat_on_wall(A, R, support, depth_of, deepest, depth, -radial, out, patch);
  return out.overlap > 0.0 ? ContactStatus::Touching : ContactStatus::Separated;
}

}  // namespace bedsim::dem
