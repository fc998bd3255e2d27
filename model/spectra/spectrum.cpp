#include "model/spectra/spectrum.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace nacre {

WavelengthGrid WavelengthGrid::Uniform(double start_nm, double stop_nm, double step_nm) {
  NACRE_CHECK(step_nm > 0 && stop_nm >= start_nm) << start_nm << " " << stop_nm << " " << step_nm;
  std::vector<double> nm;
  const long n = std::lround(std::floor((stop_nm - start_nm) / step_nm + 1e-9)) + 1;
  nm.reserve(static_cast<size_t>(n));
  for (long i = 0; i < n; ++i) nm.push_back(start_nm + static_cast<double>(i) * step_nm);
  return WavelengthGrid(std::move(nm));
}

StatusOr<WavelengthGrid> WavelengthGrid::FromValues(std::vector<double> nm) {
  if (nm.empty()) return Status::Error("a wavelength grid needs at least one wavelength");
  for (size_t i = 0; i < nm.size(); ++i) {
    if (!(nm[i] > 0) || !std::isfinite(nm[i])) {
      std::ostringstream os;
      os << "wavelength [" << i << "] = " << nm[i] << " nm: expected a positive number";
      return Status::Error(os.str());
    }
    if (i > 0 && !(nm[i] > nm[i - 1])) {
      std::ostringstream os;
      os << "wavelength [" << i << "] = " << nm[i] << " nm: expected more than the previous " << nm[i - 1];
      return Status::Error(os.str());
    }
  }
  return WavelengthGrid(std::move(nm));
}

StatusOr<WavelengthGrid> WavelengthGrid::FromStepName(const std::string& step) {
  if (step == "10") return Uniform(380, 780, 10);
  if (step == "5") return Uniform(380, 780, 5);
  if (step == "1") return Uniform(380, 780, 1);
  return Status::Error("wavelength step '" + step + "': expected 10, 5 or 1 (nm)");
}

StatusOr<PiecewiseLinearSpectrum> PiecewiseLinearSpectrum::Create(std::vector<double> nm,
                                                                  std::vector<double> values) {
  if (nm.empty()) return Status::Error("nm: expected at least one wavelength");
  if (nm.size() != values.size()) {
    std::ostringstream os;
    os << "values: " << values.size() << " values for " << nm.size() << " wavelengths; expected as many";
    return Status::Error(os.str());
  }
  for (size_t i = 0; i < nm.size(); ++i) {
    if (!std::isfinite(nm[i]) || !std::isfinite(values[i])) {
      std::ostringstream os;
      os << "[" << i << "]: expected finite numbers";
      return Status::Error(os.str());
    }
    if (i > 0 && !(nm[i] > nm[i - 1])) {
      std::ostringstream os;
      os << "nm[" << i << "]: " << nm[i] << " is not greater than nm[" << i - 1 << "] = " << nm[i - 1]
         << "; expected increasing wavelengths";
      return Status::Error(os.str());
    }
  }
  return PiecewiseLinearSpectrum(std::move(nm), std::move(values));
}

double PiecewiseLinearSpectrum::operator()(double lambda_nm) const {
  if (lambda_nm <= nm_.front()) return values_.front();
  if (lambda_nm >= nm_.back()) return values_.back();
  const auto it = std::upper_bound(nm_.begin(), nm_.end(), lambda_nm);
  const size_t i = static_cast<size_t>(it - nm_.begin());
  const double t = (lambda_nm - nm_[i - 1]) / (nm_[i] - nm_[i - 1]);
  return values_[i - 1] + t * (values_[i] - values_[i - 1]);
}

std::vector<double> PiecewiseLinearSpectrum::Sample(const WavelengthGrid& grid) const {
  std::vector<double> out(grid.size());
  for (size_t i = 0; i < grid.size(); ++i) out[i] = (*this)(grid[i]);
  return out;
}

double PiecewiseLinearSpectrum::MinValue() const { return *std::min_element(values_.begin(), values_.end()); }
double PiecewiseLinearSpectrum::MaxValue() const { return *std::max_element(values_.begin(), values_.end()); }

std::vector<double> Resample(const std::vector<double>& from_nm, const std::vector<double>& values,
                             const std::vector<double>& to_nm) {
  auto s = PiecewiseLinearSpectrum::Create(from_nm, values);
  NACRE_CHECK(s.ok()) << s.status().message();
  std::vector<double> out(to_nm.size());
  for (size_t i = 0; i < to_nm.size(); ++i) out[i] = (*s)(to_nm[i]);
  return out;
}

}  // namespace nacre
