#include "model/fast/internal/order_zero_totals.h"

namespace nacre::fast {

OrderZeroTotals SumOrderZero(const Eigen::MatrixXd& r, const Eigen::MatrixXd* t, std::span<const double> w,
                             std::span<const double> s, double n_sub, int ng, int ne, int i) {
  OrderZeroTotals out;
  // The weights w are those of the cosine-weighted integral over the hemisphere, so a column's sum over
  // the escape nodes is the light it sends out, per unit incident at that node (divided by its own w).
  double ur = 0;
  for (int k = 0; k < ne; ++k) ur += r(k, i) * w[k];
  out.r_sce = ur / w[i];
  out.r_sci = out.r_sce + r(i, i);
  double rd = 0;
  for (int j = 0; j < ne; ++j)
    for (int k = 0; k < ne; ++k) rd += w[k] * r(k, j);
  out.rd_sci = 2 * rd;
  if (t != nullptr && t->size() > 0) {
    double ut = 0, utd = 0;
    for (int k = 0; k < ng; ++k)
      if (s[k] < n_sub) ut += (*t)(k, i) * w[k];
    out.t = ut / w[i] + (*t)(i, i);
    for (int j = 0; j < ne; ++j)
      for (int k = 0; k < ng; ++k)
        if (s[k] < n_sub) utd += w[k] * (*t)(k, j);
    out.td = 2 * utd;
  }
  return out;
}

}  // namespace nacre::fast
