#include "model/optics/fresnel.h"

#include <algorithm>
#include <cmath>
#include <complex>

namespace nacre {

FresnelAmplitudes FresnelCoefficients(double n_i, std::complex<double> n_t, double cos_theta_i) {
  using C = std::complex<double>;
  cos_theta_i = std::clamp(cos_theta_i, 0.0, 1.0);
  const double sin2_i = 1 - cos_theta_i * cos_theta_i;
  // q = N_t cos_t; branch with Im q >= 0 (decaying transmitted wave), and Re q >= 0 when Im q = 0.
  C q = std::sqrt(n_t * n_t - C(n_i * n_i * sin2_i, 0));
  if (q.imag() < 0 || (q.imag() == 0 && q.real() < 0)) q = -q;
  const double p_i = n_i * cos_theta_i;  // n_i cos_i
  // N_t cos_i and n_i cos_t = n_i q / N_t, for the p wave.
  const C nt_cos_i = n_t * cos_theta_i;
  const C ni_cos_t = n_i * q / n_t;

  FresnelAmplitudes out;
  out.nt_cos_t = q;
  out.r_s = (p_i - q) / (p_i + q);
  out.t_s = 2 * p_i / (p_i + q);
  out.r_p = (nt_cos_i - ni_cos_t) / (nt_cos_i + ni_cos_t);
  out.t_p = 2 * p_i / (nt_cos_i + ni_cos_t);
  out.R = {std::norm(out.r_s), std::norm(out.r_p)};
  if (p_i > 0) {
    // Re(conj(N_t) cos_t) = Re(conj(N_t) q / N_t).
    const double s_flux = q.real();
    const double p_flux = (std::conj(n_t) * q / n_t).real();
    out.T = {s_flux / p_i * std::norm(out.t_s), p_flux / p_i * std::norm(out.t_p)};
  } else {
    out.T = {0, 0};  // grazing: no power crosses a unit area of the interface
  }
  return out;
}

}  // namespace nacre
