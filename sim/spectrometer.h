// The rig's simulated array spectrometer: a grating spectrometer with a linear CCD whose pixels sit on a
// wavelength grid (default 380-780 nm every 1 nm). One scan of integration time t gives, per pixel p,
//
//   electrons  N_p ~ Poisson(t (r_p + d(T)))   (photo-electrons plus dark current; shot noise)
//              clipped at the full well (saturation)
//   counts     c_p = clamp(round(bias + (N_p + n_read) / gain), 0, 2^adc_bits - 1),  n_read ~ N(0,
//   sigma_read^2)
//
// where r_p = K lamp(lambda_p) eta(lambda_p) F(lambda_p) is the photo-electron rate for the detected signal
// F of optics.h, eta the relative responsivity and K the scale set by white_peak_e_per_s; the dark rate
// doubles every dark_doubling_c. Averaging sums n independent scans. For means above 1000 electrons the
// Poisson draw is replaced by a normal draw of the same mean and variance (skewness < 0.03 there).
// The random generator is passed in, so results are reproducible from a seed.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

namespace nacre::sim {

struct SpectrometerParams {
  double start_nm = 380;
  double stop_nm = 780;
  double step_nm = 1;
  double gain_e_per_count = 1.5;
  double read_noise_e = 12;
  double bias_counts = 1000;
  int adc_bits = 16;
  double full_well_e = 90000;
  double dark_e_per_s_at_25c = 400;
  double dark_doubling_c = 7;
  // Photo-electrons per second in the brightest pixel for a perfect diffuser (f = 1/pi) at normal viewing
  // under the warm lamp: the instrument's throughput (lamp power, optics, detector solid angle, QE).
  double white_peak_e_per_s = 4.0e5;
  double min_integration_ms = 1;
  double max_integration_ms = 10000;
  int max_averages = 1000;
};

struct Scan {
  std::vector<uint32_t> sum_counts;  // per pixel, summed over `averages` scans
  int averages = 1;
  double integration_ms = 0;
  bool saturated = false;  // some pixel hit the full well or the ADC's top in some scan
};

class SimSpectrometer {
 public:
  explicit SimSpectrometer(SpectrometerParams params = {});

  const std::vector<double>& pixel_nm() const { return pixel_nm_; }
  const SpectrometerParams& params() const { return params_; }
  int max_count() const { return (1 << params_.adc_bits) - 1; }
  // The count from which a pixel no longer responds to light: the full well (or the ADC's top, if lower),
  // less four standard deviations of read noise, so that a pixel clipped at the full well is always at or
  // above it. This, not the ADC's top, is the saturation level the controller reports and flags.
  uint32_t saturation_counts() const {
    const double full_well =
        params_.bias_counts + (params_.full_well_e - 4 * params_.read_noise_e) / params_.gain_e_per_count;
    return static_cast<uint32_t>(std::min<double>(max_count(), full_well));
  }

  // Relative responsivity eta(lambda) of grating + CCD (peak ~1 near 650 nm, ~0.35 at 380 nm).
  static double Responsivity(double lambda_nm);
  double DarkRate(double temperature_c) const;

  // The photo-electron rate per pixel (e-/s) for a relative lamp output lamp[p] on the pixel grid and the
  // detected signal F[p] (sr^-1, optics.h) on the pixel grid.
  std::vector<double> PhotoRate(const std::vector<double>& lamp, const std::vector<double>& signal) const;

  // Integrates `averages` scans of integration_ms each. photo_rate per pixel (e-/s). Requires values within
  // the params' limits (the firmware checks them before calling).
  Scan Acquire(const std::vector<double>& photo_rate, double integration_ms, int averages,
               double temperature_c, std::mt19937_64& rng) const;

  // The model's expected mean and variance of one scan's counts for a mean electron count `e` (before
  // saturation): bias + e / gain and (e + sigma_read^2) / gain^2 + 1/12 (quantisation).
  double ExpectedMeanCounts(double e) const;
  double ExpectedVarianceCounts(double e) const;

 private:
  SpectrometerParams params_;
  std::vector<double> pixel_nm_;
  double k_scale_ = 0;  // K in the header comment
};

}  // namespace nacre::sim
