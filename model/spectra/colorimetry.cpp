#include "model/spectra/colorimetry.h"

#include <cmath>

namespace nacre {
namespace {

// Unnormalised 1 nm products S(λ) x̄(λ), S(λ) ȳ(λ), S(λ) z̄(λ) over 360–780 nm.
struct Products {
  std::vector<double> nm;
  std::array<std::vector<double>, 3> sxyz;
  double sum_sy = 0;
};

Products MakeProducts(Illuminant illuminant, Observer observer) {
  const CmfTable& cmf = StandardObserverTable(observer);
  Products p;
  for (size_t j = 0; j < cmf.nm.size(); ++j) {
    const double lambda_nm = cmf.nm[j];
    if (lambda_nm < kColorimetryStartNm || lambda_nm > kColorimetryStopNm) continue;
    const double S = IlluminantSpd(illuminant, lambda_nm);
    p.nm.push_back(lambda_nm);
    p.sxyz[0].push_back(S * cmf.xbar[j]);
    p.sxyz[1].push_back(S * cmf.ybar[j]);
    p.sxyz[2].push_back(S * cmf.zbar[j]);
    p.sum_sy += S * cmf.ybar[j];
  }
  return p;
}

// Cached per (illuminant, observer); built once, thread-safely, on first use.
const Products& GetProducts(Illuminant illuminant, Observer observer) {
  static const std::array<Products, 6>* const all = [] {
    auto* a = new std::array<Products, 6>;
    for (int i = 0; i < 3; ++i)
      for (int o = 0; o < 2; ++o)
        (*a)[static_cast<size_t>(i * 2 + o)] =
            MakeProducts(static_cast<Illuminant>(i), static_cast<Observer>(o));
    return a;
  }();
  return (*all)[static_cast<size_t>(static_cast<int>(illuminant) * 2 + static_cast<int>(observer))];
}

}  // namespace

StatusOr<Colorimetry> Colorimetry::Create(const WavelengthGrid& grid, Illuminant illuminant,
                                          Observer observer) {
  const std::vector<double>& g = grid.nm();
  bool overlaps = false;
  for (double lambda_nm : g) overlaps |= lambda_nm >= kColorimetryStartNm && lambda_nm <= kColorimetryStopNm;
  if (!overlaps) {
    return Status::Error("wavelength grid " + std::to_string(g.front()) + "–" + std::to_string(g.back()) +
                         " nm: expected at least one wavelength in 360–780 nm for colorimetry");
  }
  const Products& p = GetProducts(illuminant, observer);
  const double k = 100 / p.sum_sy;
  Colorimetry c(grid, illuminant, observer);
  for (auto& w : c.w_) w.assign(g.size(), 0.0);
  // Spread each 1 nm product over the grid nodes with the linear-interpolation basis ℓ_i(λ).
  size_t i = 0;  // g[i] <= λ < g[i+1] once λ >= g.front()
  for (size_t j = 0; j < p.nm.size(); ++j) {
    const double lambda_nm = p.nm[j];
    size_t lo, hi;
    double t;  // weight of node hi; node lo gets 1 - t
    if (lambda_nm <= g.front()) {
      lo = hi = 0;
      t = 0;
    } else if (lambda_nm >= g.back()) {
      lo = hi = g.size() - 1;
      t = 0;
    } else {
      while (g[i + 1] <= lambda_nm) ++i;
      lo = i;
      hi = i + 1;
      t = (lambda_nm - g[lo]) / (g[hi] - g[lo]);
    }
    for (size_t ch = 0; ch < 3; ++ch) {
      const double v = k * p.sxyz[ch][j];
      c.w_[ch][lo] += (1 - t) * v;
      c.w_[ch][hi] += t * v;
    }
  }
  // The white point from the same products (not from the weights) so that it does not depend on the grid.
  c.white_ = WhitePoint(illuminant, observer);
  return c;
}

Xyz Colorimetry::ToXyz(std::span<const double> reflectance) const {
  NACRE_CHECK_EQ(reflectance.size(), grid_.size()) << "reflectance samples vs grid wavelengths";
  double X = 0, Y = 0, Z = 0;
  const double* wx = w_[0].data();
  const double* wy = w_[1].data();
  const double* wz = w_[2].data();
  for (size_t i = 0; i < reflectance.size(); ++i) {
    X += wx[i] * reflectance[i];
    Y += wy[i] * reflectance[i];
    Z += wz[i] * reflectance[i];
  }
  return Xyz{X, Y, Z};
}

Xyz Colorimetry::ToXyz(const PiecewiseLinearSpectrum& reflectance) const {
  const std::vector<double> r = reflectance.Sample(grid_);
  return ToXyz(std::span<const double>(r));
}

Xyz WhitePoint(Illuminant illuminant, Observer observer) {
  const Products& p = GetProducts(illuminant, observer);
  const double k = 100 / p.sum_sy;
  Xyz w;
  for (size_t j = 0; j < p.nm.size(); ++j) {
    w.X += p.sxyz[0][j];
    w.Z += p.sxyz[2][j];
  }
  w.X *= k;
  w.Y = 100;
  w.Z *= k;
  return w;
}

std::array<double, 2> Chromaticity(const Xyz& xyz) {
  const double s = xyz.X + xyz.Y + xyz.Z;
  NACRE_CHECK(s > 0) << "X + Y + Z = " << s;
  return {xyz.X / s, xyz.Y / s};
}

}  // namespace nacre
