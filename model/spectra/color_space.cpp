#include "model/spectra/color_space.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace nacre {
namespace {

constexpr double kDelta = 6.0 / 29.0;  // CIE 15:2004 §8.2.1: t > (6/29)³ uses the cube root

double LabF(double t) {
  if (t > kDelta * kDelta * kDelta) return std::cbrt(t);
  return t / (3 * kDelta * kDelta) + 4.0 / 29.0;  // = (841/108) t + 4/29
}

double LabFInverse(double f) {
  if (f > kDelta) return f * f * f;
  return 3 * kDelta * kDelta * (f - 4.0 / 29.0);
}

Eigen::Vector3d V(const Xyz& x) { return {x.X, x.Y, x.Z}; }
Xyz X(const Eigen::Vector3d& v) { return Xyz{v[0], v[1], v[2]}; }

// Bradford matrix M_BFD (Lam 1985; ICC.1:2010 Annex E).
const Eigen::Matrix3d& Bradford() {
  static const Eigen::Matrix3d m = (Eigen::Matrix3d() << 0.8951, 0.2664, -0.1614,  //
                                    -0.7502, 1.7135, 0.0367,                       //
                                    0.0389, -0.0685, 1.0296)
                                       .finished();
  return m;
}

struct SrgbMatrices {
  Eigen::Matrix3d rgb_to_xyz;  // Y of the white = 1
  Eigen::Matrix3d xyz_to_rgb;
};

// From the IEC 61966-2-1 primaries and white: the columns are the primaries' XYZ, scaled so that
// R = G = B = 1 gives the white (SMPTE RP 177 construction).
const SrgbMatrices& Srgb() {
  static const SrgbMatrices m = [] {
    const double xy[3][2] = {{0.64, 0.33}, {0.30, 0.60}, {0.15, 0.06}};
    Eigen::Matrix3d p;
    for (int c = 0; c < 3; ++c) {
      const double x = xy[c][0], y = xy[c][1];
      p.col(c) << x / y, 1.0, (1 - x - y) / y;
    }
    const Xyz w = SrgbWhite();
    const Eigen::Vector3d s = p.partialPivLu().solve(V(w) / 100);
    SrgbMatrices out;
    out.rgb_to_xyz = p * s.asDiagonal();
    out.xyz_to_rgb = out.rgb_to_xyz.inverse();
    return out;
  }();
  return m;
}

bool SameWhite(const Xyz& a, const Xyz& b) { return a.X == b.X && a.Y == b.Y && a.Z == b.Z; }

}  // namespace

Lab XyzToLab(const Xyz& xyz, const Xyz& white) {
  NACRE_CHECK(white.X > 0 && white.Y > 0 && white.Z > 0) << white.X << " " << white.Y << " " << white.Z;
  const double fx = LabF(xyz.X / white.X);
  const double fy = LabF(xyz.Y / white.Y);
  const double fz = LabF(xyz.Z / white.Z);
  return Lab{116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

Xyz LabToXyz(const Lab& lab, const Xyz& white) {
  const double fy = (lab.L + 16) / 116;
  const double fx = fy + lab.a / 500;
  const double fz = fy - lab.b / 200;
  return Xyz{white.X * LabFInverse(fx), white.Y * LabFInverse(fy), white.Z * LabFInverse(fz)};
}

LCh LabToLch(const Lab& lab) {
  const double C = std::hypot(lab.a, lab.b);
  double h_deg = 0;
  if (lab.a != 0 || lab.b != 0) {
    h_deg = std::atan2(lab.b, lab.a) * 180 / std::numbers::pi;
    if (h_deg < 0) h_deg += 360;
    if (h_deg >= 360) h_deg -= 360;  // -tiny + 360 rounds to 360
  }
  return LCh{lab.L, C, h_deg};
}

Lab LchToLab(const LCh& lch) {
  const double h = lch.h_deg * std::numbers::pi / 180;
  return Lab{lch.L, lch.C * std::cos(h), lch.C * std::sin(h)};
}

Xyz BradfordAdapt(const Xyz& xyz, const Xyz& from_white, const Xyz& to_white) {
  const Eigen::Matrix3d& m = Bradford();
  const Eigen::Vector3d cone_from = m * V(from_white);
  const Eigen::Vector3d cone_to = m * V(to_white);
  const Eigen::Vector3d cone = m * V(xyz);
  const Eigen::Vector3d adapted = cone.cwiseProduct(cone_to).cwiseQuotient(cone_from);
  return X(m.partialPivLu().solve(adapted));
}

Xyz SrgbWhite() {
  constexpr double x = 0.3127, y = 0.3290;
  return Xyz{100 * x / y, 100, 100 * (1 - x - y) / y};
}

Rgb XyzToLinearSrgb(const Xyz& xyz, const Xyz& white) {
  const Xyz w = SrgbWhite();
  const Xyz adapted = SameWhite(white, w) ? xyz : BradfordAdapt(xyz, white, w);
  const Eigen::Vector3d rgb = Srgb().xyz_to_rgb * (V(adapted) / 100);
  return Rgb{rgb[0], rgb[1], rgb[2]};
}

Xyz LinearSrgbToXyz(const Rgb& rgb, const Xyz& white) {
  const Xyz w = SrgbWhite();
  const Xyz xyz = X(Srgb().rgb_to_xyz * Eigen::Vector3d(rgb.r, rgb.g, rgb.b) * 100);
  return SameWhite(white, w) ? xyz : BradfordAdapt(xyz, w, white);
}

double SrgbEncode(double linear) {
  const double v = std::abs(linear);
  const double e = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
  return std::copysign(e, linear);
}

double SrgbDecode(double encoded) {
  const double e = std::abs(encoded);
  const double v = e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4);
  return std::copysign(v, encoded);
}

Rgb XyzToSrgb(const Xyz& xyz, const Xyz& white) {
  const Rgb lin = XyzToLinearSrgb(xyz, white);
  auto enc = [](double v) { return SrgbEncode(std::clamp(v, 0.0, 1.0)); };
  return Rgb{enc(lin.r), enc(lin.g), enc(lin.b)};
}

bool InSrgbGamut(const Rgb& linear, double tolerance) {
  auto in = [&](double v) { return v >= -tolerance && v <= 1 + tolerance; };
  return in(linear.r) && in(linear.g) && in(linear.b);
}

}  // namespace nacre
