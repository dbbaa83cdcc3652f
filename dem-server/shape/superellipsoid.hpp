// Super-ellipsoid particle geometry (MODEL.md section 1): validation, the integral properties
// the DEM and the drag and heat laws need (volume, inertia, surface, d_p, phi, A(n), phi_perp),
// the support map, the sub-particle split for the voidage (MODEL.md Eq. 7) and the potential
// the contact solver iterates on (shape/potential.hpp).
//
// Body frame: axis z is the particle axis,
//     F(x) = (|x/a|^s2 + |y/b|^s2)^(s1/s2) + |z/c|^s1,   surface F = 1        (MODEL.md Eq. 1)
// The paper's cylinders are a = b = 1 mm, c = 3 mm, s1 = 20, s2 = 2. s1 = s2 = 2 is an
// ellipsoid, with a = b = c a sphere. A Shape is built once per particle type (the
// constructor integrates the surface and tabulates the projected area: 12 ms for the paper's
// cylinder, 180 ms when the cross-section is not a circle) and is then read-only, safe to
// share between threads.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "shape/potential.hpp"

namespace bedsim::dem {

/// Semi-axes a, b, c (m) and blockiness s1 (axial), s2 (cross-section) (-).
struct ShapeParams {
  double a, b, c, s1, s2;
};

/// One slab of a particle cut across its axis, for the voidage (MODEL.md Eq. 7).
struct SubParticle {
  double z;                ///< centroid of the slab on the body axis, m (body frame)
  double volume_fraction;  ///< slab volume / particle volume, -
};

/// Invalid shape input: says which parameter, its value and the accepted range.
class ShapeError : public std::invalid_argument {
 public:
  explicit ShapeError(const std::string& message) : std::invalid_argument(message) {}
};

class Shape {
 public:
  /// Largest accepted blockiness. Above it a super-ellipsoid is a box or cylinder with edges
  /// sharper than any particle we model, and the potential's Hessian (of order s1 / size at
  /// the edge) makes the contact Newton iteration stiff; 100 keeps edge radii ~ 1 % of size.
  static constexpr double kMaxBlockiness = 100.0;
  /// Samples of the projected-area table: along the polar angle between n and the axis when
  /// the cross-section is a circle (a == b, s2 == 2); otherwise a polar x azimuth grid.
  static constexpr int kAreaTablePolar = 181;
  static constexpr int kAreaTablePolar2D = 111;
  static constexpr int kAreaTableAzimuth = 81;

  /// Validates p (a, b, c > 0 and finite; 2 <= s1, s2 <= kMaxBlockiness) and precomputes
  /// every property below. Throws ShapeError naming the parameter, its value and the range.
  explicit Shape(const ShapeParams& p);

  const ShapeParams& params() const { return params_; }

  /// Volume, m^3: closed form in Beta functions (Jaklic, Leonardis & Solina 2000, Eq. 2.60;
  /// derived in docs/contact.md).
  double volume() const { return volume_; }
  /// Principal moments of inertia per unit density about the body axes, m^5 (multiply by the
  /// density in kg/m^3 for kg m^2). Closed form in Beta functions.
  const Vec3& inertia_per_density() const { return inertia_per_density_; }
  /// Surface area, m^2: double-exponential quadrature over the octant, once.
  double surface_area() const { return surface_area_; }
  /// d_p, m: diameter of the sphere of equal volume.
  double equivalent_diameter() const { return equivalent_diameter_; }
  /// Sphericity phi = pi d_p^2 / surface (-), MODEL.md section 1.
  double sphericity() const { return sphericity_; }
  /// Radius of the smallest sphere about the centroid that contains the particle, m
  /// (an upper bound: the farthest surface point, found by support ascent, times 1 + 1e-9).
  double bounding_radius() const { return bounding_radius_; }
  /// Half extents of the oriented bounding box in the body frame, m: (a, b, c).
  Vec3 half_extents() const { return Vec3(params_.a, params_.b, params_.c); }

  /// Projected area A(n), m^2, of the particle's shadow on a plane normal to n.
  /// [in] n_body: direction in the body frame (any length > 0). Interpolated in a table made
  /// once (relative error < 1e-3, tested; exact formula for ellipsoids and spheres).
  double projected_area(const Vec3& n_body) const;
  /// Crosswise sphericity phi_perp = (pi d_p^2 / 4) / A(n) (-), MODEL.md section 1.
  /// [in] n_body: direction in the body frame.
  double crosswise_sphericity(const Vec3& n_body) const;
  /// The same from the projected area A(n) (m^2), where the caller has looked it up already.
  double crosswise_sphericity_of_area(double area) const;
  /// The shadow area computed directly (no table), m^2: the area of the projected convex
  /// outline traced by the support map, refined adaptively in the normal angle until the
  /// estimate is within rel_tol (bracketed by the inscribed and circumscribed polygons).
  /// [in] n_body: direction (body frame, any length > 0); [in] rel_tol: relative tolerance.
  double projected_area_direct(const Vec3& n_body, double rel_tol = 1e-9) const;

  /// Support map: the surface point (body frame, m) that maximises d . x.
  /// [in] d_body: direction in the body frame (need not be unit; zero gives the centre).
  /// Closed form: the support point of a p-norm ball is sgn(d) |d|^(q-1) with 1/p + 1/q = 1,
  /// applied to the nested norm of the super-ellipsoid.
  Vec3 support(const Vec3& d_body) const { return potential_.support(d_body); }
  /// Support function h(d) = max over the particle of d . x (m for a unit d).
  /// [in] d_body: direction in the body frame (need not be unit).
  double support_value(const Vec3& d_body) const { return potential_.support_value(d_body); }

  bool is_sphere() const { return is_sphere_; }
  bool is_ellipsoid() const { return is_ellipsoid_; }

  /// Splits the particle along its axis into `count` slabs of equal thickness 2c/count, from
  /// z = -c upwards; each slab's volume fraction (they sum to 1) and centroid on the axis.
  /// [in] count >= 1 (ShapeError otherwise). Setup-time: allocates.
  std::vector<SubParticle> subparticles(int count) const;

  /// The normalised potential G(x) = R (F(x)^(1/s1) - 1) in the body frame, with R = d_p / 2
  /// (shape/potential.hpp). G is the signed distance for a sphere, convex for every shape.
  const SuperellipsoidPotential& potential() const { return potential_; }

 private:
  void compute_projected_area_table();

  ShapeParams params_;
  SuperellipsoidPotential potential_;
  double volume_ = 0.0;
  Vec3 inertia_per_density_ = Vec3::Zero();
  double surface_area_ = 0.0;
  double equivalent_diameter_ = 0.0;
  double sphericity_ = 0.0;
  double bounding_radius_ = 0.0;
  bool is_sphere_ = false;
  bool is_ellipsoid_ = false;
  bool axisymmetric_ = false;  // a == b and s2 == 2: A(n) depends on the polar angle only
  // A(n) table on the clustered grid described in superellipsoid.cpp; polar-major.
  std::vector<double> area_table_;
  int area_polar_ = 0, area_azimuth_ = 0;
};

}  // namespace bedsim::dem
