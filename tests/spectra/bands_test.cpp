// model/spectra/bands.h: the band means of a model's linear interpolant, against the pixel sums written
// out; the half bands at the ends of the pixel range; a model seen through the bands; refused bands.
#include "model/spectra/bands.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numeric>

#include "model/spectra/spectrum.h"

namespace nacre {
namespace {

// The rig's spectrometer (sim/spectrometer.h): pixels every 1 nm from 380 to 780 nm.
SpectralBands RigPixels() {
  SpectralBands b;
  for (int p = 380; p <= 780; ++p) b.pixel_nm.push_back(p);
  b.band_nm = 10;
  return b;
}

std::vector<double> Uniform(double first, double last, double step) {
  std::vector<double> v;
  for (double x = first; x <= last + 1e-9; x += step) v.push_back(x);
  return v;
}

TEST(BandsTest, WeightsGiveThePixelMeansOfTheInterpolant) {
  const SpectralBands bands = RigPixels();
  const std::vector<double> centres = Uniform(380, 780, 10);
  for (double model_step : {5.0, 10.0, 20.0}) {
    const std::vector<double> model_nm = Uniform(380, 780, model_step);
    std::vector<double> f(model_nm.size());
    for (size_t j = 0; j < f.size(); ++j)
      f[j] = 0.5 + 0.4 * std::cos(2 * 3.14159265358979 * model_nm[j] / 47);
    const std::vector<double> w = BandWeights(model_nm, centres, bands);
    const std::vector<double> at_pixels = Resample(model_nm, f, bands.pixel_nm);
    for (size_t k = 0; k < centres.size(); ++k) {
      double mean = 0, row_sum = 0, got = 0;
      int n = 0;
      for (size_t p = 0; p < bands.pixel_nm.size(); ++p) {
        if (std::abs(bands.pixel_nm[p] - centres[k]) <= 5) mean += at_pixels[p], ++n;
      }
      mean /= n;
      for (size_t j = 0; j < model_nm.size(); ++j) {
        row_sum += w[k * model_nm.size() + j];
        got += w[k * model_nm.size() + j] * f[j];
      }
      EXPECT_NEAR(row_sum, 1, 1e-12) << model_step << " nm, band " << centres[k];
      EXPECT_NEAR(got, mean, 1e-12) << model_step << " nm, band " << centres[k];
      // 11 pixels inside, 6 at the two ends (the pixel range stops at the band's centre).
      EXPECT_EQ(n, (k == 0 || k + 1 == centres.size()) ? 6 : 11);
    }
  }
}

TEST(BandsTest, AModelOnTheBandGridIsSmoothedByThreeTaps) {
  // A model on the bands' own 10 nm grid, linear between its nodes: an inner band's mean is
  // (8 f(c) + 1.5 f(c - 10) + 1.5 f(c + 10)) / 11 (the 11 pixels' interpolation weights summed).
  const SpectralBands bands = RigPixels();
  const std::vector<double> nm = Uniform(380, 780, 10);
  const std::vector<double> w = BandWeights(nm, {550}, bands);
  const size_t c = 17;  // 550 nm
  EXPECT_NEAR(w[c], 8.0 / 11, 1e-12);
  EXPECT_NEAR(w[c - 1], 1.5 / 11, 1e-12);
  EXPECT_NEAR(w[c + 1], 1.5 / 11, 1e-12);
  EXPECT_NEAR(std::accumulate(w.begin(), w.end(), 0.0), 1, 1e-12);
}

class Rippled final : public SpectralBrdf {
 public:
  Rippled() : nm_(Uniform(380, 780, 5)) {}
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    for (size_t l = 0; l < nm_.size(); ++l) f[l] = wi.z() * wo.z() * (1 + std::sin(nm_[l] / 9));
  }
  void SurfaceReflectance(double c, std::span<double> r) const override {
    for (size_t l = 0; l < nm_.size(); ++l) r[l] = c * nm_[l] / 1000;
  }
  std::string Name() const override { return "rippled"; }

 private:
  std::vector<double> nm_;
};

TEST(BandsTest, BandAveragedBrdfAppliesTheWeightsToEveryQuery) {
  auto inner = std::make_shared<const Rippled>();
  const SpectralBands bands = RigPixels();
  const std::vector<double> centres = Uniform(400, 700, 10);
  const BandAveragedBrdf seen(inner, centres, bands);
  ASSERT_EQ(seen.wavelengths_nm(), centres);
  const std::vector<double> w = BandWeights(inner->wavelengths_nm(), centres, bands);
  const std::vector<SpectralBrdf::Query> q = {{Vector3(0, 0, 1), Vector3(0.6, 0, 0.8)},
                                              {Vector3(0.8, 0, 0.6), Vector3(0, 0.6, 0.8)}};
  std::vector<double> batch(q.size() * centres.size()), u(batch.size(), -1);
  seen.EvalBatch(q, batch, u);
  const size_t nm = inner->wavelengths_nm().size();
  for (size_t i = 0; i < q.size(); ++i) {
    const std::vector<double> f = inner->EvalSpectrum(q[i].wi, q[i].wo);
    const std::vector<double> one = seen.EvalSpectrum(q[i].wi, q[i].wo);
    for (size_t k = 0; k < centres.size(); ++k) {
      double want = 0;
      for (size_t j = 0; j < nm; ++j) want += w[k * nm + j] * f[j];
      EXPECT_NEAR(batch[i * centres.size() + k], want, 1e-14);
      EXPECT_EQ(one[k], batch[i * centres.size() + k]);
      EXPECT_EQ(u[i * centres.size() + k], 0);  // a deterministic inner model
    }
  }
  std::vector<double> r(centres.size());
  seen.SurfaceReflectance(0.5, r);
  EXPECT_NEAR(r[10], 0.5 * 500 / 1000, 1e-12);  // linear in nm: the band mean is the centre's value
}

TEST(BandsTest, BadBandsAreRefusedByField) {
  SpectralBands b = RigPixels();
  EXPECT_TRUE(ValidateBands(b, {380, 780}).ok());
  EXPECT_EQ(ValidateBands(b, {800}).message(), "no pixel within 5 nm of the band at 800 nm");
  b.band_nm = 0;
  EXPECT_EQ(ValidateBands(b, {}).message(), "band_nm: expected a width > 0 nm");
  b = RigPixels();
  b.pixel_nm[3] = b.pixel_nm[2];
  EXPECT_EQ(ValidateBands(b, {}).message(), "pixel_nm[3]: expected finite wavelengths in increasing order");
  b.pixel_nm.clear();
  EXPECT_EQ(ValidateBands(b, {}).message(), "pixel_nm: expected at least one pixel wavelength");
}

}  // namespace
}  // namespace nacre
