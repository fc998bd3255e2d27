// The light's spectra: what the numbers a ray map carries for the light mean.
//
// Light is held as K coefficients over K basis spectra B_k(lambda), relative to D65 of luminance 1 cd/m^2:
// the spectral radiance is D65RadiancePerCandela(lambda) x sum_k a_k B_k(lambda). An RGB environment has
// K = 3 and the fixed basis of RgbBasisSpectra (the coefficients are its linear Rec.709 RGB); a spectral
// environment (Spectral OpenEXR) carries a basis made from its own texels (render/environment.h). Being
// linear, the basis commutes with the sums of light samples, so that shading folds each ray-map entry into
// one 3 x K matrix (render/shade.h).
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

namespace nacre::render {

// At most this many basis spectra (the reshade's cost per light sample grows with K).
inline constexpr size_t kMaxLightChannels = 8;

// The spectral radiance (W m^-2 sr^-1 nm^-1) of D65 light of luminance 1 cd/m^2 at lambda: S_D65(lambda) /
// (683 lm/W x sum over 360-780 nm of S_D65 ybar (CIE 1931 2°) at 1 nm).
double D65RadiancePerCandela(double lambda_nm);

// The three basis spectra b_r, b_g, b_b at the wavelengths (layout b[c * nw + l]): the environment's linear
// RGB c becomes the spectrum S_D65(lambda) / K x sum_c c_c b_c(lambda), b_c fixed combinations of 1,
// cos(pi x) and cos(2 pi x) over x = (lambda - 380) / 400 nm, chosen so that the colour of the spectrum
// (CIE 1931 2° observer) reproduces c exactly: the linear method of Glassner (1989), "How to derive a
// spectrum from an RGB triplet", IEEE CG&A 9(4) 95-99. RGB (1, 1, 1) is then exactly D65 (sum_c b_c = 1).
std::vector<double> RgbBasisSpectra(const std::vector<double>& wavelengths_nm);

// (T W)_k(lambda) at the wavelengths: reflectance (relative spectrum) at the nodes -> linear sRGB, the
// perfect diffuser (1 everywhere) -> (1, 1, 1); W the CIE 1931 2° weights under D65 of
// model/spectra/colorimetry.h, T the XYZ -> linear sRGB map of model/spectra/color_space.h.
Eigen::MatrixXd RgbWeights(const std::vector<double>& wavelengths_nm);

// The luminance (cd/m^2) of a spectrum relative to D65 of 1 cd/m^2 at the wavelengths (the ybar weights of
// model/spectra/colorimetry.h, 2°, D65): 1 for the constant 1.
std::vector<double> LuminanceWeights(const std::vector<double>& wavelengths_nm);

// The basis spectra of a ray map's light.
struct LightBasis {
  // Empty: RGB light, K = 3, the basis of RgbBasisSpectra at whatever wavelengths shading uses.
  // Otherwise the K spectra at nm (increasing), spectra[k * nm.size() + l]; spectra[0] is 1 everywhere
  // (D65 white: the sun's light).
  std::vector<double> nm;
  std::vector<double> spectra;
  // The relative residual of the environment's texels in this basis (docs/render.md); 0 for RGB.
  double residual = 0;
  size_t channels() const { return spectra.empty() ? 3 : spectra.size() / nm.size(); }
  bool rgb() const { return spectra.empty(); }
  // The spectra at other wavelengths, linear between the nodes and constant beyond them (the project's
  // rule for tabulated spectra, docs/conventions.md); RGB: RgbBasisSpectra(wavelengths_nm).
  std::vector<double> At(const std::vector<double>& wavelengths_nm) const;
  bool operator==(const LightBasis&) const = default;
};

// The channel name of a wavelength in the Spectral OpenEXR layout (Fichet, Pacanowski & Wilkie 2021, JCGT
// 10(3)): "S0.550,000000nm", an emissive (Stokes 0) channel with a decimal comma.
std::string SpectralChannelName(double nm);
// The wavelength (nm) of an emissive channel name of that layout: "S0." then a positive decimal number with
// a comma (or a point) as separator, then "nm"; nothing for any other name.
std::optional<double> ParseSpectralChannelName(const std::string& name);

}  // namespace nacre::render
