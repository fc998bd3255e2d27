// The scan loop end to end against the simulated rig (firmware and all) over the in-process link, which
// runs host and rig deterministically in one thread: a clean scan matches the aperture-averaged sample
// within the reported uncertainty; the resilience run (corrupted bytes 1e-3, 1% dropped frames, a
// disconnect mid-scan, a motor stall) completes with every geometry measured exactly once or reported
// failed with its reason; and a host killed mid-scan resumes without losing or repeating a sample.
#include "drivers/scan/scanner.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include "model/core/aperture.h"
#include "model/spectra/bands.h"
#include "model/spectra/spectrum.h"
#include "sim/rig.h"
#include "sim/sim_link.h"
#include "tests/drivers/test_samples.h"

namespace nacre::scan {
namespace {

class ScannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("nacre_scan_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    sample_ = std::make_shared<testing::LambertPlusLobe>(1.5, 8);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  sim::RigOptions RigOpts(const sim::FaultSpec& faults = {}, uint64_t seed = 7) const {
    sim::RigOptions o;
    o.sample = sample_;
    o.faults = faults;
    o.seed = seed;
    return o;
  }

  static ScanOptions Options(sim::SimRig& rig) {
    ScanOptions o;
    o.tile_reflectance = {rig.options().white_tile_reflectance};
    o.mount_reference = [&rig](bool white) {
      rig.hal().MountSlot(white ? sim::HolderSlot::kWhiteTile : sim::HolderSlot::kSample);
      return Status::Ok();
    };
    return o;
  }

  // Largest |f - model| / sqrt(u^2 + (rel f)^2) over all stored samples and bands, against the
  // aperture-averaged sample. rel = 0: the noise alone.
  double MaxZ(const SampleStore& store, const sim::RigOptions& o, double rel = 0) const {
    ApertureAveragedBrdf model(sample_, o.aperture);
    double worst = 0;
    for (const SampleRecord& r : store.Samples()) {
      const auto f = model.EvalSpectrum(DirectionFromDeg(r.geometry.in), DirectionFromDeg(r.geometry.out));
      double z = 0;
      size_t at = 0;
      for (size_t l = 0; l < r.f.size(); ++l) {
        const double zl = std::abs(r.f[l] - f[l]) / std::hypot(r.u[l], rel * f[l]);
        if (zl > z) z = zl, at = l;
      }
      if (z > 5)
        ADD_FAILURE() << "geometry " << r.plan_index << " (" << r.geometry.out.theta_deg << ", "
                      << r.geometry.out.phi_deg << ") band " << at << ": f " << r.f[at] << " model " << f[at]
                      << " u " << r.u[at] << " info " << r.info_json;
      worst = std::max(worst, z);
    }
    return worst;
  }

