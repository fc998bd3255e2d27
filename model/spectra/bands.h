// An instrument's spectral bands: how the value it reports at a band centre comes from its spectrometer's
// pixels. The rig's scan reports, for each output wavelength c, the mean of the pixels whose wavelength
// lies within half a band of c (drivers/scan/scanner.cpp, Rebin): a box of band_nm, cut at the ends of
// the pixel range. A model compared with such a value must be averaged the same way: at a pearl's
// interference minimum the mean over 10 nm is 5 % above the value at the centre, tens of standard
// uncertainties of a rig sample (docs/fit.md, "Spectral bands").
//
// The model's spectrum between its wavelengths is linear (docs/conventions.md), so each band's mean is a
// fixed linear combination of the model's values: BandWeights. BandAveragedBrdf applies it to any model.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "base/status.h"
#include "model/core/brdf.h"

namespace nacre {

struct SpectralBands {
  std::vector<double> pixel_nm;  // the spectrometer's pixel wavelengths, increasing
  double band_nm = 0;            // width of the box a band averages (the scan's output step)
};

// The pixels (indices into pixel_nm) that band `centre_nm` averages: |pixel - centre| < band_nm / 2 + 1e-9.
std::vector<size_t> PixelsInBand(const std::vector<double>& pixel_nm, double centre_nm, double band_nm);

// Checks pixel_nm (finite, increasing, at least one) and band_nm (finite, > 0), and that every centre has
// at least one pixel. Errors name the field.
Status ValidateBands(const SpectralBands& bands, const std::vector<double>& centres_nm);

// W, row-major (centres x model wavelengths): W * f_model = the band means of f_model's linear interpolant
// (held constant beyond its ends) at the pixels of each band. Each row sums to 1.
std::vector<double> BandWeights(const std::vector<double>& model_nm, const std::vector<double>& centres_nm,
                                const SpectralBands& bands);

// A model seen through an instrument's bands: its wavelengths are the band centres, each value the band's
// mean of the inner model. The surface reflectance is averaged the same way.
class BandAveragedBrdf : public SpectralBrdf {
 public:
  // `bands` must pass ValidateBands for `centres_nm`.
  BandAveragedBrdf(std::shared_ptr<const SpectralBrdf> inner, std::vector<double> centres_nm,
                   SpectralBands bands);

  const std::vector<double>& wavelengths_nm() const override { return centres_nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                 std::span<double> u_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override;
  std::string Name() const override { return "bands(" + inner_->Name() + ")"; }

 private:
  // out[k] = sum_j W[k][j] in[j] for `count` spectra laid out one after another.
  void Apply(std::span<const double> in, std::span<double> out, size_t count) const;

  std::shared_ptr<const SpectralBrdf> inner_;
  std::vector<double> centres_nm_;
  std::vector<double> weights_;  // BandWeights(inner's wavelengths, centres)
};

}  // namespace nacre
