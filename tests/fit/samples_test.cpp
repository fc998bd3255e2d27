#include "model/fit/samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "model/paint/paint.h"
#include "tests/fit/stand_in_model.h"

namespace nacre {
namespace {

std::shared_ptr<const SpectralBrdf> TestModel() {
  auto paint = ParsePaint(testing::kTestPaintJson);
  NACRE_CHECK(paint.ok()) << paint.status().message();
  return std::make_shared<testing::StandInModel>(*paint, WavelengthGrid::Uniform(400, 700, 20));
}

// The ASTM geometries first, then the sweep in their plane of incidence, in order of aspecular angle.
TEST(Samples, AstmWithPlaneSweepAddsInPlaneGeometries) {
  const std::vector<Geometry> astm = AstmGeometries();
  const std::vector<Geometry> g = AstmWithPlaneSweep(9);
  ASSERT_EQ(g.size(), astm.size() + 8);  // the sweep's middle point (aspecular 45°) is an ASTM geometry
  EXPECT_EQ(AstmWithPlaneSweep(10).size(), astm.size() + 10);
  for (size_t i = 0; i < astm.size(); ++i) EXPECT_EQ(g[i].out.theta_deg, astm[i].out.theta_deg);
  double last_aspecular = -90;
  for (size_t i = astm.size(); i < g.size(); ++i) {
    EXPECT_EQ(g[i].in.theta_deg, 45);
    EXPECT_TRUE(g[i].out.phi_deg == 0 || g[i].out.phi_deg == 180) << i;
    EXPECT_LT(g[i].out.theta_deg, 80);
    // Aspecular angle: from the mirror direction (45°, 180°) towards the source.
    const double aspecular = g[i].out.phi_deg == 180 ? 45 - g[i].out.theta_deg : 45 + g[i].out.theta_deg;
    EXPECT_GT(aspecular, last_aspecular);
    EXPECT_GT(aspecular, -30);
    EXPECT_LT(aspecular, 120);
    last_aspecular = aspecular;
  }
}

TEST(Samples, CsvRoundTripsExactly) {
  SyntheticOptions o;
  o.seed = 7;
  const SampleSet set = SynthesizeSamples(TestModel(), AstmGeometries(), o);
  ASSERT_EQ(set.samples.size(), 6u);
  const std::string text = SamplesCsvText(set);
  EXPECT_EQ(text.substr(0, 38), "theta_i,phi_i,theta_o,phi_o,f_400,f_42");
  auto back = ParseSamplesCsv(text, "mem.csv");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->wavelengths_nm, set.wavelengths_nm);
  for (size_t s = 0; s < set.samples.size(); ++s) {
    EXPECT_EQ(back->samples[s].f, set.samples[s].f);
    EXPECT_EQ(back->samples[s].u, set.samples[s].u);
    EXPECT_EQ(back->samples[s].geometry.out.theta_deg, set.samples[s].geometry.out.theta_deg);
  }
}

TEST(Samples, SyntheticNoiseIsDeterministicAndOfTheStatedSize) {
  SyntheticOptions o;
  o.relative_u = 0.02;
  o.seed = 3;
  const auto geos = HemisphereScan(200);
  ASSERT_EQ(geos.size(), 200u);
  const SampleSet a = SynthesizeSamples(TestModel(), geos, o), b = SynthesizeSamples(TestModel(), geos, o);
  o.add_noise = false;
  const SampleSet clean = SynthesizeSamples(TestModel(), geos, o);
  double sum2 = 0;
  size_t n = 0;
  for (size_t s = 0; s < a.samples.size(); ++s) {
    EXPECT_EQ(a.samples[s].f, b.samples[s].f);
    for (size_t l = 0; l < a.wavelengths_nm.size(); ++l) {
      const double z = (a.samples[s].f[l] - clean.samples[s].f[l]) / a.samples[s].u[l];
      sum2 += z * z;
      ++n;
    }
  }
  // 200 x 16 standard normal draws: the RMS is 1 within a few percent (sd of RMS ~ 1/sqrt(2n) = 1.3%).
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(n)), 1.0, 0.05);
}

