#include "model/fit/samples.h"

#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "base/csv.h"
#include "base/range.h"
#include "base/text_file.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// "f_380" -> 380 when the name starts with prefix and the rest is a positive number.
bool WavelengthOf(const std::string& name, const std::string& prefix, double* nm) {
  if (name.rfind(prefix, 0) != 0) return false;
  const std::string rest = name.substr(prefix.size());
  if (rest.empty()) return false;
  char* end = nullptr;
  *nm = std::strtod(rest.c_str(), &end);
  return end == rest.c_str() + rest.size() && *nm > 0;
}

// The stated ranges of a sample's numbers (docs/commands/fit.md): an azimuth within a turn either way; f
// and u within 1e6 sr^-1 (a glint seen through a 1° aperture is about 1e3), u at least 1e-9 sr^-1. Beyond
// them a value is a typo or a unit slip, and the fit's squared residuals ((f - f_model) / u)^2 would
// overflow to inf and the solver's cost to nan.
constexpr double kMaxAbsPhiDeg = 360;
constexpr double kMaxAbsF = 1e6;
constexpr double kMinU = 1e-9;

// Two rows with the same directions (to 1e-9, phi modulo a turn) are the same geometry.
std::array<long long, 6> GeometryKey(const Geometry& g) {
  std::array<long long, 6> key{};
  const Vector3 wi = DirectionFromDeg(g.in), wo = DirectionFromDeg(g.out);
  for (int c = 0; c < 3; ++c) {
    key[static_cast<size_t>(c)] = std::llround(wi[c] * 1e9);
    key[static_cast<size_t>(c + 3)] = std::llround(wo[c] * 1e9);
  }
  return key;
}

}  // namespace

StatusOr<SampleSet> ParseSamplesCsv(const std::string& text, const std::string& source) {
  NACRE_ASSIGN_OR_RETURN(auto table, ParseCsv(text, source, {"theta_i", "phi_i", "theta_o", "phi_o"}));
  SampleSet set;
  std::vector<int> f_col, u_col;
  for (size_t c = 0; c < table.header.size(); ++c) {
    double nm = 0;
    const std::string& name = table.header[c];
    if (WavelengthOf(name, "f_", &nm)) {
      if (!set.wavelengths_nm.empty() && !(nm > set.wavelengths_nm.back())) {
        return Status::Error(source + ": header column " + std::to_string(c + 1) + " \"" + name +
                             "\": wavelengths of the f_ columns must increase");
      }
      set.wavelengths_nm.push_back(nm);
      f_col.push_back(static_cast<int>(c));
      const int u = table.Column("u_" + name.substr(2));
      if (u < 0) {
        return Status::Error(source + ": header: \"" + name + "\" has no matching \"u_" + name.substr(2) +
                             "\" column (its standard uncertainty)");
      }
      u_col.push_back(u);
    } else if (WavelengthOf(name, "u_", &nm)) {
      if (table.Column("f_" + name.substr(2)) < 0) {
        return Status::Error(source + ": header: \"" + name + "\" has no matching \"f_" + name.substr(2) +
                             "\" column");
      }
    }
  }
  if (set.wavelengths_nm.empty()) {
    return Status::Error(
        source + ": header: no f_<nm> columns; expected theta_i,phi_i,theta_o,phi_o,f_380,...,u_380,...");
  }
  const int ti = table.Column("theta_i"), pi = table.Column("phi_i");
  const int to = table.Column("theta_o"), po = table.Column("phi_o");
  // Data lines: the table keeps no line numbers, so rows are numbered among data rows (1 = first).
  std::map<std::array<long long, 6>, size_t> seen;  // geometry -> its first data row
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<double>& row = table.rows[r];
    const std::string where = source + ": data row " + std::to_string(r + 1);
    BrdfSample s;
    s.geometry.in = {row[static_cast<size_t>(ti)], row[static_cast<size_t>(pi)]};
    s.geometry.out = {row[static_cast<size_t>(to)], row[static_cast<size_t>(po)]};
    for (auto [name, v] :
         {std::pair{"theta_i", s.geometry.in.theta_deg}, {"theta_o", s.geometry.out.theta_deg}}) {
      if (!(v >= 0 && v < 90)) {
        return Status::Error(where + ", " + name + ": " + Num(v) + " is outside [0, 90) (reflection only)");
      }
    }
    for (auto [name, v] : {std::pair{"phi_i", s.geometry.in.phi_deg}, {"phi_o", s.geometry.out.phi_deg}}) {
      NACRE_RETURN_IF_ERROR(CheckInRange(v, -kMaxAbsPhiDeg, kMaxAbsPhiDeg, where + ", " + name, " degrees"));
    }
    const auto [first, fresh] = seen.emplace(GeometryKey(s.geometry), r + 1);
    if (!fresh) {
      return Status::Error(
          where + " repeats the geometry of data row " + std::to_string(first->second) +
          "; give each geometry once (repeated measurements as their mean and its u: docs/fit.md)");
    }
    for (size_t l = 0; l < f_col.size(); ++l) {
      const double f = row[static_cast<size_t>(f_col[l])], u = row[static_cast<size_t>(u_col[l])];
      const std::string& f_name = table.header[static_cast<size_t>(f_col[l])];
      const std::string& u_name = table.header[static_cast<size_t>(u_col[l])];
      if (!(u > 0)) {
        return Status::Error(where + ", " + u_name + ": " + Num(u) +
                             " is not > 0; expected the standard uncertainty of f");
      }
      NACRE_RETURN_IF_ERROR(CheckInRange(f, -kMaxAbsF, kMaxAbsF, where + ", " + f_name, " sr^-1"));
      NACRE_RETURN_IF_ERROR(CheckInRange(u, kMinU, kMaxAbsF, where + ", " + u_name, " sr^-1"));
      s.f.push_back(f);
      s.u.push_back(u);
    }
    set.samples.push_back(std::move(s));
  }
  if (set.samples.empty()) return Status::Error(source + ": no data rows");
  return set;
}

