// End to end with a real paint as the sample: the fast model of data/paints/silver_metallic.json (a metallic
// with a sharp flake lobe) measured through the simulated rig over the in-process link. After dark and white
// correction the host gets the fast model averaged over the instrument's aperture, within its uncertainty.
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/rig.h"
#include "model/core/aperture.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"
#include "sim/rig.h"
#include "sim/sim_link.h"
#include "tests/drivers/test_samples.h"

namespace nacre {
namespace {

TEST(EndToEndPaintTest, FastModelOfAMetallicThroughTheRig) {
  StatusOr<Paint> paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/silver_metallic.json");
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  StatusOr<std::unique_ptr<SpectralBrdf>> model = fast::MakeFastModel(*paint, fast::FastModelOptions{});
  ASSERT_TRUE(model.ok()) << model.status().message();
  std::shared_ptr<const SpectralBrdf> sample(std::move(*model));
  sim::RigOptions o;
  o.sample = sample;
  o.seed = 17;
  sim::SimRig sim_rig(o);
  sim::SimLinkTransport link(sim_rig);
  drivers::Rig rig(link);
  testing::BringUp(rig);
  sim_rig.hal().MountSlot(sim::HolderSlot::kWhiteTile);
  drivers::MeasureSettings settings;
  settings.averages = 4;
  StatusOr<drivers::WhiteReference> white = rig.TakeWhiteReference({{45, 0}, {0, 0}}, settings, {0.98});
  ASSERT_TRUE(white.ok()) << white.status().message();
  sim_rig.hal().MountSlot(sim::HolderSlot::kSample);
  const ApertureAveragedBrdf averaged(sample, o.aperture);
  double sum_z2 = 0, max_z = 0;
  size_t n = 0;
  // The ASTM E2194 geometries (docs/conventions.md): 45° incidence, aspecular -15° .. 110°.
  for (const AspecularGeometry& a : AstmE2194Geometries()) {
    StatusOr<drivers::BrdfMeasurement> m = rig.MeasureBrdf(a.geometry, *white, settings);
    ASSERT_TRUE(m.ok()) << "aspecular " << a.aspecular_deg << ": " << m.status().message();
    const std::vector<double> f =
        averaged.EvalSpectrum(DirectionFromDeg(a.geometry.in), DirectionFromDeg(a.geometry.out));
    const std::vector<double> f_pix = Resample(sample->wavelengths_nm(), f, m->wavelengths_nm);
    for (size_t p = 0; p < f_pix.size(); ++p) {
      const double z = (m->f[p] - f_pix[p]) / m->u[p];
      sum_z2 += z * z;
      max_z = std::max(max_z, std::abs(z));
      ++n;
    }
  }
  const double rms = std::sqrt(sum_z2 / n);
  EXPECT_GT(rms, 0.7);
  EXPECT_LT(rms, 1.3);
  EXPECT_LT(max_z, 5.5);
}

}  // namespace
}  // namespace nacre