TEST(Samples, SidecarGivesTheAperture) {
  const std::string dir = ::testing::TempDir();
  const std::string csv = dir + "/fit_samples_test.csv";
  SyntheticOptions o;
  o.aperture.source_half_angle_deg = 0.7;
  o.aperture.detector_half_angle_deg = 1.3;
  SampleSet set = SynthesizeSamples(TestModel(), AstmGeometries(), o);
  set.metadata.serial = "SN-1";
  ASSERT_TRUE(WriteSamples(csv, set).ok());
  EXPECT_EQ(SidecarPath(csv), dir + "/fit_samples_test.json");
  auto back = ReadSamples(csv);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->metadata.source_half_angle_deg.value_or(-1), 0.7);
  EXPECT_EQ(back->metadata.detector_half_angle_deg.value_or(-1), 1.3);
  EXPECT_EQ(back->metadata.serial, "SN-1");
  std::remove(csv.c_str());
  std::remove(SidecarPath(csv).c_str());
}

// The sidecar `nacre scan` writes (apps/nacre/cmd_scan.cpp): the instrument is an object, the time "started".
TEST(Samples, ReadsTheScanSidecar) {
  const std::string text = R"({"aperture": {"detector_half_angle_deg": 1.0, "source_half_angle_deg": 0.5},
    "instrument": {"firmware": "1.0.0", "model": "NACRE-GR4", "serial": "SIM-00001", "protocol_version": 1},
    "started": "2026-12-13T23:54:02Z", "finished": "2026-12-13T23:54:32Z"})";
  auto m = ParseSampleSidecar(text, "astm.json");
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->instrument, "NACRE-GR4");
  EXPECT_EQ(m->serial, "SIM-00001");
  EXPECT_EQ(m->time, "2026-12-13T23:54:02Z");
  EXPECT_EQ(m->detector_half_angle_deg.value_or(-1), 1.0);
  auto bad = ParseSampleSidecar(R"({"instrument": {"serial": 7}})", "x.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("instrument.serial"), std::string::npos) << bad.status().message();
}

// The scan's spectral bands (each value the mean of the spectrometer's pixels within half a band) survive
// the sidecar, and a band the pixels do not reach, or a malformed field, is refused by name.
TEST(Samples, SidecarGivesTheSpectralBands) {
  const std::string dir = ::testing::TempDir();
  const std::string csv = dir + "/fit_samples_bands_test.csv";
  SampleSet set = SynthesizeSamples(TestModel(), AstmGeometries(), SyntheticOptions{});
  SpectralBands bands;
  for (double p = set.wavelengths_nm.front() - 0.5; p <= set.wavelengths_nm.back() + 0.5; p += 0.5)
    bands.pixel_nm.push_back(p);
  bands.band_nm = 7.5;
  set.metadata.bands = bands;
  ASSERT_TRUE(WriteSamples(csv, set).ok());
  auto back = ReadSamples(csv);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_TRUE(back->metadata.bands.has_value());
  EXPECT_EQ(back->metadata.bands->pixel_nm, bands.pixel_nm);
  EXPECT_EQ(back->metadata.bands->band_nm, 7.5);
  // Pixels that stop short of the CSV's last wavelength.
  set.metadata.bands->pixel_nm.resize(10);
  ASSERT_TRUE(WriteSamples(csv, set).ok());
  auto short_pixels = ReadSamples(csv);
  ASSERT_FALSE(short_pixels.ok());
  EXPECT_NE(short_pixels.status().message().find("spectral_bands: no pixel within 3.75 nm of the band at"),
            std::string::npos)
      << short_pixels.status().message();
  std::remove(csv.c_str());
  std::remove(SidecarPath(csv).c_str());
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"({"spectral_bands": 3})", "spectral_bands: expected an object"},
      {R"({"spectral_bands": {"rule": "gauss", "band_nm": 10, "pixel_nm": [500]}})",
       "spectral_bands.rule: expected \"pixel_mean\""},
      {R"({"spectral_bands": {"rule": "pixel_mean", "pixel_nm": [500]}})",
       "spectral_bands.band_nm: expected a number"},
      {R"({"spectral_bands": {"rule": "pixel_mean", "band_nm": -1, "pixel_nm": [500]}})",
       "spectral_bands.band_nm: expected a width > 0 nm"},
      {R"({"spectral_bands": {"rule": "pixel_mean", "band_nm": 10, "pixel_nm": [500, "x"]}})",
       "spectral_bands.pixel_nm[1]: expected a number"},
      {R"({"spectral_bands": {"rule": "pixel_mean", "band_nm": 10, "pixel_nm": [500, 499]}})",
       "spectral_bands.pixel_nm[1]: expected finite wavelengths in increasing order"},
  };
  for (const auto& [text, expect] : bad) {
    auto m = ParseSampleSidecar(text, "s.json");
    ASSERT_FALSE(m.ok()) << text;
    EXPECT_EQ(m.status().message().rfind("s.json: " + expect, 0), 0u) << m.status().message();
  }
}

