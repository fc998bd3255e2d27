// Directions and measurement geometries, in the conventions of docs/conventions.md:
// z is the surface normal pointing out of the paint into air; theta is the polar angle from z,
// phi the azimuth from x toward y. wi points toward the light, wo toward the detector; both are unit
// vectors in the upper hemisphere for reflection. The mirror direction of (theta, phi) is (theta, phi +
// 180°).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

namespace nacre {

using Vector3 = Eigen::Vector3d;

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kInvPi = 1.0 / std::numbers::pi;

inline constexpr double Radians(double deg) { return deg * (kPi / 180.0); }
inline constexpr double Degrees(double rad) { return rad * (180.0 / kPi); }

// A direction given by angles in degrees, as on command lines and in CSV files.
struct AnglesDeg {
  double theta_deg = 0;
  double phi_deg = 0;
};

inline Vector3 DirectionFromAngles(double theta_rad, double phi_rad) {
  const double s = std::sin(theta_rad);
  return {s * std::cos(phi_rad), s * std::sin(phi_rad), std::cos(theta_rad)};
}
inline Vector3 DirectionFromDeg(const AnglesDeg& a) {
  return DirectionFromAngles(Radians(a.theta_deg), Radians(a.phi_deg));
}
// Angles of a unit vector; phi in (-180°, 180°], and 0 at the pole.
AnglesDeg AnglesFromDirection(const Vector3& w);

// The specular (mirror) direction about the normal z: (theta, phi + 180°).
inline Vector3 MirrorAboutZ(const Vector3& w) { return {-w.x(), -w.y(), w.z()}; }

// One BRDF query: illumination direction wi and viewing direction wo.
struct Geometry {
  AnglesDeg in;   // toward the light
  AnglesDeg out;  // toward the detector
};

// The ASTM E2194 multi-angle geometries: 45° incidence, aspecular angles -15°, 15°, 25°, 45°, 75°, 110°.
struct AspecularGeometry {
  double aspecular_deg;
  Geometry geometry;
};
const std::array<AspecularGeometry, 6>& AstmE2194Geometries();

}  // namespace nacre