namespace {

// The sidecar's "spectral_bands" object; `where` names it in errors.
StatusOr<SpectralBands> ParseBands(const json& b, const std::string& where) {
  if (!b.is_object()) return Status::Error(where + ": expected an object");
  if (!b.contains("rule") || b["rule"] != "pixel_mean")
    return Status::Error(where +
                         ".rule: expected \"pixel_mean\" (the mean of the pixels within half a band)");
  if (!b.contains("band_nm") || !b["band_nm"].is_number())
    return Status::Error(where + ".band_nm: expected a number");
  if (!b.contains("pixel_nm") || !b["pixel_nm"].is_array())
    return Status::Error(where + ".pixel_nm: expected an array");
  SpectralBands bands;
  bands.band_nm = b["band_nm"].get<double>();
  for (size_t p = 0; p < b["pixel_nm"].size(); ++p) {
    const json& v = b["pixel_nm"][p];
    if (!v.is_number())
      return Status::Error(where + ".pixel_nm[" + std::to_string(p) + "]: expected a number");
    bands.pixel_nm.push_back(v.get<double>());
  }
  const Status ok = ValidateBands(bands, {});
  if (!ok.ok()) return Status::Error(where + "." + ok.message());
  return bands;
}

}  // namespace

StatusOr<SampleMetadata> ParseSampleSidecar(const std::string& json_text, const std::string& source) {
  json doc = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return Status::Error(source + ": not valid JSON");
  if (!doc.is_object()) return Status::Error(source + ": expected a JSON object");
  SampleMetadata m;
  m.sidecar_json = json_text;
  // Every writer gives the instrument as an object (model, serial, firmware, ...) and the start time as
  // "started" (SampleSidecarText); files of fit-synth before 2026-12-21 have flat strings, still read.
  if (doc.contains("instrument") && doc["instrument"].is_object()) {
    const json& inst = doc["instrument"];
    for (auto [key, out] : {std::pair{"model", &m.instrument}, {"serial", &m.serial}}) {
      if (!inst.contains(key)) continue;
      if (!inst[key].is_string())
        return Status::Error(source + ": instrument." + key + ": expected a string");
      *out = inst[key].get<std::string>();
    }
  }
  if (!doc.contains("time") && doc.contains("started")) {
    if (!doc["started"].is_string()) return Status::Error(source + ": started: expected a string");
    m.time = doc["started"].get<std::string>();
  }
  for (auto [key, out] : {std::pair{"instrument", &m.instrument}, {"serial", &m.serial}, {"time", &m.time}}) {
    if (!doc.contains(key) || (std::string(key) == "instrument" && doc[key].is_object())) continue;
    if (doc[key].is_string()) {
      *out = doc[key].get<std::string>();
    } else if (doc[key].is_number()) {
      *out = doc[key].dump();
    } else {
      return Status::Error(source + ": " + key + ": expected a string (or, for instrument, an object)");
    }
  }
  if (doc.contains("aperture")) {
    const json& a = doc["aperture"];
    if (!a.is_object()) return Status::Error(source + ": aperture: expected an object");
    for (auto [key, out] : {std::pair{"source_half_angle_deg", &m.source_half_angle_deg},
                            {"detector_half_angle_deg", &m.detector_half_angle_deg}}) {
      if (!a.contains(key)) continue;
      if (!a[key].is_number()) return Status::Error(source + ": aperture." + key + ": expected a number");
      const double v = a[key].get<double>();
      if (!(v >= 0 && v <= 10)) {
        return Status::Error(source + ": aperture." + key + ": " + Num(v) + " is outside [0, 10] degrees");
      }
      *out = v;
    }
  }
  if (doc.contains("spectral_bands")) {
    NACRE_ASSIGN_OR_RETURN(m.bands, ParseBands(doc["spectral_bands"], source + ": spectral_bands"));
  }
  return m;
}

