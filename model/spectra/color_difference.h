// Colour differences between two CIELAB colours: ΔE*ab (CIE 1976), ΔE*94 (CIE 116-1995) and ΔE00
// (CIEDE2000, CIE 142-2001 / CIE 15:2004 §8.3, implemented as in Sharma, Wu & Dalal 2005).
// The formulas and the hue-branch rule are written out in docs/colour.md.
#pragma once

#include <string>

#include "base/status.h"
#include "model/spectra/color_space.h"

namespace nacre {

enum class DeltaEFormula { kCie76, kCie94, kCie2000 };
// "cie76" / "cie94" / "cie2000".
std::string ToString(DeltaEFormula formula);
// Case-insensitive; also accepts "de76", "de94", "de2000", "ciede2000".
StatusOr<DeltaEFormula> DeltaEFormulaFromString(const std::string& text);

// ΔE*ab = Euclidean distance in CIELAB (CIE 15:2004 eq. 8.11).
double DeltaE76(const Lab& lab1, const Lab& lab2);

// CIE 1994 parameters: parametric factors kL, kC, kH and the weighting constants K1, K2 of
// S_C = 1 + K1 C*, S_H = 1 + K2 C*. GraphicArts() (kL = 1, K1 = 0.045, K2 = 0.015) is the default;
// Textiles() has kL = 2, K1 = 0.048, K2 = 0.014 (the constants as tabulated in the ΔE94 literature following
// CIE 116-1995).
struct DeltaE94Params {
  double kL = 1, kC = 1, kH = 1;
  double K1 = 0.045, K2 = 0.015;
  static DeltaE94Params GraphicArts() { return {}; }
  static DeltaE94Params Textiles() { return {2, 1, 1, 0.048, 0.014}; }
  // "graphic-arts" / "textiles".
  static StatusOr<DeltaE94Params> FromName(const std::string& name);
  // OK when all factors are finite and > 0 and K1, K2 finite and >= 0; else names the field.
  Status Validate() const;
};
// ΔE*94. Not symmetric: lab1 is the reference (standard) whose chroma C*1 sets S_C and S_H, as CIE 116
// prescribes.
double DeltaE94(const Lab& reference, const Lab& sample, const DeltaE94Params& params = {});

// CIEDE2000 parametric factors; the reference conditions are kL = kC = kH = 1.
struct DeltaE2000Params {
  double kL = 1, kC = 1, kH = 1;
  Status Validate() const;
};
// ΔE00, symmetric in its arguments (including on the |h1' − h2'| = 180° branch: see docs/colour.md).
double DeltaE2000(const Lab& lab1, const Lab& lab2, const DeltaE2000Params& params = {});

// Intermediate terms of ΔE00, exposed for testing against Sharma et al.'s Table 1 and for diagnostics.
struct DeltaE2000Terms {
  double a1p, a2p;          // a'
  double C1p, C2p;          // C'
  double h1p_deg, h2p_deg;  // h' in [0, 360)
  double dhp_deg;           // Δh' in [−180, 180]
  double h_bar_p_deg;       // mean hue h̄'
  double G, T, SL, SC, SH, RT;
  double dLp, dCp, dHp;  // ΔL', ΔC', ΔH'
  double dE;
};
DeltaE2000Terms DeltaE2000Detail(const Lab& lab1, const Lab& lab2, const DeltaE2000Params& params = {});

}  // namespace nacre
