#include "model/fast/quadrature.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "base/check.h"

namespace nacre::fast {

void GaussLegendre(int n, double a, double b, std::vector<double>* x, std::vector<double>* w) {
  NACRE_CHECK_GT(n, 0);
  x->resize(n);
  w->resize(n);
  const double half = 0.5 * (b - a), mid = 0.5 * (a + b);
  for (int i = 0; i < (n + 1) / 2; ++i) {
    // Newton on P_n from the Tricomi initial guess.
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 1;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1, p1 = z;
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    // Recompute the derivative at the converged root.
    double p0 = 1, p1 = z;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1) * z * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    dp = (n == 1) ? 1.0 : n * (z * p1 - p0) / (z * z - 1);
    const double wi = 2 / ((1 - z * z) * dp * dp);
    (*x)[i] = mid - half * z;
    (*x)[n - 1 - i] = mid + half * z;
    (*w)[i] = (*w)[n - 1 - i] = half * wi;
  }
}

double DirectionGrid::Mu(int k, double n) const {
  const double r = s[k] / n;
  if (!(r < 1)) return 0;
  return std::sqrt((1 - r) * (1 + r));
}

int DirectionGrid::AddUserNode(double s_user) {
  s.push_back(s_user);
  w.push_back(kUserWeight);
  return size() - 1;
}

DirectionGrid MakeDirectionGrid(const std::vector<double>& indices, int n_escape, int n_trapped) {
  NACRE_CHECK_GT(n_escape, 0);
  std::vector<double> breaks{1.0};
  for (double n : indices) {
    if (n > 1 + 1e-9) breaks.push_back(n);
  }
  std::sort(breaks.begin(), breaks.end());
  // Merge breakpoints closer than 1e-6 (their segment would carry nothing).
  std::vector<double> b{breaks[0]};
  for (size_t i = 1; i < breaks.size(); ++i) {
    if (breaks[i] - b.back() > 1e-6) b.push_back(breaks[i]);
  }
  DirectionGrid grid;
  std::vector<double> t, wt;
  double lo = 0;
  for (size_t k = 0; k < b.size(); ++k) {
    const double hi = b[k];
    const int count = (k == 0) ? n_escape : n_trapped;
    if (count <= 0) break;
    const double t_max = std::sqrt(std::max(0.0, hi * hi - lo * lo));
    GaussLegendre(count, 0, t_max, &t, &wt);
    // Increasing s = decreasing t.
    for (int j = count - 1; j >= 0; --j) {
      grid.s.push_back(std::sqrt(std::max(0.0, hi * hi - t[j] * t[j])));
      grid.w.push_back(t[j] * wt[j]);
    }
    if (k == 0) grid.num_escape = count;
    lo = hi;
  }
  grid.num_grid = grid.size();
  return grid;
}

}  // namespace nacre::fast