  std::filesystem::path dir_;
  std::shared_ptr<testing::LambertPlusLobe> sample_;
};

TEST_F(ScannerTest, CleanScanMatchesTheApertureAveragedSample) {
  sim::SimRig rig(RigOpts());
  sim::SimLinkTransport link(rig);
  drivers::Rig host(link);
  ASSERT_TRUE(host.Connect().ok());
  const ScanPlan plan = AstmE2194Plan();
  ScanOptions o = Options(rig);
  auto store = SampleStore::Create((dir_ / "s.db").string(), plan, OutputGrid(o));
  ASSERT_TRUE(store.ok()) << store.status().message();
  size_t callbacks = 0;
  o.on_sample = [&](const SampleRecord&, size_t done, size_t total) {
    ++callbacks;
    EXPECT_EQ(done, callbacks);
    EXPECT_EQ(total, plan.geometries.size());
  };
  Scanner scanner(host, **store, o);
  auto summary = scanner.Run();
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  EXPECT_EQ(summary->measured, plan.geometries.size()) << summary->Report();
  EXPECT_TRUE(summary->failed.empty()) << summary->Report();
  EXPECT_EQ(callbacks, plan.geometries.size());
  EXPECT_LE(summary->travel_ratio, 1.0);
  ASSERT_EQ((*store)->Samples().size(), plan.geometries.size());
  for (const SampleRecord& r : (*store)->Samples()) {
    for (size_t l = 0; l < r.f.size(); ++l) {
      ASSERT_TRUE(std::isfinite(r.u[l]) && r.u[l] > 0) << "geometry " << r.plan_index << " band " << l;
      EXPECT_LT(r.u[l], 0.05 * std::abs(r.f[l]) + 1e-4) << "uncertainty too large to be a useful test";
    }
  }
  // 6 geometries x 41 bands of Gaussian noise: |z| < 5 holds unless something is wrong.
  EXPECT_LT(MaxZ(**store, rig.options()), 5.0);
  // The geometry 15° from the mirror direction keeps below saturation by auto-exposure; the aspecular
  // -15° and 15° geometries are within hdr_aspecular_deg? (no: 15 > 10), so HDR is decided by range.
  EXPECT_GE(summary->hdr_samples, 0);
}

// A sample whose spectrum ripples (period 40 nm, like a pearl's interference colours): each value the scan
// reports is the mean of the spectrometer's pixels within half a band, so it matches the model averaged
// over those bands (BandAveragedBrdf, what the fit and the live comparison use) and not the model at the
// band centres, which a 10 nm box moves by several percent at the ripple's extremes.
class RippledLambert final : public SpectralBrdf {
 public:
  RippledLambert() {
    for (double nm = 380; nm <= 780; nm += 5) nm_.push_back(nm);
  }
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    for (size_t l = 0; l < nm_.size(); ++l)
      f[l] = (wi.z() > 0 && wo.z() > 0) ? 0.3 * kInvPi * (1 + 0.6 * std::cos(2 * kPi * nm_[l] / 40)) : 0;
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "rippled lambert"; }

 private:
  std::vector<double> nm_;
};

TEST_F(ScannerTest, ValuesAreBandMeansOfThePixels) {
  sim::RigOptions ro = RigOpts();
  auto rippled = std::make_shared<const RippledLambert>();
  ro.sample = rippled;
  sim::SimRig rig(ro);
  sim::SimLinkTransport link(rig);
  drivers::Rig host(link);
  ASSERT_TRUE(host.Connect().ok());
  ScanPlan plan = AstmE2194Plan();
  plan.geometries.resize(3);
  ScanOptions o = Options(rig);
  auto store = SampleStore::Create((dir_ / "s.db").string(), plan, OutputGrid(o));
  ASSERT_TRUE(store.ok()) << store.status().message();
  Scanner scanner(host, **store, o);
  auto summary = scanner.Run();
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  auto through_aperture = std::make_shared<const ApertureAveragedBrdf>(rippled, ro.aperture);
  const SpectralBands bands{host.info().wavelengths_nm, o.band_nm};
  const BandAveragedBrdf seen(through_aperture, OutputGrid(o), bands);
  double worst_bands = 0, worst_centres = 0;
  for (const SampleRecord& r : (*store)->Samples()) {
    const Vector3 wi = DirectionFromDeg(r.geometry.in), wo = DirectionFromDeg(r.geometry.out);
    const std::vector<double> band_means = seen.EvalSpectrum(wi, wo);
    const std::vector<double> centres =
        Resample(rippled->wavelengths_nm(), through_aperture->EvalSpectrum(wi, wo), OutputGrid(o));
    for (size_t l = 0; l < r.f.size(); ++l) {
      worst_bands = std::max(worst_bands, std::abs(r.f[l] - band_means[l]) / r.u[l]);
      worst_centres = std::max(worst_centres, std::abs(r.f[l] - centres[l]) / r.u[l]);
    }
  }
  std::printf("rippled sample: worst |f - model| / u %.2f over the bands, %.1f at the band centres\n",
              worst_bands, worst_centres);
  EXPECT_LT(worst_bands, 5.0);     // 3 x 41 Gaussian values
  EXPECT_GT(worst_centres, 20.0);  // the box moves the ripple's extremes by ~6 % of 0.6
}

