#include "model/optics/materials.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "base/check.h"
#include "base/csv.h"
#include "model/spectra/spectrum.h"

namespace nacre {
namespace embedded {
// Compiled in from data/optical_constants by nacre_embed_text (model/optics/CMakeLists.txt).
extern const char* const optics_al_mcpeak2015;
extern const char* const optics_ag_mcpeak2015;
extern const char* const optics_cu_mcpeak2015;
extern const char* const optics_fe2o3_querry1985_o;
}  // namespace embedded

namespace {

// ---- Dispersion formulas, lambda in um (data/optical_constants/FORMULAS.md) -----------------------------

// J. R. Devore, "Refractive indices of rutile and sphalerite", JOSA 41, 416 (1951); 0.43-1.53 um.
double RutileOrdinary(double l_um) { return std::sqrt(5.913 + 0.2441 / (l_um * l_um - 0.0803)); }
double RutileExtraordinary(double l_um) { return std::sqrt(7.197 + 0.3322 / (l_um * l_um - 0.0843)); }

// Bodurov et al. 2016 (refractiveindex.info TiO2/nk/Bodurov.yml): anatase nanoparticle film; 0.405-0.635 um.
double Anatase(double l_um) {
  const double l2 = l_um * l_um;
  return std::sqrt(1 + 4.6796 * l2 / (l2 - 0.2002148 * 0.2002148));
}

// Sellmeier form n^2 = 1 + sum_j B_j l^2 / (l^2 - C_j^2).
double Sellmeier3(double l_um, const double (&b)[3], const double (&c)[3]) {
  const double l2 = l_um * l_um;
  double n2 = 1;
  for (int j = 0; j < 3; ++j) n2 += b[j] * l2 / (l2 - c[j] * c[j]);
  return std::sqrt(n2);
}

// I. H. Malitson, "Interspecimen comparison of the refractive index of fused silica", JOSA 55, 1205 (1965);
// 0.21-6.7 um.
double FusedSilica(double l_um) {
  return Sellmeier3(l_um, {0.6961663, 0.4079426, 0.8974794}, {0.0684043, 0.1162414, 9.896161});
}

// I. H. Malitson and M. J. Dodge, "Refractive index and birefringence of synthetic sapphire", JOSA 62,
// 1405 (1972), ordinary ray; 0.2-5.0 um.
double SapphireOrdinary(double l_um) {
  return Sellmeier3(l_um, {1.4313493, 0.65054713, 5.3414021}, {0.0726631, 0.1193242, 18.028251});
}

// ---- Material implementations ---------------------------------------------------------------------------

class BaseMaterial : public Material {
 public:
  BaseMaterial(std::string name, MaterialKind kind, double density_kg_m3, double min_nm, double max_nm,
               std::string source)
      : name_(std::move(name)),
        kind_(kind),
        density_kg_m3_(density_kg_m3),
        min_nm_(min_nm),
        max_nm_(max_nm),
        source_(std::move(source)) {}
  const std::string& name() const override { return name_; }
  MaterialKind kind() const override { return kind_; }
  double density_kg_m3() const override { return density_kg_m3_; }
  const std::string& source() const override { return source_; }
  bool IsExtrapolated(double lambda_nm) const override {
    return !(lambda_nm >= min_nm_ && lambda_nm <= max_nm_);
  }
  double valid_min_nm() const override { return min_nm_; }
  double valid_max_nm() const override { return max_nm_; }

 private:
  std::string name_;
  MaterialKind kind_;
  double density_kg_m3_;
  double min_nm_, max_nm_;
  std::string source_;
};

// A lossless dielectric given by a dispersion formula n(lambda_um), evaluated also outside its range
// (extrapolation, flagged by IsExtrapolated).
class FormulaMaterial final : public BaseMaterial {
 public:
  using Formula = double (*)(double l_um);
  FormulaMaterial(std::string name, double density_kg_m3, double min_nm, double max_nm, Formula formula,
                  std::string source)
      : BaseMaterial(std::move(name), MaterialKind::kDielectric, density_kg_m3, min_nm, max_nm,
                     std::move(source)),
        formula_(formula) {}
  ComplexIndex Index(double lambda_nm) const override { return {formula_(lambda_nm * 1e-3), 0.0}; }

 private:
  Formula formula_;
};

// A constant index (a modelling value, not dispersion data).
class ConstantMaterial final : public BaseMaterial {
 public:
  ConstantMaterial(std::string name, double density_kg_m3, double min_nm, double max_nm, ComplexIndex n,
                   std::string source)
      : BaseMaterial(std::move(name), MaterialKind::kDielectric, density_kg_m3, min_nm, max_nm,
                     std::move(source)),
        n_(n) {}
  ComplexIndex Index(double) const override { return n_; }

