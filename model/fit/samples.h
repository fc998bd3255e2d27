// Measured BRDF samples as the fit reads them: the scan's SAMPLES.csv
//   theta_i,phi_i,theta_o,phi_o,f_380,...,f_780,u_380,...,u_780
// (angles in degrees, f the aperture-averaged BRDF in sr^-1, u its standard uncertainty, wavelengths
// taken from the column names) and its JSON sidecar SAMPLES.json (instrument, serial, time,
// temperatures and the aperture's half-angles; docs/fit.md lists the fields read). Also a synthetic-data
// generator (a model seen through the aperture, plus Gaussian noise of a given relative u, fixed seed)
// that writes the same format, for tests and benchmarks.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/core/aperture.h"
#include "model/core/brdf.h"
#include "model/spectra/bands.h"

namespace nacre {

struct BrdfSample {
  Geometry geometry;
  std::vector<double> f;  // sr^-1, one per wavelength
  std::vector<double> u;  // standard uncertainty of f, > 0
};

// What the sidecar says about the measurement. Fields the file does not give stay empty.
struct SampleMetadata {
  std::string instrument;
  std::string serial;
  std::string time;
  std::optional<double> source_half_angle_deg;
  std::optional<double> detector_half_angle_deg;
  // "spectral_bands": how each value came from the spectrometer's pixels (model/spectra/bands.h). A fit
  // averages its model over the same bands; without it, values are taken at the band centres.
  std::optional<SpectralBands> bands;
  std::string sidecar_json;  // the whole sidecar, kept for the report ("" when there is none)
};

struct SampleSet {
  std::vector<double> wavelengths_nm;  // increasing
  std::vector<BrdfSample> samples;
  SampleMetadata metadata;
};

// Parses SAMPLES.csv text. Every f_<nm> needs its u_<nm>; f must be finite and u > 0; angles in range
// (theta in [0, 90), both directions above the surface). Errors name the file, line and column.
StatusOr<SampleSet> ParseSamplesCsv(const std::string& text, const std::string& source);
// Parses a sidecar. Reads "instrument", "serial", "time" (strings),
// "aperture": {"source_half_angle_deg", "detector_half_angle_deg"} (numbers in [0, 10]) and
// "spectral_bands": {"rule": "pixel_mean", "band_nm": W, "pixel_nm": [...]}.
StatusOr<SampleMetadata> ParseSampleSidecar(const std::string& json_text, const std::string& source);
// Reads csv_path and, when it exists, the sidecar beside it (same name with .json instead of .csv).
StatusOr<SampleSet> ReadSamples(const std::string& csv_path);
// The sidecar path for a CSV path: "scan.csv" -> "scan.json" (appends .json if there is no .csv).
std::string SidecarPath(const std::string& csv_path);

// The sidecar's "spectral_bands" object, as JSON text.
std::string SpectralBandsJson(const SpectralBands& bands);

// The sidecar's text, the one shape every writer uses (`nacre scan` adds its own fields to it):
// {"schema": "nacre.samples/1", "instrument": {"model", "serial"}, "started", "aperture", "spectral_bands"},
// over the fields of metadata.sidecar_json, which it keeps.
std::string SampleSidecarText(const SampleMetadata& metadata);
// Writes the CSV (full precision) and the sidecar (aperture and the other metadata).
std::string SamplesCsvText(const SampleSet& set);
Status WriteSamples(const std::string& csv_path, const SampleSet& set);

// Synthetic measurement: f = model through the aperture; u = relative_u * |f| + absolute_u_floor;
// the written f adds u * N(0, 1) (Box–Muller on a 64-bit Mersenne Twister seeded with `seed`, so the
// data are the same on every platform).
struct SyntheticOptions {
  double relative_u = 0.01;
  double absolute_u_floor = 1e-4;  // sr^-1; keeps u > 0 where f is ~0
  std::uint64_t seed = 1;
  bool add_noise = true;
  ApertureOptions aperture;
  std::string instrument = "synthetic";
};
SampleSet SynthesizeSamples(std::shared_ptr<const SpectralBrdf> model,
                            const std::vector<Geometry>& geometries, const SyntheticOptions& options);

// The six ASTM E2194 geometries (45° incidence, aspecular -15°...110°).
std::vector<Geometry> AstmGeometries();
// A deterministic `count`-geometry scan of the hemisphere: incidence at 15°, 30°, 45°, 60° (phi = 0),
// each with an equal share of viewing directions on a Fibonacci spiral over theta_o < 80°, plus the
// in-plane mirror-side arc — the kind of scan the rig's `scan` command makes.
std::vector<Geometry> HemisphereScan(int count);
// The six ASTM geometries and an in-plane sweep at their 45° incidence: `count` viewing directions at
// aspecular angles evenly spaced over (-30°, 120°) (limited to theta_o < 80°), less any that is an ASTM
// geometry (a fit takes each geometry once): the multi-angle instruments' geometries and the lobe between
// them.
std::vector<Geometry> AstmWithPlaneSweep(int count);

}  // namespace nacre
