#include "render/light_spectra.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "base/geometry.h"
#include "model/spectra/cie.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::render {

Eigen::MatrixXd RgbWeights(const std::vector<double>& nm) {
  const WavelengthGrid grid = WavelengthGrid::FromValues(nm).value();
  const Colorimetry col = Colorimetry::Create(grid, Illuminant::kD65, Observer::k2Deg).value();
  Eigen::Matrix3d t;
  for (int k = 0; k < 3; ++k) {
    Xyz e;
    (k == 0 ? e.X : k == 1 ? e.Y : e.Z) = 1;
    const Rgb c = XyzToLinearSrgb(e, col.white());
    t.col(k) << c.r, c.g, c.b;
  }
  // T W written out: Eigen's vectorised 3 x 3 by 3 x n product trips GCC 12's -Warray-bounds (a false
  // positive on its unaligned AVX loads of the fixed-size 3 x 3) with EIGEN_MAX_ALIGN_BYTES=16.
  Eigen::MatrixXd tw(3, Eigen::Index(nm.size()));
  for (int r = 0; r < 3; ++r) {
    for (size_t l = 0; l < nm.size(); ++l) {
      double sum = 0;
      for (int k = 0; k < 3; ++k) sum += t(r, k) * col.weights(k)[l];
      tw(r, Eigen::Index(l)) = sum;
    }
  }
  return tw;
}

std::vector<double> LuminanceWeights(const std::vector<double>& nm) {
  const WavelengthGrid grid = WavelengthGrid::FromValues(nm).value();
  const Colorimetry col = Colorimetry::Create(grid, Illuminant::kD65, Observer::k2Deg).value();
  std::vector<double> y = col.weights(1);
  for (double& v : y) v /= col.white().Y;
  return y;
}

std::vector<double> RgbBasisSpectra(const std::vector<double>& nm) {
  const Eigen::MatrixXd tw = RgbWeights(nm);
  const Eigen::Index n = Eigen::Index(nm.size());
  Eigen::MatrixXd phi(n, 3);
  for (Eigen::Index l = 0; l < n; ++l) {
    const double x = (nm[size_t(l)] - 380) / 400;
    phi(l, 0) = 1;
    phi(l, 1) = std::cos(kPi * x);
    phi(l, 2) = std::cos(2 * kPi * x);
  }
  const Eigen::Matrix3d g = tw * phi;           // RGB of each basis function
  const Eigen::MatrixXd b = phi * g.inverse();  // columns: b_r, b_g, b_b
  std::vector<double> out(3 * nm.size());
  for (int c = 0; c < 3; ++c)
    for (Eigen::Index l = 0; l < n; ++l) out[size_t(c) * nm.size() + size_t(l)] = b(l, c);
  return out;
}

std::vector<double> LightBasis::At(const std::vector<double>& to) const {
  if (rgb()) return RgbBasisSpectra(to);
  const size_t n = nm.size(), k_count = channels();
  std::vector<double> out(k_count * to.size());
  for (size_t l = 0; l < to.size(); ++l) {
    // The node interval of to[l] (held constant beyond the ends).
    const size_t hi = size_t(std::upper_bound(nm.begin(), nm.end(), to[l]) - nm.begin());
    const size_t a = hi == 0 ? 0 : std::min(hi - 1, n - 1), b = std::min(hi, n - 1);
    const double t = a == b ? 0 : (to[l] - nm[a]) / (nm[b] - nm[a]);
    for (size_t k = 0; k < k_count; ++k)
      out[k * to.size() + l] = (1 - t) * spectra[k * n + a] + t * spectra[k * n + b];
  }
  return out;
}

double D65RadiancePerCandela(double lambda_nm) {
  static const double k = [] {
    const CmfTable& cmf = StandardObserverTable(Observer::k2Deg);
    double sum = 0;
    for (size_t i = 0; i < cmf.nm.size(); ++i)
      if (cmf.nm[i] >= kColorimetryStartNm && cmf.nm[i] <= kColorimetryStopNm)
        sum += IlluminantSpd(Illuminant::kD65, cmf.nm[i]) * cmf.ybar[i];
    return 683 * sum;
  }();
  return IlluminantSpd(Illuminant::kD65, lambda_nm) / k;
}

std::string SpectralChannelName(double nm) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "S0.%.6fnm", nm);
  std::string s = buf;
  std::replace(s.begin(), s.end(), '.', ',');
  s[2] = '.';
  return s;
}

std::optional<double> ParseSpectralChannelName(const std::string& name) {
  if (name.size() < 6 || name.compare(0, 3, "S0.") != 0 || name.compare(name.size() - 2, 2, "nm") != 0)
    return {};
  std::string number = name.substr(3, name.size() - 5);
  // Digits with at most one separator, at least one digit: no sign, exponent, space or hex (strtod's).
  int digits = 0, separators = 0;
  for (char& c : number) {
    if (c == ',' || c == '.') {
      c = '.';
      ++separators;
    } else if (c >= '0' && c <= '9') {
      ++digits;
    } else {
      return {};
    }
  }
  if (digits == 0 || separators > 1) return {};
  const double nm = std::strtod(number.c_str(), nullptr);
  if (!(nm > 0) || !std::isfinite(nm)) return {};
  return nm;
}

}  // namespace nacre::render
