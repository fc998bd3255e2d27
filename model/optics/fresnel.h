// Fresnel reflection and transmission at one smooth, planar interface, and Snell refraction.
//
// Conventions (docs/optics.md):
//   - eta = n_t / n_i, the index of the medium the light enters over the index of the medium it comes from.
//   - cos_theta_i is the cosine of the angle between the incident ray and the interface normal, in [0, 1]
//     for light arriving from the n_i side. As in pbrt, a NEGATIVE cos_theta_i means the light arrives from
//     the other side (the n_t side): the dielectric functions then use |cos_theta_i| and 1 / eta. The
//     conductor functions accept only the incident side (they clamp cos_theta_i to [0, 1]).
//   - Complex indices N = n + i k with k >= 0 for absorbing media (time dependence e^{-i omega t}).
//   - R is the reflected over the incident POWER; T is the POWER transmittance, the transmitted over the
//     incident power through the same area of the interface, T = (Re(N_t cos_theta_t) / (n_i cos_theta_i))
//     |t|^2. For a lossless dielectric interface R + T = 1 exactly, so these functions return T = 1 - R.
//     (A radiance, not a power, crossing the interface is further scaled by eta^2: the n^2 law of
//     docs/conventions.md; that factor is not part of T.)
//   - Total internal reflection (eta < 1 beyond the critical angle) gives R = 1, T = 0.
//
// The dielectric and conductor reflectances are inline, branch-light, allocation-free functions meant for
// hot loops (the fast model tabulates them, the Monte Carlo model calls them per event). The complex
// amplitude coefficients r and t (FresnelAmplitudes) are the general, slower form, used where phases matter
// and by the tests as a cross-check.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <optional>

