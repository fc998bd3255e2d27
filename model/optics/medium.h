// A medium of a thin-film stack or a paint layer: a constant (possibly complex) refractive index or a
// material of the library, and the parser for the text forms the command line and compositions use:
//   "1.5"          a lossless medium of index 1.5
//   "0.96+6.69i"   N = n + i k with k >= 0 (absorbing; docs/optics.md for the sign convention)
//   "TiO2_rutile"  a material name (materials.h), whose index depends on the wavelength
#pragma once

#include <complex>
#include <string>
#include <string_view>

#include "base/status.h"
#include "model/optics/materials.h"

namespace nacre {

class Medium {
 public:
  Medium() = default;  // vacuum / air, n = 1
  // Ownership: materials are owned by the library (FindMaterial); a Medium only points to one.
  static Medium Constant(ComplexIndex n) { return Medium(n, nullptr); }
  static Medium OfMaterial(const Material* material);

  ComplexIndex Index(double lambda_nm) const { return material_ ? material_->Index(lambda_nm) : n_; }
  // nullptr for a constant index.
  const Material* material() const { return material_; }
  // True for a constant index with k = 0 or a dielectric material with k = 0 at lambda_nm.
  bool IsLossless(double lambda_nm) const { return Index(lambda_nm).imag() == 0; }
  bool IsExtrapolated(double lambda_nm) const {
    return material_ != nullptr && material_->IsExtrapolated(lambda_nm);
  }
  // The text form ParseMedium reads back: shortest round-trip numbers or the material name.
  std::string ToString() const;

 private:
  Medium(ComplexIndex n, const Material* material) : n_(n), material_(material) {}
  ComplexIndex n_{1.0, 0.0};
  const Material* material_ = nullptr;
};

// "n" or "n+ki" / "n-ki" (the latter rejected: k must be >= 0), with n, k finite decimal numbers, n >= 0
// and N != 0. Surrounding spaces are ignored. Errors quote the text and say what was expected.
StatusOr<ComplexIndex> ParseComplexIndex(std::string_view text);
// A number, a complex index or a material name (case-sensitive, as MaterialNames() lists them).
StatusOr<Medium> ParseMedium(std::string_view text);

// Shortest text that reads back to the same index: "1.5", "0.96+6.69i".
std::string FormatComplexIndex(ComplexIndex n);

}  // namespace nacre