// At 1e-3 corrupted bytes a 1 kB chunk frame is lost two times in three: spectra arrive whole only
// because the host re-reads the missing pixels with ReadSpectrum (docs/protocol.md).
TEST_F(ScannerTest, ResilienceRunCompletesWithoutAcceptingCorruptData) {
  sim::FaultSpec faults;
  faults.corrupt = 1e-3;
  faults.drop = 0.01;
  faults.disconnect_at_s = 400;      // after homing and lamp warm-up, during the scan
  faults.stalls.push_back({2, 50});  // detector zenith stalls when its arm reaches 50°
  sim::SimRig rig(RigOpts(faults, 11));
  sim::SimLinkTransport link(rig);
  drivers::Rig host(link);
  ASSERT_TRUE(host.Connect().ok());
  const ScanPlan plan = InPlaneSweep(45, -70, 70, 10, 10);
  ScanOptions o = Options(rig);
  auto store = SampleStore::Create((dir_ / "s.db").string(), plan, OutputGrid(o));
  ASSERT_TRUE(store.ok());
  // The progress hook (the live dashboard's): once after the references, then after every geometry,
  // failed ones included, with the recovery counters as they stand.
  std::vector<ScanSummary> progress;
  o.on_progress = [&](const ScanSummary& s) { progress.push_back(s); };
  Scanner scanner(host, **store, o);
  auto summary = scanner.Run();
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  ASSERT_EQ(progress.size(), plan.geometries.size() + 1);
  EXPECT_EQ(progress.front().measured, 0u);
  EXPECT_EQ(progress.back().measured, summary->measured);
  EXPECT_EQ(progress.back().failed.size(), summary->failed.size());
  EXPECT_EQ(progress.back().rehomes, summary->rehomes);
  EXPECT_EQ(progress.back().faults_cleared, summary->faults_cleared);
  EXPECT_EQ(progress.back().link.retries, summary->link.retries);
  for (size_t k = 1; k < progress.size(); ++k) {
    EXPECT_EQ(progress[k].measured + progress[k].failed.size(), k);
    EXPECT_GE(progress[k].elapsed_s, progress[k - 1].elapsed_s);
  }
  // Every planned geometry exactly once: measured, or failed with a reason.
  std::map<size_t, int> seen;
  for (const auto& r : (*store)->Samples()) seen[r.plan_index]++;
  for (const auto& f : summary->failed) {
    seen[f.plan_index] += 100;
    EXPECT_FALSE(f.reason.empty());
  }
  for (size_t i = 0; i < plan.geometries.size(); ++i) {
    EXPECT_TRUE(seen[i] == 1 || seen[i] == 100) << "geometry " << i << " seen " << seen[i] << "\n"
                                                << summary->Report();
    // The detector arm stalls for good at 50°: what lies beyond cannot be reached and must be reported as
    // failed (with the stall as its reason); everything else must have been measured.
    if (plan.geometries[i].out.theta_deg < 49.9) {
      EXPECT_EQ(seen[i], 1) << "geometry " << i << "\n" << summary->Report();
    }
  }
  for (const auto& f : summary->failed) {
    EXPECT_GT(plan.geometries[f.plan_index].out.theta_deg, 50.0) << f.reason;
    EXPECT_NE(f.reason.find("stall"), std::string::npos) << f.reason;
  }
  EXPECT_EQ(summary->measured + summary->failed.size(), plan.geometries.size()) << summary->Report();
  // Recovery happened and is reported.
  EXPECT_GT(summary->link.bad_frames, 100u) << summary->Report();
  EXPECT_GT(summary->link.retries, 100u) << summary->Report();
  EXPECT_GE(summary->link.reconnects, 1u) << summary->Report();
  EXPECT_GE(summary->faults_cleared, 1) << summary->Report();
  EXPECT_GE(summary->rehomes, 1) << summary->Report();
  // No corrupted frame was accepted: every stored value agrees with the sample within its noise and 1%
  // for positioning: after a stall and re-homing the arms repeat to a few hundredths of a degree, which
  // on the flank of the 8° lobe is up to 1% (the reported u is the spectrometer noise only). A corrupted
  // spectrum would be off by far more.
  EXPECT_LT(MaxZ(**store, rig.options(), 0.01), 5.0) << summary->Report();
}