// One sidecar shape: every writer gives the instrument as an object and the start as "started", as
// `nacre scan` does; an older flat file still reads, keeps its other fields and is rewritten in that shape.
TEST(Samples, OneSidecarShapeForEveryWriter) {
  SampleMetadata m;
  m.instrument = "synthetic";
  m.serial = "SN-2";
  m.time = "2026-12-21T10:00:00Z";
  const std::string text = SampleSidecarText(m);
  const auto doc = nlohmann::json::parse(text);
  EXPECT_EQ(doc["instrument"]["model"], "synthetic");
  EXPECT_EQ(doc["instrument"]["serial"], "SN-2");
  EXPECT_EQ(doc["started"], "2026-12-21T10:00:00Z");
  EXPECT_FALSE(doc.contains("serial") || doc.contains("time"));
  auto back = ParseSampleSidecar(text, "s.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->instrument, "synthetic");
  EXPECT_EQ(back->serial, "SN-2");
  EXPECT_EQ(back->time, "2026-12-21T10:00:00Z");

  const std::string flat = R"({"schema": "nacre.samples/1", "instrument": "old synth", "serial": "SN-3",
    "time": "2026-12-14T09:00:00Z", "note": "kept"})";
  auto old = ParseSampleSidecar(flat, "old.json");
  ASSERT_TRUE(old.ok()) << old.status().message();
  EXPECT_EQ(old->instrument, "old synth");
  EXPECT_EQ(old->serial, "SN-3");
  const auto rewritten = nlohmann::json::parse(SampleSidecarText(*old));
  EXPECT_EQ(rewritten["instrument"]["model"], "old synth");
  EXPECT_EQ(rewritten["instrument"]["serial"], "SN-3");
  EXPECT_EQ(rewritten["started"], "2026-12-14T09:00:00Z");
  EXPECT_EQ(rewritten["note"], "kept");
  EXPECT_FALSE(rewritten.contains("serial") || rewritten.contains("time"));
}

TEST(Samples, BadFilesNameTheProblem) {
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"theta_i,phi_i,theta_o,phi_o\n45,0,45,180\n", "no f_<nm> columns"},
      {"theta_i,phi_i,theta_o,phi_o,f_500\n45,0,45,180,0.1\n", "no matching \"u_500\""},
      {"theta_i,phi_i,theta_o,phi_o,f_500,u_500,u_600\n45,0,45,180,0.1,0.01,0.1\n",
       "\"u_600\" has no matching"},
      {"theta_i,phi_i,theta_o,phi_o,f_500,u_500\n45,0,45,180,0.1,0\n", "u_500: 0 is not > 0"},
      {"theta_i,phi_i,theta_o,phi_o,f_500,u_500\n45,0,95,180,0.1,0.01\n", "theta_o: 95 is outside"},
      {"theta_i,phi_i,theta_o,phi_o,f_600,u_600,f_500,u_500\n45,0,45,180,0.1,0.01,0.1,0.01\n",
       "must increase"},
      {"theta_i,phi_i,theta_o,f_500,u_500\n45,0,45,0.1,0.01\n", "phi_o"},
      {"theta_i,phi_i,theta_o,phi_o,f_500,u_500\n", "no data rows"},
  };
  for (const Case& c : cases) {
    auto s = ParseSamplesCsv(c.text, "x.csv");
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_NE(s.status().message().find(c.expect), std::string::npos) << s.status().message();
  }
  EXPECT_FALSE(ParseSampleSidecar("{\"aperture\": {\"source_half_angle_deg\": 20}}", "s.json").ok());
  EXPECT_FALSE(ParseSampleSidecar("{\"aperture\": 3}", "s.json").ok());
  EXPECT_FALSE(ParseSampleSidecar("[1", "s.json").ok());
}

