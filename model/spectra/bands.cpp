#include "model/spectra/bands.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "base/check.h"

namespace nacre {

std::vector<size_t> PixelsInBand(const std::vector<double>& pixel_nm, double centre_nm, double band_nm) {
  std::vector<size_t> in;
  for (size_t p = 0; p < pixel_nm.size(); ++p) {
    if (std::abs(pixel_nm[p] - centre_nm) < band_nm / 2 + 1e-9) in.push_back(p);
  }
  return in;
}

Status ValidateBands(const SpectralBands& bands, const std::vector<double>& centres_nm) {
  if (!(std::isfinite(bands.band_nm) && bands.band_nm > 0))
    return Status::Error("band_nm: expected a width > 0 nm");
  if (bands.pixel_nm.empty()) return Status::Error("pixel_nm: expected at least one pixel wavelength");
  for (size_t p = 0; p < bands.pixel_nm.size(); ++p) {
    if (!std::isfinite(bands.pixel_nm[p]) || (p > 0 && !(bands.pixel_nm[p] > bands.pixel_nm[p - 1]))) {
      std::ostringstream os;
      os << "pixel_nm[" << p << "]: expected finite wavelengths in increasing order";
      return Status::Error(os.str());
    }
  }
  for (double c : centres_nm) {
    if (PixelsInBand(bands.pixel_nm, c, bands.band_nm).empty()) {
      std::ostringstream os;
      os << "no pixel within " << bands.band_nm / 2 << " nm of the band at " << c << " nm";
      return Status::Error(os.str());
    }
  }
  return Status::Ok();
}

std::vector<double> BandWeights(const std::vector<double>& model_nm, const std::vector<double>& centres_nm,
                                const SpectralBands& bands) {
  NACRE_CHECK(!model_nm.empty());
  const size_t nm = model_nm.size();
  std::vector<double> w(centres_nm.size() * nm, 0.0);
  for (size_t k = 0; k < centres_nm.size(); ++k) {
    const std::vector<size_t> pixels = PixelsInBand(bands.pixel_nm, centres_nm[k], bands.band_nm);
    NACRE_CHECK(!pixels.empty()) << "no pixel in the band at " << centres_nm[k] << " nm";
    double* row = &w[k * nm];
    const double share = 1.0 / static_cast<double>(pixels.size());
    for (size_t p : pixels) {
      const double x = bands.pixel_nm[p];
      if (nm == 1 || x <= model_nm.front()) {
        row[0] += share;
      } else if (x >= model_nm.back()) {
        row[nm - 1] += share;
      } else {
        const size_t j =
            static_cast<size_t>(std::upper_bound(model_nm.begin(), model_nm.end(), x) - model_nm.begin()) - 1;
        const double t = (x - model_nm[j]) / (model_nm[j + 1] - model_nm[j]);
        row[j] += share * (1 - t);
        row[j + 1] += share * t;
      }
    }
  }
  return w;
}

BandAveragedBrdf::BandAveragedBrdf(std::shared_ptr<const SpectralBrdf> inner, std::vector<double> centres_nm,
                                   SpectralBands bands)
    : inner_(std::move(inner)), centres_nm_(std::move(centres_nm)) {
  const Status ok = ValidateBands(bands, centres_nm_);
  NACRE_CHECK(ok.ok()) << ok.message();
  weights_ = BandWeights(inner_->wavelengths_nm(), centres_nm_, bands);
}

void BandAveragedBrdf::Apply(std::span<const double> in, std::span<double> out, size_t count) const {
  const size_t nm = inner_->wavelengths_nm().size(), nc = centres_nm_.size();
  for (size_t q = 0; q < count; ++q) {
    for (size_t k = 0; k < nc; ++k) {
      double s = 0;
      for (size_t j = 0; j < nm; ++j) s += weights_[k * nm + j] * in[q * nm + j];
      out[q * nc + k] = s;
    }
  }
}

void BandAveragedBrdf::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  std::vector<double> f(inner_->wavelengths_nm().size());
  inner_->Eval(wi, wo, f);
  Apply(f, f_out, 1);
}

void BandAveragedBrdf::EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                                 std::span<double> u_out) const {
  const size_t nm = inner_->wavelengths_nm().size(), nc = centres_nm_.size();
  std::vector<double> f(queries.size() * nm), u(u_out.empty() ? 0 : queries.size() * nm);
  inner_->EvalBatch(queries, f, u);
  Apply(f, f_out, queries.size());
  if (u_out.empty()) return;
  // The inner values' standard errors, taken as independent across wavelengths.
  for (size_t q = 0; q < queries.size(); ++q) {
    for (size_t k = 0; k < nc; ++k) {
      double s = 0;
      for (size_t j = 0; j < nm; ++j) s += std::pow(weights_[k * nm + j] * u[q * nm + j], 2);
      u_out[q * nc + k] = std::sqrt(s);
    }
  }
}

void BandAveragedBrdf::SurfaceReflectance(double cos_theta, std::span<double> r_out) const {
  std::vector<double> r(inner_->wavelengths_nm().size());
  inner_->SurfaceReflectance(cos_theta, r);
  Apply(r, r_out, 1);
}

}  // namespace nacre