// The host process is killed (SIGKILL, mid-scan, right after its 4th sample was stored); a new host resumes
// from the store: the 4 samples are kept unchanged, none is measured twice, and the rest are measured.
TEST_F(ScannerTest, KilledHostResumesWithoutLossOrRepeat) {
  const ScanPlan plan = InPlaneSweep(45, -60, 60, 10, 10);
  const std::string path = (dir_ / "s.db").string();
  {
    sim::SimRig probe(RigOpts());
    ScanOptions o = Options(probe);
    ASSERT_TRUE(SampleStore::Create(path, plan, OutputGrid(o)).ok());
  }
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    sim::SimRig rig(RigOpts({}, 3));
    sim::SimLinkTransport link(rig);
    drivers::Rig host(link);
    if (!host.Connect().ok()) ::_exit(3);
    ScanOptions o = Options(rig);
    auto store = SampleStore::OpenForResume(path, plan, OutputGrid(o));
    if (!store.ok()) ::_exit(4);
    o.on_sample = [](const SampleRecord&, size_t done, size_t) {
      if (done == 4) ::kill(::getpid(), SIGKILL);
    };
    Scanner scanner(host, **store, o);
    (void)scanner.Run();
    ::_exit(5);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);

  std::vector<SampleRecord> before;
  {
    auto ro = SampleStore::OpenReadOnly(path);
    ASSERT_TRUE(ro.ok()) << ro.status().message();
    before = (*ro)->Samples();
  }
  ASSERT_EQ(before.size(), 4u);

  sim::SimRig rig(RigOpts({}, 4));
  sim::SimLinkTransport link(rig);
  drivers::Rig host(link);
  ASSERT_TRUE(host.Connect().ok());
  ScanOptions o = Options(rig);
  auto store = SampleStore::OpenForResume(path, plan, OutputGrid(o));
  ASSERT_TRUE(store.ok());
  Scanner scanner(host, **store, o);
  auto summary = scanner.Run();
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  EXPECT_EQ(summary->already_done, 4u);
  EXPECT_EQ(summary->measured, plan.geometries.size() - 4);
  const auto after = (*store)->Samples();
  ASSERT_EQ(after.size(), plan.geometries.size());
  for (const auto& b : before) {
    const auto it = std::find_if(after.begin(), after.end(),
                                 [&](const SampleRecord& a) { return a.plan_index == b.plan_index; });
    ASSERT_NE(it, after.end());
    EXPECT_EQ(it->f, b.f) << "a sample written before the kill changed";
  }
}

TEST(RebinTest, AveragesPixelsIntoBands) {
  std::vector<double> nm, f, u;
  for (int p = 375; p <= 785; ++p) {
    nm.push_back(p);
    f.push_back(p);
    u.push_back(1.0);
  }
  std::vector<double> fo, uo;
  ASSERT_TRUE(Rebin(nm, f, u, {380, 390}, 10, &fo, &uo).ok());
  EXPECT_DOUBLE_EQ(fo[0], 380);  // 375..385 inclusive: 11 pixels centred on 380
  EXPECT_NEAR(uo[0], std::sqrt(11.0) / 11, 1e-12);
  EXPECT_FALSE(Rebin(nm, f, u, {900}, 10, &fo, &uo).ok());
}

}  // namespace
}  // namespace nacre::scan