namespace nacre {

// A quantity for s (TE, electric field perpendicular to the plane of incidence) and p (TM, in the plane)
// polarisation. Unpolarised light is the mean of the two.
struct Polarized {
  double s = 0;
  double p = 0;
  double Unpolarized() const { return 0.5 * (s + p); }
};

// Snell's law: the cosine of the refracted angle, cos_theta_t >= 0, for light with cos_theta_i in [0, 1]
// entering a medium of relative index eta = n_t / n_i > 0; std::nullopt under total internal reflection
// (no transmitted wave). Negative cos_theta_i is treated as |cos_theta_i| with 1 / eta, as above.
inline std::optional<double> RefractedCos(double cos_theta_i, double eta) {
  if (cos_theta_i < 0) {
    cos_theta_i = -cos_theta_i;
    eta = 1 / eta;
  }
  cos_theta_i = std::min(cos_theta_i, 1.0);
  const double sin2_theta_t = (1 - cos_theta_i * cos_theta_i) / (eta * eta);
  if (sin2_theta_t >= 1) return std::nullopt;
  return std::sqrt(1 - sin2_theta_t);
}

// The critical angle asin(eta) in radians, for eta = n_t / n_i < 1; std::nullopt when eta >= 1 (no total
// internal reflection is possible going from n_i into n_t).
inline std::optional<double> CriticalAngleRad(double eta) {
  if (!(eta < 1) || !(eta > 0)) return std::nullopt;
  return std::asin(eta);
}

// Reflectance of a dielectric interface for s and p light (eta real, > 0). R = 1 for both under total
// internal reflection. At cos_theta_i = 0 (grazing) R = 1; at Brewster's angle tan(theta_i) = eta, R_p = 0.
inline Polarized FresnelDielectricSP(double cos_theta_i, double eta) {
  if (cos_theta_i < 0) {
    cos_theta_i = -cos_theta_i;
    eta = 1 / eta;
  }
  cos_theta_i = std::min(cos_theta_i, 1.0);
  const double sin2_theta_t = (1 - cos_theta_i * cos_theta_i) / (eta * eta);
  if (sin2_theta_t >= 1) return {1, 1};
  const double cos_theta_t = std::sqrt(1 - sin2_theta_t);
  // r_s = (n_i cos_i - n_t cos_t) / (n_i cos_i + n_t cos_t), r_p = (n_t cos_i - n_i cos_t) / (...), /n_i.
  const double r_s = (cos_theta_i - eta * cos_theta_t) / (cos_theta_i + eta * cos_theta_t);
  const double r_p = (eta * cos_theta_i - cos_theta_t) / (eta * cos_theta_i + cos_theta_t);
  return {r_s * r_s, r_p * r_p};
}

// Unpolarised reflectance of a dielectric interface.
inline double FresnelDielectric(double cos_theta_i, double eta) {
  return FresnelDielectricSP(cos_theta_i, eta).Unpolarized();
}

// Power transmittance of a dielectric interface, T = 1 - R for s, p and unpolarised light (see above:
// power, not radiance; 0 under total internal reflection).
inline Polarized FresnelDielectricTransmittanceSP(double cos_theta_i, double eta) {
  const Polarized r = FresnelDielectricSP(cos_theta_i, eta);
  return {1 - r.s, 1 - r.p};
}
inline double FresnelDielectricTransmittance(double cos_theta_i, double eta) {
  return 1 - FresnelDielectric(cos_theta_i, eta);
}

// Reflectance of an absorbing medium (a metal) of relative complex index eta = N_t / n_i = (n + i k) / n_i,
// k >= 0, seen from a lossless medium n_i, for cos_theta_i in [0, 1] (clamped). Exact for any n, k (it
// reduces to FresnelDielectricSP for k = 0 when eta >= 1). Written in real arithmetic, with
// a^2 + b^2 = |eta^2 - sin^2 theta_i| and a = Re(sqrt(eta^2 - sin^2 theta_i)) (Born & Wolf, Principles of
// Optics, sec. 14.2; the same arrangement as pbrt-v3's FrConductor).
inline Polarized FresnelConductorSP(double cos_theta_i, std::complex<double> eta) {
  cos_theta_i = std::clamp(cos_theta_i, 0.0, 1.0);
  const double n = eta.real();
  const double k = eta.imag();
  const double cos2 = cos_theta_i * cos_theta_i;
  const double sin2 = 1 - cos2;
  const double t0 = n * n - k * k - sin2;
  const double a2_plus_b2 = std::sqrt(t0 * t0 + 4 * n * n * k * k);
  const double a = std::sqrt(std::max(0.0, 0.5 * (a2_plus_b2 + t0)));
  const double t1 = a2_plus_b2 + cos2;
  const double t2 = 2 * cos_theta_i * a;
  const double r_s = (t1 - t2) / (t1 + t2);
  const double t3 = cos2 * a2_plus_b2 + sin2 * sin2;
  const double t4 = t2 * sin2;
  const double r_p = r_s * (t3 - t4) / (t3 + t4);
  return {r_s, r_p};
}

// Unpolarised reflectance of an absorbing medium; see FresnelConductorSP.
inline double FresnelConductor(double cos_theta_i, std::complex<double> eta) {
  return FresnelConductorSP(cos_theta_i, eta).Unpolarized();
}

// The general form: complex amplitude coefficients of one interface between a lossless incident medium
// n_i (> 0) and a medium N_t = n + i k (k >= 0), for light with cos_theta_i in [0, 1] on the n_i side,
// and the power quantities derived from them.
//   r_s = (n_i cos_i - N_t cos_t) / (n_i cos_i + N_t cos_t),  t_s = 2 n_i cos_i / (n_i cos_i + N_t cos_t)
//   r_p = (N_t cos_i - n_i cos_t) / (N_t cos_i + n_i cos_t),  t_p = 2 n_i cos_i / (N_t cos_i + n_i cos_t)
// (t_p is the ratio of the electric-field amplitudes), where N_t cos_t = sqrt(N_t^2 - n_i^2 sin^2 theta_i)
// is taken on the branch with Im >= 0 (a transmitted wave that decays away from the interface; this
// also selects the evanescent wave under total internal reflection).
//   R = |r|^2;  T_s = Re(N_t cos_t) / (n_i cos_i) |t_s|^2;  T_p = Re(conj(N_t) cos_t) / (n_i cos_i) |t_p|^2.
// T is the power entering the medium just past the interface (for an absorbing N_t it is then absorbed
// on the way down); R + T = 1 for any k >= 0. T = 0 at grazing incidence and under TIR.
struct FresnelAmplitudes {
  std::complex<double> r_s, r_p, t_s, t_p;
  // N_t cos_theta_t = sqrt(N_t^2 - n_i^2 sin^2 theta_i), Im >= 0.
  std::complex<double> nt_cos_t;
  Polarized R, T;
};
FresnelAmplitudes FresnelCoefficients(double n_i, std::complex<double> n_t, double cos_theta_i);

}  // namespace nacre
