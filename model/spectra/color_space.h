// Colour spaces derived from CIE XYZ: CIELAB and its polar form LCh (CIE 15:2004 §8.2.1), Bradford
// chromatic adaptation, and sRGB (IEC 61966-2-1:1999) for display. XYZ is on the object-colour scale
// (Y = 100 for the perfect diffuser) throughout; the white point passed in is the illuminant's XYZn for
// the observer used (Colorimetry::white() or WhitePoint()).
#pragma once

#include <array>

#include "model/spectra/colorimetry.h"

namespace nacre {

struct Lab {
  double L = 0, a = 0, b = 0;
};
// Lightness, chroma C*ab and hue angle h_ab in degrees, in [0, 360).
struct LCh {
  double L = 0, C = 0, h_deg = 0;
};
// Red, green, blue; linear or encoded as the function that makes it says. 1 is the display's white.
struct Rgb {
  double r = 0, g = 0, b = 0;
};

// CIE 15:2004 eqs. (8.1)–(8.3), with the linear segment f(t) = (841/108) t + 4/29 for t ≤ (6/29)³ (the
// exact rational constants, not the rounded 0.008856 / 7.787). Requires white.X, Y, Z > 0.
Lab XyzToLab(const Xyz& xyz, const Xyz& white);
// The exact inverse of XyzToLab.
Xyz LabToXyz(const Lab& lab, const Xyz& white);
// C = √(a² + b²), h = atan2(b, a) in degrees, in [0, 360); h = 0 when a = b = 0.
LCh LabToLch(const Lab& lab);
Lab LchToLab(const LCh& lch);

// Bradford chromatic adaptation: von Kries scaling in the cone-like space of the Bradford matrix M_BFD
// (Lam 1985, linearised form as in ICC.1:2010 Annex E). Maps a colour seen under `from_white` to its
// corresponding colour under `to_white`; both whites on the same scale as xyz.
Xyz BradfordAdapt(const Xyz& xyz, const Xyz& from_white, const Xyz& to_white);

// The sRGB white (IEC 61966-2-1: D65 at x = 0.3127, y = 0.3290), Y = 100.
Xyz SrgbWhite();

// Linear sRGB of an object colour: XYZ (Y = 100 white scale) is first Bradford-adapted from `white` to the
// sRGB white (so the perfect diffuser is always r = g = b = 1, whatever the illuminant and observer), then
// multiplied by the XYZ → RGB matrix derived in double precision from the IEC 61966-2-1 primaries
// (x, y) = R (0.64, 0.33), G (0.30, 0.60), B (0.15, 0.06) and its white (the standard's printed 4-decimal
// matrices are rounded versions that map the white to 1 only within ±2e-4). Not clipped: components outside
// [0, 1] mean out of the sRGB gamut. sRGB is defined for the 2° observer; colours computed for the 10°
// observer go through the same path (an approximation fit for display, not for colour management).
Rgb XyzToLinearSrgb(const Xyz& xyz, const Xyz& white);
// Inverse of XyzToLinearSrgb (back to the scale and adaptation of `white`).
Xyz LinearSrgbToXyz(const Rgb& rgb, const Xyz& white);

// The sRGB transfer function (IEC 61966-2-1 §5.2): 12.92 v for v ≤ 0.0031308, else 1.055 v^(1/2.4) − 0.055.
// Odd-symmetric for v < 0 so that out-of-gamut values stay visible rather than being clipped.
double SrgbEncode(double linear);
double SrgbDecode(double encoded);
// Encoded sRGB, each linear component clipped to [0, 1] first (what a display can show).
Rgb XyzToSrgb(const Xyz& xyz, const Xyz& white);
// True when every component of a linear sRGB colour lies in [0, 1] (within `tolerance`).
bool InSrgbGamut(const Rgb& linear, double tolerance = 1e-9);

}  // namespace nacre