std::string SidecarPath(const std::string& csv_path) {
  const std::string ext = ".csv";
  if (csv_path.size() > ext.size() && csv_path.compare(csv_path.size() - ext.size(), ext.size(), ext) == 0) {
    return csv_path.substr(0, csv_path.size() - ext.size()) + ".json";
  }
  return csv_path + ".json";
}

StatusOr<SampleSet> ReadSamples(const std::string& csv_path) {
  NACRE_ASSIGN_OR_RETURN(auto text, ReadTextFile(csv_path));
  NACRE_ASSIGN_OR_RETURN(auto set, ParseSamplesCsv(text, csv_path));
  const std::string sidecar = SidecarPath(csv_path);
  std::ifstream probe(sidecar);
  if (probe) {
    NACRE_ASSIGN_OR_RETURN(auto stext, ReadTextFile(sidecar));
    NACRE_ASSIGN_OR_RETURN(auto meta, ParseSampleSidecar(stext, sidecar));
    set.metadata = std::move(meta);
    if (set.metadata.bands) {
      const Status ok = ValidateBands(*set.metadata.bands, set.wavelengths_nm);
      if (!ok.ok())
        return Status::Error(sidecar + ": spectral_bands: " + ok.message() + " (the CSV's wavelengths)");
    }
  }
  return set;
}

std::string SamplesCsvText(const SampleSet& set) {
  std::ostringstream os;
  std::vector<std::string> header = {"theta_i", "phi_i", "theta_o", "phi_o"};
  const auto name = [](const char* p, double nm) {
    std::ostringstream n;
    n << p << nm;
    return n.str();
  };
  for (double nm : set.wavelengths_nm) header.push_back(name("f_", nm));
  for (double nm : set.wavelengths_nm) header.push_back(name("u_", nm));
  WriteCsvHeader(os, header);
  for (const BrdfSample& s : set.samples) {
    std::vector<double> row = {s.geometry.in.theta_deg, s.geometry.in.phi_deg, s.geometry.out.theta_deg,
                               s.geometry.out.phi_deg};
    row.insert(row.end(), s.f.begin(), s.f.end());
    row.insert(row.end(), s.u.begin(), s.u.end());
    WriteCsvRow(os, row);
  }
  return os.str();
}

std::string SpectralBandsJson(const SpectralBands& bands) {
  json b = {{"rule", "pixel_mean"}, {"band_nm", bands.band_nm}, {"pixel_nm", bands.pixel_nm}};
  return b.dump();
}

std::string SampleSidecarText(const SampleMetadata& m) {
  json doc = json::object();
  if (!m.sidecar_json.empty()) {
    json old = json::parse(m.sidecar_json, nullptr, false);
    if (old.is_object()) doc = old;
  }
  doc["schema"] = "nacre.samples/1";
  // One shape, the scan's: the instrument an object, the start time "started". An older file's flat
  // "instrument", "serial" and "time" (read into m) move there.
  if (!doc.contains("instrument") || !doc["instrument"].is_object()) doc["instrument"] = json::object();
  if (!m.instrument.empty()) doc["instrument"]["model"] = m.instrument;
  if (!m.serial.empty()) doc["instrument"]["serial"] = m.serial;
  if (doc["instrument"].empty()) doc.erase("instrument");
  doc.erase("serial");
  if (!m.time.empty()) doc["started"] = m.time;
  doc.erase("time");
  if (m.source_half_angle_deg) doc["aperture"]["source_half_angle_deg"] = *m.source_half_angle_deg;
  if (m.detector_half_angle_deg) doc["aperture"]["detector_half_angle_deg"] = *m.detector_half_angle_deg;
  if (m.bands) doc["spectral_bands"] = json::parse(SpectralBandsJson(*m.bands));
  return doc.dump(2) + "\n";
}

