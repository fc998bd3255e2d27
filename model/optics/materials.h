// The spectral materials library: complex refractive index n + i k (k >= 0 absorbs) of every material a
// composition may name, with its density for formulations and the source of its data.
// Implemented in materials.cpp from the tables in data/optical_constants (embedded in the binary).
#pragma once

#include <complex>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"

namespace nacre {

using ComplexIndex = std::complex<double>;

enum class MaterialKind { kDielectric, kConductor };

class Material {
 public:
  virtual ~Material() = default;
  virtual const std::string& name() const = 0;
  virtual MaterialKind kind() const = 0;
  virtual double density_kg_m3() const = 0;
  // Complex index at the wavelength; outside the data's range, the value is extrapolated as the
  // material's source() says (held constant for tables, the formula for dispersion formulas).
  virtual ComplexIndex Index(double lambda_nm) const = 0;
  // Where the data comes from, and its valid range.
  virtual const std::string& source() const = 0;
  // True when lambda_nm lies outside the range the data or formula was fitted on.
  virtual bool IsExtrapolated(double lambda_nm) const = 0;
  // The wavelength range of the data or formula, in nm (IsExtrapolated is true outside it).
  virtual double valid_min_nm() const { return 0; }
  virtual double valid_max_nm() const { return 1e300; }
};

const char* ToString(MaterialKind kind);

// nullptr for an unknown name. Names: "TiO2_rutile", "TiO2_anatase", "mica", "SiO2", "Al2O3", "Fe2O3",
// "Al", "Ag", "Cu", "binder".
// "TiO2_rutile" is the ordinary ray of rutile (the one light near a flake's normal sees, see docs/optics.md);
// "TiO2_rutile_e" is the extraordinary ray, for bounding the effect of birefringence.
// The library lives for the whole program; the pointers stay valid.
const Material* FindMaterial(std::string_view name);
std::vector<std::string> MaterialNames();
// FindMaterial as a StatusOr: the error names the unknown material and lists the known ones.
StatusOr<const Material*> LookupMaterial(std::string_view name);

}  // namespace nacre