// Values outside the stated ranges name the row and column: one 1e300 made the fit's cost nan (an
// "internal error" from Ceres) instead of bad input.
TEST(Samples, ValuesOutsideTheStatedRangesNameRowAndColumn) {
  const std::string head =
      "theta_i,phi_i,theta_o,phi_o,f_500,u_500,f_600,u_600\n45,0,45,180,0.1,0.01,0.1,0.01\n";
  struct Case {
    std::string row, expect;
  };
  const std::vector<Case> cases = {
      {"45,0,30,180,1e300,0.01,0.1,0.01",
       "x.csv: data row 2, f_500 = 1e+300 is outside [-1e+06, 1e+06] sr^-1"},
      {"45,0,30,180,0.1,0.01,-2e6,0.01", "data row 2, f_600 = -2e+06 is outside"},
      {"45,0,30,180,0.1,1e300,0.1,0.01", "data row 2, u_500 = 1e+300 is outside [1e-09, 1e+06] sr^-1"},
      {"45,0,30,180,0.1,0.01,0.1,1e-300", "data row 2, u_600 = 1e-300 is outside"},
      {"45,1e300,30,180,0.1,0.01,0.1,0.01", "data row 2, phi_i = 1e+300 is outside [-360, 360] degrees"},
      {"45,0,30,-400,0.1,0.01,0.1,0.01", "data row 2, phi_o = -400 is outside"},
  };
  for (const Case& c : cases) {
    auto s = ParseSamplesCsv(head + c.row + "\n", "x.csv");
    ASSERT_FALSE(s.ok()) << c.row;
    EXPECT_NE(s.status().message().find(c.expect), std::string::npos) << s.status().message();
  }
  // The ends of the ranges are accepted.
  EXPECT_TRUE(ParseSamplesCsv(head + "45,-360,30,360,1e6,1e6,-1e6,1e-9\n", "x.csv").ok());
}

// A geometry given twice is refused naming both rows (docs/fit.md, "Repeated geometries"): a file whose
// rows were all duplicated was accepted, and the fit's uncertainties shrank by sqrt(2).
TEST(Samples, RepeatedGeometriesAreRefused) {
  const std::string head = "theta_i,phi_i,theta_o,phi_o,f_500,u_500\n";
  const std::string a = "45,0,30,180,0.1,0.01\n", b = "45,0,60,180,0.2,0.01\n";
  auto twice = ParseSamplesCsv(head + a + b + a + b, "x.csv");
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().message(),
            "x.csv: data row 3 repeats the geometry of data row 1; give each geometry once (repeated "
            "measurements as their mean and its u: docs/fit.md)");
  // The same directions written differently are the same geometry: phi +-180, any phi at the pole.
  EXPECT_FALSE(ParseSamplesCsv(head + a + "45,0,30,-180,0.1,0.01\n", "x.csv").ok());
  EXPECT_FALSE(ParseSamplesCsv(head + "45,0,0,0,0.1,0.01\n45,0,0,90,0.1,0.01\n", "x.csv").ok());
  // Different geometries, however close, are not.
  EXPECT_TRUE(ParseSamplesCsv(head + a + "45,0,30.001,180,0.1,0.01\n", "x.csv").ok());
}

}  // namespace
}  // namespace nacre