Status WriteSamples(const std::string& csv_path, const SampleSet& set) {
  for (auto [path, text] :
       {std::pair{csv_path, SamplesCsvText(set)}, {SidecarPath(csv_path), SampleSidecarText(set.metadata)}}) {
    std::ofstream out(path, std::ios::binary);
    out << text;
    out.close();
    if (!out) return Status::Error(path + ": cannot write the file");
  }
  return Status::Ok();
}

SampleSet SynthesizeSamples(std::shared_ptr<const SpectralBrdf> model,
                            const std::vector<Geometry>& geometries, const SyntheticOptions& options) {
  const ApertureAveragedBrdf seen(std::move(model), options.aperture);
  SampleSet set;
  set.wavelengths_nm = seen.wavelengths_nm();
  const size_t nw = set.wavelengths_nm.size();
  const std::vector<SpectralBrdf::Query> queries = QueriesFor(geometries);
  std::vector<double> f(queries.size() * nw);
  seen.EvalBatch(queries, f, {});
  std::mt19937_64 rng(options.seed);
  // Box–Muller from the raw 64-bit output: std::normal_distribution is not the same on every library.
  const auto uniform = [&rng] {
    return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  const auto normal = [&] { return std::sqrt(-2.0 * std::log(uniform())) * std::cos(2 * kPi * uniform()); };
  for (size_t q = 0; q < geometries.size(); ++q) {
    BrdfSample s;
    s.geometry = geometries[q];
    for (size_t l = 0; l < nw; ++l) {
      const double v = f[q * nw + l];
      const double u = options.relative_u * std::abs(v) + options.absolute_u_floor;
      s.u.push_back(u);
      s.f.push_back(options.add_noise ? v + u * normal() : v);
    }
    set.samples.push_back(std::move(s));
  }
  set.metadata.instrument = options.instrument;
  set.metadata.source_half_angle_deg = options.aperture.source_half_angle_deg;
  set.metadata.detector_half_angle_deg = options.aperture.detector_half_angle_deg;
  return set;
}

std::vector<Geometry> AstmGeometries() {
  std::vector<Geometry> g;
  for (const AspecularGeometry& a : AstmE2194Geometries()) g.push_back(a.geometry);
  return g;
}

std::vector<Geometry> HemisphereScan(int count) {
  std::vector<Geometry> out;
  const double incidences[] = {15, 30, 45, 60};
  const double golden_deg = 180.0 * (3.0 - std::sqrt(5.0));
  const double cos_max = std::cos(Radians(80));
  for (int i = 0; i < 4; ++i) {
    const int m = count / 4 + (i < count % 4 ? 1 : 0);
    const int arc = m / 2, spiral = m - arc;
    const double ti = incidences[i];
    for (int k = 0; k < arc; ++k) {
      // In-plane: aspecular angle from -25° to 100° (limited to theta_o < 80°).
      const double a = -25 + 125.0 * (k + 0.5) / arc;
      double s = ti - a;  // signed polar angle, > 0 on the mirror side (phi = 180°)
      s = std::clamp(s, -79.0, 79.0);
      out.push_back({{ti, 0}, {std::abs(s), s >= 0 ? 180.0 : 0.0}});
    }
    for (int k = 0; k < spiral; ++k) {
      const double c = 1 - (1 - cos_max) * (k + 0.5) / spiral;
      const double phi = std::fmod(k * golden_deg + 7.0 * i, 360.0);
      out.push_back({{ti, 0}, {Degrees(std::acos(c)), phi > 180 ? phi - 360 : phi}});
    }
  }
  return out;
}

std::vector<Geometry> AstmWithPlaneSweep(int count) {
  std::vector<Geometry> out = AstmGeometries();
  const size_t astm = out.size();
  for (int k = 0; k < count; ++k) {
    const double a = -30 + 150.0 * (k + 0.5) / count;
    const double s = std::clamp(45 - a, -79.0, 79.0);  // signed polar angle, > 0 on the mirror side
    const Geometry g{{45, 0}, {std::abs(s), s >= 0 ? 180.0 : 0.0}};
    bool repeats = false;  // an ASTM geometry itself (a fit takes each geometry once)
    for (size_t i = 0; i < astm; ++i) {
      const bool normal = out[i].out.theta_deg < 1e-9 && g.out.theta_deg < 1e-9;  // any azimuth
      repeats =
          repeats || normal ||
          (out[i].out.phi_deg == g.out.phi_deg && std::abs(out[i].out.theta_deg - g.out.theta_deg) < 1e-9);
    }
    if (!repeats) out.push_back(g);
  }
  return out;
}

}  // namespace nacre
