// The CIE's standard colorimetric data: the 1931 2° and 1964 10° standard observers (colour-matching
// functions x̄ ȳ z̄, 1 nm, 360–830 nm) and the standard illuminants D65, D50 and A (relative spectral power,
// 100 at 560 nm). The tables (data/cie/*.csv, with their source lines) are compiled into the library, so
// nothing is read from disk at run time; they are parsed once, on first use, thread-safely.
//
// Most code wants colorimetry.h (reflectance → XYZ) rather than these tables.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "model/spectra/spectrum.h"

namespace nacre {

enum class Observer { k2Deg, k10Deg };  // CIE 1931 2°, CIE 1964 10°
enum class Illuminant { kD65, kD50, kA };

// "2" / "10".
std::string ToString(Observer observer);
// Accepts "2", "10" (also "2deg", "10deg", "2°", "10°").
StatusOr<Observer> ObserverFromString(const std::string& text);
// "D65" / "D50" / "A".
std::string ToString(Illuminant illuminant);
// Case-insensitive "D65", "D50", "A".
StatusOr<Illuminant> IlluminantFromString(const std::string& text);

// Colour-matching functions at 1 nm from 360 to 830 nm (471 rows), as tabulated by the CIE.
struct CmfTable {
  std::vector<double> nm;
  std::vector<double> xbar, ybar, zbar;
};
const CmfTable& StandardObserverTable(Observer observer);

// The illuminant's relative spectral power as tabulated (5 nm, 300–780 nm), linear between nodes.
const PiecewiseLinearSpectrum& IlluminantTable(Illuminant illuminant);

// Relative spectral power of the illuminant at any wavelength, as CIE 15:2004 defines it: for A, the
// Planckian formula of CIE 15:2004 eq. (2.1) (c2 = 1.435e7 nm·K with T = 2848 K, i.e. 2856 K on the
// current c2 = 1.4388e7 nm·K; 100 at 560 nm); for the D
// illuminants, linear interpolation of the 5 nm table (CIE 15:2004 §3.1: the D tables themselves were
// built by linear interpolation; intermediate values are obtained the same way). Beyond the table's
// ends a D illuminant is held constant (callers integrate only inside 360–780 nm).
double IlluminantSpd(Illuminant illuminant, double lambda_nm);

}  // namespace nacre
