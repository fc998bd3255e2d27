#include "model/paint/spectrum_library.h"

namespace nacre {
namespace {

LibrarySpectrum Entry(std::string name, std::string description, std::vector<double> nm,
                      std::vector<double> values) {
  auto s = PiecewiseLinearSpectrum::Create(std::move(nm), std::move(values));
  NACRE_CHECK(s.ok()) << name << ": " << s.status().message();
  return {std::move(name), std::move(description), std::move(s).value()};
}

std::vector<LibrarySpectrum> Build() {
  const std::vector<double> nm = {380, 430, 480, 530, 580, 630, 680, 730, 780};
  const std::string synthetic = "Nacre's own synthetic example data (illustrative shape, not measured)";
  std::vector<LibrarySpectrum> lib;
  lib.push_back(Entry("white", "1 at every wavelength (exact)", {550}, {1.0}));
  lib.push_back(Entry("black", "0 at every wavelength (exact)", {550}, {0.0}));
  // A phthalocyanine-blue-like absorber: transmits 430-500 nm, absorbs strongly 580-720 nm.
  lib.push_back(Entry("example_blue_absorption",
                      "absorption per um at pvc = 1 of a phthalocyanine-like blue; " + synthetic, nm,
                      {20, 6, 4, 12, 38, 62, 70, 52, 30}));
  // A quinacridone/perylene-red-like absorber: absorbs below 590 nm.
  lib.push_back(Entry("example_red_absorption",
                      "absorption per um at pvc = 1 of an organic red; " + synthetic, nm,
                      {55, 60, 62, 58, 35, 4, 1.5, 1, 1}));
  // A yellow absorber: absorbs below 500 nm.
  lib.push_back(Entry("example_yellow_absorption",
                      "absorption per um at pvc = 1 of an organic yellow; " + synthetic, nm,
                      {50, 48, 25, 3, 1, 0.8, 0.6, 0.5, 0.5}));
  // Carbon black: grey absorber, slowly falling with wavelength.
  lib.push_back(Entry("example_carbon_black_absorption",
                      "absorption per um at pvc = 1 of a carbon black; " + synthetic, nm,
                      {190, 180, 172, 165, 158, 152, 147, 142, 138}));
  // Rutile white: strong scatterer, falling with wavelength.
  lib.push_back(Entry("example_tio2_scattering",
                      "scattering per um at pvc = 1 of a rutile TiO2 white pigment; " + synthetic, nm,
                      {110, 104, 96, 88, 80, 73, 67, 62, 58}));
  // Kubelka-Munk coefficients of a blue, used by the two-layer pearl example (data/paints).
  lib.push_back(Entry("example_blue_K", "Kubelka-Munk K per um at pvc = 1 of a blue pigment; " + synthetic,
                      nm, {30, 8, 5, 16, 52, 84, 96, 72, 40}));
  lib.push_back(Entry("example_blue_S", "Kubelka-Munk S per um at pvc = 1 of a blue pigment; " + synthetic,
                      nm, {9, 8.5, 8, 7.4, 6.9, 6.4, 6.0, 5.6, 5.3}));
  return lib;
}

}  // namespace

const std::vector<LibrarySpectrum>& LibrarySpectra() {
  static const std::vector<LibrarySpectrum> lib = Build();
  return lib;
}

const LibrarySpectrum* FindLibrarySpectrum(std::string_view name) {
  for (const auto& e : LibrarySpectra()) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

}  // namespace nacre