 private:
  ComplexIndex n_;
};

// Tabulated n, k: linear between rows, held constant beyond the first and last rows.
class TableMaterial final : public BaseMaterial {
 public:
  TableMaterial(std::string name, MaterialKind kind, double density_kg_m3, PiecewiseLinearSpectrum n,
                PiecewiseLinearSpectrum k, std::string source)
      : BaseMaterial(std::move(name), kind, density_kg_m3, n.nm().front(), n.nm().back(), std::move(source)),
        n_(std::move(n)),
        k_(std::move(k)) {}
  ComplexIndex Index(double lambda_nm) const override { return {n_(lambda_nm), k_(lambda_nm)}; }

 private:
  PiecewiseLinearSpectrum n_, k_;
};

// Parses an embedded nm,n,k table. The text is compiled into the binary, so a failure is a bug.
std::unique_ptr<Material> LoadTable(std::string name, MaterialKind kind, double density_kg_m3,
                                    const char* text, const std::string& file, const std::string& citation) {
  StatusOr<CsvTable> table = ParseCsv(text, file, {"nm", "n", "k"});
  NACRE_CHECK(table.ok()) << table.status().message();
  std::vector<double> nm, n, k;
  const int c_nm = table->Column("nm"), c_n = table->Column("n"), c_k = table->Column("k");
  for (const auto& row : table->rows) {
    nm.push_back(row[static_cast<size_t>(c_nm)]);
    n.push_back(row[static_cast<size_t>(c_n)]);
    k.push_back(row[static_cast<size_t>(c_k)]);
    NACRE_CHECK(n.back() >= 0 && k.back() >= 0) << file << " at " << nm.back() << " nm";
  }
  StatusOr<PiecewiseLinearSpectrum> sn = PiecewiseLinearSpectrum::Create(nm, n);
  StatusOr<PiecewiseLinearSpectrum> sk = PiecewiseLinearSpectrum::Create(nm, k);
  NACRE_CHECK(sn.ok() && sk.ok()) << file;
  std::ostringstream source;
  source << citation << "; table data/optical_constants/" << file << " (" << nm.front() << "-" << nm.back()
         << " nm, linear interpolation, held constant beyond)";
  return std::make_unique<TableMaterial>(std::move(name), kind, density_kg_m3, std::move(sn).value(),
                                         std::move(sk).value(), source.str());
}

// Densities. Minerals: J. W. Anthony, R. A. Bideaux, K. W. Bladh, M. C. Nichols, Handbook of Mineralogy
// (Mineral Data Publishing / Mineralogical Society of America), D(meas.) and D(calc.) in g/cm^3 (= 1000
// kg/m^3). Metals: room-temperature densities of the pure elements (CRC Handbook of Chemistry and Physics,
// "Physical constants of inorganic compounds" / "Density of elements"). Fused silica: Corning HPFS 7980
// datasheet (2.201 g/cm^3). Binder: a typical value for cured acrylic / polyurethane clearcoat resins
// (1.0-1.2 g/cm^3), a stated modelling value.
struct Library {
  std::vector<std::unique_ptr<Material>> materials;
};

const Library& GetLibrary() {
  static const Library* library = [] {
    auto* lib = new Library;
    auto add = [&](std::unique_ptr<Material> m) { lib->materials.push_back(std::move(m)); };
    add(std::make_unique<FormulaMaterial>(
        "TiO2_rutile", 4230, 430, 1530, &RutileOrdinary,
        "TiO2 rutile, ordinary ray: n^2 = 5.913 + 0.2441/(l^2 - 0.0803), l in um; J. R. Devore, JOSA 41, 416 "
        "(1951), valid 430-1530 nm (extrapolated below 430 nm); density 4230 kg/m^3, Handbook of Mineralogy "
        "(rutile, D(meas.) 4.23)"));
    add(std::make_unique<FormulaMaterial>(
        "TiO2_rutile_e", 4230, 430, 1530, &RutileExtraordinary,
        "TiO2 rutile, extraordinary ray: n^2 = 7.197 + 0.3322/(l^2 - 0.0843), l in um; J. R. Devore, JOSA "
        "41, "
        "416 (1951), valid 430-1530 nm (extrapolated below 430 nm); density 4230 kg/m^3, Handbook of "
        "Mineralogy (rutile, D(meas.) 4.23)"));
    add(std::make_unique<FormulaMaterial>(
        "TiO2_anatase", 3890, 405, 635, &Anatase,
        "TiO2 anatase (nanoparticle film): n^2 = 1 + 4.6796 l^2/(l^2 - 0.2002148^2), l in um; Bodurov et al. "
        "2016 (refractiveindex.info TiO2/nk/Bodurov.yml), valid 405-635 nm (extrapolated outside); "
        "density 3890 kg/m^3, Handbook of Mineralogy (anatase, D(calc.) 3.89)"));
    add(std::make_unique<ConstantMaterial>(
        "mica", 2830, 380, 780, ComplexIndex(1.58, 0),
        "muscovite mica: n = 1.58 constant, the in-plane indices n_beta = 1.582-1.615, n_gamma = "
        "1.587-1.618 seen near the flake normal, weak dispersion (Handbook of Mineralogy, muscovite); a "
        "visible-range modelling value (380-780 nm); density 2830 kg/m^3 (Handbook of Mineralogy, muscovite, "
        "D(meas.) 2.77-2.88, D(calc.) 2.83)"));
    add(std::make_unique<FormulaMaterial>(
        "SiO2", 2200, 210, 6700, &FusedSilica,
        "SiO2 fused silica: Sellmeier, I. H. Malitson, JOSA 55, 1205 (1965), valid 210-6700 nm; density "
        "2200 kg/m^3 (Corning HPFS 7980 datasheet, 2.201 g/cm^3)"));
    add(std::make_unique<FormulaMaterial>(
        "Al2O3", 3980, 200, 5000, &SapphireOrdinary,
        "Al2O3 sapphire, ordinary ray: Sellmeier, I. H. Malitson and M. J. Dodge, JOSA 62, 1405 (1972), "
        "valid 200-5000 nm; density 3980 kg/m^3 (synthetic sapphire; Handbook of Mineralogy, corundum, "
        "3.95-4.10)"));
    add(LoadTable("Fe2O3", MaterialKind::kDielectric, 5260, embedded::optics_fe2o3_querry1985_o,
                  "Fe2O3_hematite_Querry1985_o.csv",
                  "alpha-Fe2O3 hematite, ordinary ray: M. R. Querry, Optical constants, Contractor Report "
                  "CRDC-CR-85034 (1985), via refractiveindex.info (CC0); density 5260 kg/m^3 (Handbook of "
                  "Mineralogy, hematite, D(meas.) 5.26)"));
    add(LoadTable("Al", MaterialKind::kConductor, 2700, embedded::optics_al_mcpeak2015, "Al_McPeak2015.csv",
                  "evaporated Al: K. M. McPeak et al., ACS Photonics 2, 326 (2015), via refractiveindex.info "
                  "(CC0); density 2700 kg/m^3 (CRC Handbook)"));
    add(LoadTable("Ag", MaterialKind::kConductor, 10490, embedded::optics_ag_mcpeak2015, "Ag_McPeak2015.csv",
                  "evaporated Ag: K. M. McPeak et al., ACS Photonics 2, 326 (2015), via refractiveindex.info "
                  "(CC0); density 10490 kg/m^3 (CRC Handbook)"));
    add(LoadTable("Cu", MaterialKind::kConductor, 8960, embedded::optics_cu_mcpeak2015, "Cu_McPeak2015.csv",
                  "evaporated Cu: K. M. McPeak et al., ACS Photonics 2, 326 (2015), via refractiveindex.info "
                  "(CC0); density 8960 kg/m^3 (CRC Handbook)"));
    add(std::make_unique<ConstantMaterial>(
        "binder", 1100, 380, 780, ComplexIndex(1.5, 0),
        "generic paint binder (acrylic / polyurethane clearcoat resin): n = 1.5 constant, a modelling value "
        "for the visible (380-780 nm); density 1100 kg/m^3, a typical value for cured resins (1000-1200)"));
    return lib;
  }();
  return *library;
}

}  // namespace

const char* ToString(MaterialKind kind) {
  return kind == MaterialKind::kConductor ? "conductor" : "dielectric";
}

const Material* FindMaterial(std::string_view name) {
  for (const auto& m : GetLibrary().materials) {
    if (m->name() == name) return m.get();
  }
  return nullptr;
}

std::vector<std::string> MaterialNames() {
  std::vector<std::string> names;
  for (const auto& m : GetLibrary().materials) names.push_back(m->name());
  return names;
}

StatusOr<const Material*> LookupMaterial(std::string_view name) {
  if (const Material* m = FindMaterial(name)) return m;
  std::string known;
  for (const std::string& n : MaterialNames()) known += (known.empty() ? "" : ", ") + n;
  return Status::Error("unknown material '" + std::string(name) + "': expected one of " + known);
}

}  // namespace nacre
