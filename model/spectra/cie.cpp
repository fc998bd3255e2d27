#include "model/spectra/cie.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "base/csv.h"

namespace nacre::embedded {
// Defined by the files CMake generates from data/cie/ (nacre_embed_text in CMakeLists.txt).
extern const char* const kCie1931Cmf1nm;
extern const char* const kCie1964Cmf1nm;
extern const char* const kCieIlluminants5nm;
}  // namespace nacre::embedded

namespace nacre {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// The embedded tables are part of the program: a parse failure is a build bug, not bad input.
CsvTable ParseEmbedded(const char* text, const std::string& name, const std::vector<std::string>& cols) {
  auto table = ParseCsv(text, name, cols);
  NACRE_CHECK(table.ok()) << table.status().message();
  return std::move(table).value();
}

CmfTable ParseCmf(const char* text, const std::string& name) {
  const CsvTable t = ParseEmbedded(text, name, {"nm", "xbar", "ybar", "zbar"});
  const int c_nm = t.Column("nm"), cx = t.Column("xbar"), cy = t.Column("ybar"), cz = t.Column("zbar");
  CmfTable cmf;
  for (const auto& row : t.rows) {
    cmf.nm.push_back(row[c_nm]);
    cmf.xbar.push_back(row[cx]);
    cmf.ybar.push_back(row[cy]);
    cmf.zbar.push_back(row[cz]);
  }
  // The integration in colorimetry.cpp relies on a 1 nm table covering 360–830 nm.
  NACRE_CHECK_EQ(cmf.nm.size(), 471u) << name;
  for (size_t i = 0; i < cmf.nm.size(); ++i)
    NACRE_CHECK_EQ(cmf.nm[i], 360.0 + static_cast<double>(i)) << name;
  return cmf;
}

struct Illuminants {
  PiecewiseLinearSpectrum d65, d50, a;
};

Illuminants ParseIlluminants() {
  const CsvTable t =
      ParseEmbedded(embedded::kCieIlluminants5nm, "data/cie/illuminants_A_D50_D65_5nm_300_780.csv",
                    {"nm", "A", "D50", "D65"});
  std::vector<double> nm, a, d50, d65;
  for (const auto& row : t.rows) {
    nm.push_back(row[t.Column("nm")]);
    a.push_back(row[t.Column("A")]);
    d50.push_back(row[t.Column("D50")]);
    d65.push_back(row[t.Column("D65")]);
  }
  auto make = [&](std::vector<double> v) {
    auto s = PiecewiseLinearSpectrum::Create(nm, std::move(v));
    NACRE_CHECK(s.ok()) << s.status().message();
    return std::move(s).value();
  };
  NACRE_CHECK(!nm.empty() && nm.front() <= 360 && nm.back() >= 780) << "illuminant table range";
  return Illuminants{make(d65), make(d50), make(a)};
}

const Illuminants& IlluminantTables() {
  static const Illuminants* const tables = new Illuminants(ParseIlluminants());  // C++11 magic static
  return *tables;
}

}  // namespace

std::string ToString(Observer observer) {
  switch (observer) {
    case Observer::k2Deg:
      return "2";
    case Observer::k10Deg:
      return "10";
  }
  NACRE_CHECK(false) << "unknown Observer " << static_cast<int>(observer);
  return "";
}

StatusOr<Observer> ObserverFromString(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "2" || t == "2deg" || t == "2°") return Observer::k2Deg;
  if (t == "10" || t == "10deg" || t == "10°") return Observer::k10Deg;
  return Status::Error("observer '" + text + "': expected 2 (CIE 1931) or 10 (CIE 1964)");
}

std::string ToString(Illuminant illuminant) {
  switch (illuminant) {
    case Illuminant::kD65:
      return "D65";
    case Illuminant::kD50:
      return "D50";
    case Illuminant::kA:
      return "A";
  }
  NACRE_CHECK(false) << "unknown Illuminant " << static_cast<int>(illuminant);
  return "";
}

StatusOr<Illuminant> IlluminantFromString(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "d65") return Illuminant::kD65;
  if (t == "d50") return Illuminant::kD50;
  if (t == "a") return Illuminant::kA;
  return Status::Error("illuminant '" + text + "': expected D65, D50 or A");
}

const CmfTable& StandardObserverTable(Observer observer) {
  static const CmfTable* const cie1931 =
      new CmfTable(ParseCmf(embedded::kCie1931Cmf1nm, "data/cie/cie1931_2deg_1nm_360_830.csv"));
  static const CmfTable* const cie1964 =
      new CmfTable(ParseCmf(embedded::kCie1964Cmf1nm, "data/cie/cie1964_10deg_1nm_360_830.csv"));
  return observer == Observer::k2Deg ? *cie1931 : *cie1964;
}

const PiecewiseLinearSpectrum& IlluminantTable(Illuminant illuminant) {
  const Illuminants& t = IlluminantTables();
  switch (illuminant) {
    case Illuminant::kD65:
      return t.d65;
    case Illuminant::kD50:
      return t.d50;
    case Illuminant::kA:
      return t.a;
  }
  NACRE_CHECK(false) << "unknown Illuminant " << static_cast<int>(illuminant);
  return t.d65;
}

double IlluminantSpd(Illuminant illuminant, double lambda_nm) {
  if (illuminant == Illuminant::kA) {
    // CIE 15:2004 eq. (2.1).
    constexpr double c2_nm_K = 1.435e7;
    constexpr double T_K = 2848;
    return 100 * std::pow(560 / lambda_nm, 5) * std::expm1(c2_nm_K / (T_K * 560)) /
           std::expm1(c2_nm_K / (T_K * lambda_nm));
  }
  return IlluminantTable(illuminant)(lambda_nm);
}

}  // namespace nacre
