#include "sim/spectrometer.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "base/geometry.h"
#include "sim/devices.h"

namespace nacre::sim {

SimSpectrometer::SimSpectrometer(SpectrometerParams params) : params_(params) {
  NACRE_CHECK(params_.step_nm > 0 && params_.stop_nm >= params_.start_nm);
  NACRE_CHECK(params_.adc_bits >= 8 && params_.adc_bits <= 24);
  const long n = std::lround(std::floor((params_.stop_nm - params_.start_nm) / params_.step_nm + 1e-9)) + 1;
  for (long i = 0; i < n; ++i)
    pixel_nm_.push_back(params_.start_nm + static_cast<double>(i) * params_.step_nm);
  // K such that a perfect diffuser (F = (1/pi) at normal viewing; the detector cone's (1 + cos a)/2 factor
  // is below 1e-4 and ignored here) under the warm 3000 K lamp gives white_peak_e_per_s in its brightest
  // pixel.
  double peak = 0;
  for (double nm : pixel_nm_) peak = std::max(peak, SimLamp::WarmShape(nm, 3000) * Responsivity(nm));
  k_scale_ = params_.white_peak_e_per_s / (peak * kInvPi);
}

double SimSpectrometer::Responsivity(double lambda_nm) {
  // A smooth silicon-CCD-and-grating curve: illustrative, not a particular instrument's.
  const double x = (lambda_nm - 650.0) / 230.0;
  return 0.3 + 0.7 * std::exp(-x * x);
}

double SimSpectrometer::DarkRate(double temperature_c) const {
  return params_.dark_e_per_s_at_25c * std::exp2((temperature_c - 25.0) / params_.dark_doubling_c);
}

std::vector<double> SimSpectrometer::PhotoRate(const std::vector<double>& lamp,
                                               const std::vector<double>& signal) const {
  NACRE_CHECK_EQ(lamp.size(), pixel_nm_.size());
  NACRE_CHECK_EQ(signal.size(), pixel_nm_.size());
  std::vector<double> r(pixel_nm_.size());
  for (size_t p = 0; p < r.size(); ++p) {
    r[p] = k_scale_ * lamp[p] * Responsivity(pixel_nm_[p]) * std::max(0.0, signal[p]);
  }
  return r;
}

double SimSpectrometer::ExpectedMeanCounts(double e) const {
  return params_.bias_counts + e / params_.gain_e_per_count;
}

double SimSpectrometer::ExpectedVarianceCounts(double e) const {
  const double g = params_.gain_e_per_count;
  return (e + params_.read_noise_e * params_.read_noise_e) / (g * g) + 1.0 / 12.0;
}

Scan SimSpectrometer::Acquire(const std::vector<double>& photo_rate, double integration_ms, int averages,
                              double temperature_c, std::mt19937_64& rng) const {
  NACRE_CHECK_EQ(photo_rate.size(), pixel_nm_.size());
  NACRE_CHECK(integration_ms >= params_.min_integration_ms && integration_ms <= params_.max_integration_ms)
      << integration_ms;
  NACRE_CHECK(averages >= 1 && averages <= params_.max_averages) << averages;
  Scan scan;
  scan.averages = averages;
  scan.integration_ms = integration_ms;
  scan.sum_counts.assign(pixel_nm_.size(), 0);
  const double t_s = integration_ms * 1e-3;
  const double dark = DarkRate(temperature_c);
  const double top = max_count();
  std::normal_distribution<double> unit_normal(0.0, 1.0);
  for (size_t p = 0; p < pixel_nm_.size(); ++p) {
    const double mean_e = t_s * (photo_rate[p] + dark);
    for (int a = 0; a < averages; ++a) {
      double e;
      if (mean_e <= 0) {
        e = 0;
      } else if (mean_e > 1000) {
        e = mean_e + std::sqrt(mean_e) * unit_normal(rng);
      } else {
        std::poisson_distribution<long> poisson(mean_e);
        e = static_cast<double>(poisson(rng));
      }
      if (e >= params_.full_well_e) {
        e = params_.full_well_e;
        scan.saturated = true;
      }
      e = std::max(0.0, e);
      double c = std::round(params_.bias_counts +
                            (e + params_.read_noise_e * unit_normal(rng)) / params_.gain_e_per_count);
      if (c >= top) {
        c = top;
        scan.saturated = true;
      }
      c = std::max(0.0, c);
      scan.sum_counts[p] += static_cast<uint32_t>(c);
    }
  }
  return scan;
}

}  // namespace nacre::sim
