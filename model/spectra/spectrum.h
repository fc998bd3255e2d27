// Spectra: values on a wavelength grid (nm). A WavelengthGrid is the set of wavelengths a computation
// runs on (default 380–780 nm every 10 nm); a PiecewiseLinearSpectrum is a tabulated function of
// wavelength as given by a user or a data table (linear between nodes, held constant beyond its ends);
// a SampledSpectrum is values on a grid.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"

namespace nacre {

class WavelengthGrid {
 public:
  // Every step_nm from start_nm to stop_nm inclusive. Requires step > 0 and stop >= start.
  static WavelengthGrid Uniform(double start_nm, double stop_nm, double step_nm);
  static WavelengthGrid Default() { return Uniform(380, 780, 10); }
  // From explicit wavelengths; fails unless strictly increasing and positive.
  static StatusOr<WavelengthGrid> FromValues(std::vector<double> nm);
  // "10", "5" or "1" (nm steps over 380–780) as the command line gives them.
  static StatusOr<WavelengthGrid> FromStepName(const std::string& step);

  const std::vector<double>& nm() const { return nm_; }
  size_t size() const { return nm_.size(); }
  double operator[](size_t i) const { return nm_[i]; }
  bool operator==(const WavelengthGrid& o) const { return nm_ == o.nm_; }

 private:
  explicit WavelengthGrid(std::vector<double> nm) : nm_(std::move(nm)) {}
  std::vector<double> nm_;
};

class PiecewiseLinearSpectrum {
 public:
  PiecewiseLinearSpectrum() : nm_{550}, values_{0} {}
  static PiecewiseLinearSpectrum Constant(double value) { return PiecewiseLinearSpectrum({550}, {value}); }
  // Fails unless sizes match, there is at least one node, and nm is strictly increasing.
  static StatusOr<PiecewiseLinearSpectrum> Create(std::vector<double> nm, std::vector<double> values);

  double operator()(double lambda_nm) const;
  std::vector<double> Sample(const WavelengthGrid& grid) const;
  const std::vector<double>& nm() const { return nm_; }
  const std::vector<double>& values() const { return values_; }
  double MinValue() const;
  double MaxValue() const;

 private:
  PiecewiseLinearSpectrum(std::vector<double> nm, std::vector<double> values)
      : nm_(std::move(nm)), values_(std::move(values)) {}
  std::vector<double> nm_;
  std::vector<double> values_;
};

// Linear resampling of values given at from_nm onto to_nm (held constant beyond the ends).
std::vector<double> Resample(const std::vector<double>& from_nm, const std::vector<double>& values,
                             const std::vector<double>& to_nm);

}  // namespace nacre
