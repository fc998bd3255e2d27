#include "model/spectra/color_difference.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <sstream>

namespace nacre {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180;
constexpr double kRadToDeg = 180 / std::numbers::pi;

// Hue differences this close to ±180° are taken to be exactly on the branch |h2' − h1'| = 180°
// (docs/colour.md): atan2 rounds the two hue angles independently, so a pair that lies on the branch
// exactly (Sharma et al.'s pair 14) would otherwise fall on either side at random.
constexpr double kBranchToleranceDeg = 1e-9;

double HueDeg(double a, double b) {
  if (a == 0 && b == 0) return 0;
  double h = std::atan2(b, a) * kRadToDeg;
  if (h < 0) h += 360;
  if (h >= 360) h -= 360;
  return h;
}

double Pow7(double x) {
  const double x2 = x * x;
  return x2 * x2 * x2 * x;
}

Status CheckFactor(const char* name, double v) {
  if (std::isfinite(v) && v > 0) return Status::Ok();
  std::ostringstream os;
  os << name << " = " << v << ": expected a finite number > 0";
  return Status::Error(os.str());
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::string ToString(DeltaEFormula formula) {
  switch (formula) {
    case DeltaEFormula::kCie76:
      return "cie76";
    case DeltaEFormula::kCie94:
      return "cie94";
    case DeltaEFormula::kCie2000:
      return "cie2000";
  }
  NACRE_CHECK(false) << "unknown DeltaEFormula " << static_cast<int>(formula);
  return "";
}

StatusOr<DeltaEFormula> DeltaEFormulaFromString(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "cie76" || t == "de76") return DeltaEFormula::kCie76;
  if (t == "cie94" || t == "de94") return DeltaEFormula::kCie94;
  if (t == "cie2000" || t == "de2000" || t == "ciede2000") return DeltaEFormula::kCie2000;
  return Status::Error("formula '" + text + "': expected cie76, cie94 or cie2000");
}

double DeltaE76(const Lab& lab1, const Lab& lab2) {
  const double dL = lab1.L - lab2.L, da = lab1.a - lab2.a, db = lab1.b - lab2.b;
  return std::sqrt(dL * dL + da * da + db * db);
}

StatusOr<DeltaE94Params> DeltaE94Params::FromName(const std::string& name) {
  const std::string t = Lower(name);
  if (t == "graphic-arts" || t == "graphic_arts") return GraphicArts();
  if (t == "textiles") return Textiles();
  return Status::Error("CIE94 constants '" + name + "': expected graphic-arts or textiles");
}

Status DeltaE94Params::Validate() const {
  NACRE_RETURN_IF_ERROR(CheckFactor("kL", kL));
  NACRE_RETURN_IF_ERROR(CheckFactor("kC", kC));
  NACRE_RETURN_IF_ERROR(CheckFactor("kH", kH));
  for (auto [name, v] : {std::pair{"K1", K1}, std::pair{"K2", K2}}) {
    if (!std::isfinite(v) || v < 0) {
      std::ostringstream os;
      os << name << " = " << v << ": expected a finite number >= 0";
      return Status::Error(os.str());
    }
  }
  return Status::Ok();
}

double DeltaE94(const Lab& reference, const Lab& sample, const DeltaE94Params& p) {
  const double C1 = std::hypot(reference.a, reference.b);
  const double C2 = std::hypot(sample.a, sample.b);
  const double dL = reference.L - sample.L;
  const double dC = C1 - C2;
  const double da = reference.a - sample.a, db = reference.b - sample.b;
  // ΔH*² = Δa² + Δb² − ΔC², ≥ 0 in exact arithmetic; rounding can make it −ε.
  const double dH2 = std::max(0.0, da * da + db * db - dC * dC);
  const double SL = 1, SC = 1 + p.K1 * C1, SH = 1 + p.K2 * C1;
  const double tL = dL / (p.kL * SL), tC = dC / (p.kC * SC);
  return std::sqrt(tL * tL + tC * tC + dH2 / ((p.kH * SH) * (p.kH * SH)));
}

Status DeltaE2000Params::Validate() const {
  NACRE_RETURN_IF_ERROR(CheckFactor("kL", kL));
  NACRE_RETURN_IF_ERROR(CheckFactor("kC", kC));
  return CheckFactor("kH", kH);
}

DeltaE2000Terms DeltaE2000Detail(const Lab& lab1, const Lab& lab2, const DeltaE2000Params& k) {
  // Sharma, Wu & Dalal (2005), eqs. (2)–(22).
  DeltaE2000Terms t{};
  const double C1 = std::hypot(lab1.a, lab1.b);
  const double C2 = std::hypot(lab2.a, lab2.b);
  const double C_bar7 = Pow7((C1 + C2) / 2);
  t.G = 0.5 * (1 - std::sqrt(C_bar7 / (C_bar7 + Pow7(25.0))));
  t.a1p = (1 + t.G) * lab1.a;
  t.a2p = (1 + t.G) * lab2.a;
  t.C1p = std::hypot(t.a1p, lab1.b);
  t.C2p = std::hypot(t.a2p, lab2.b);
  t.h1p_deg = HueDeg(t.a1p, lab1.b);
  t.h2p_deg = HueDeg(t.a2p, lab2.b);

  t.dLp = lab2.L - lab1.L;
  t.dCp = t.C2p - t.C1p;
  const bool achromatic = t.C1p * t.C2p == 0;
  double dh = t.h2p_deg - t.h1p_deg;  // exactly antisymmetric under swapping the colours
  if (std::abs(std::abs(dh) - 180) <= kBranchToleranceDeg) dh = std::copysign(180.0, dh);
  const double h_sum = t.h1p_deg + t.h2p_deg;
  if (achromatic) {
    dh = 0;
    t.h_bar_p_deg = h_sum;
  } else if (std::abs(dh) <= 180) {  // Sharma's rule: the closed branch, |Δh| = 180° included
    t.h_bar_p_deg = h_sum / 2;
  } else {
    t.h_bar_p_deg = h_sum < 360 ? (h_sum + 360) / 2 : (h_sum - 360) / 2;
    dh += dh > 180 ? -360 : 360;
  }
  t.dhp_deg = dh;
  t.dHp = 2 * std::sqrt(t.C1p * t.C2p) * std::sin(dh * kDegToRad / 2);

  const double L_bar = (lab1.L + lab2.L) / 2;
  const double C_bar_p = (t.C1p + t.C2p) / 2;
  const double h = t.h_bar_p_deg * kDegToRad;
  t.T = 1 - 0.17 * std::cos(h - 30 * kDegToRad) + 0.24 * std::cos(2 * h) +
        0.32 * std::cos(3 * h + 6 * kDegToRad) - 0.20 * std::cos(4 * h - 63 * kDegToRad);
  const double d_theta_deg = 30 * std::exp(-std::pow((t.h_bar_p_deg - 275) / 25, 2));
  const double C_bar_p7 = Pow7(C_bar_p);
  const double RC = 2 * std::sqrt(C_bar_p7 / (C_bar_p7 + Pow7(25.0)));
  const double L50 = (L_bar - 50) * (L_bar - 50);
  t.SL = 1 + 0.015 * L50 / std::sqrt(20 + L50);
  t.SC = 1 + 0.045 * C_bar_p;
  t.SH = 1 + 0.015 * C_bar_p * t.T;
  t.RT = -std::sin(2 * d_theta_deg * kDegToRad) * RC;

  const double tL = t.dLp / (k.kL * t.SL);
  const double tC = t.dCp / (k.kC * t.SC);
  const double tH = t.dHp / (k.kH * t.SH);
  // The sum is ≥ 0 in exact arithmetic (|RT| < 2); clamp the rounding of a near-zero difference.
  t.dE = std::sqrt(std::max(0.0, tL * tL + tC * tC + tH * tH + t.RT * tC * tH));
  return t;
}

double DeltaE2000(const Lab& lab1, const Lab& lab2, const DeltaE2000Params& params) {
  return DeltaE2000Detail(lab1, lab2, params).dE;
}

}  // namespace nacre
