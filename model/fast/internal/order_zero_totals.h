// Internal to model/fast. The hemispherical totals of a stack, read from its order-0 operators on the
// direction grid: they are azimuthal integrals, so order 0 holds all of them (docs/model.md section 6).
// FastModel::Totals and the lean slab solve (slab.h) both read them here.
#pragma once

#include <Eigen/Core>
#include <span>

namespace nacre::fast {

struct OrderZeroTotals {
  double r_sce = 0;   // directional-hemispherical reflection at the user node, without its delta part
  double r_sci = 0;   // the same with the delta part (the specular reflections)
  double rd_sci = 0;  // bihemispherical reflection under diffuse illumination from air
  double t = 0;       // directional-hemispherical transmission into the substrate
  double td = 0;      // bihemispherical transmission under diffuse illumination
};

// From the order-0 reflection r and transmission t (nullptr: none is wanted, t and td stay 0) in the
// transfer form of the solve (order_solve.h), on a grid of ng nodes with weights w and Snell invariants s,
// the first ne of them escaping to air, and the incidence at user node i. A node carries light into the
// substrate when s < n_sub.
OrderZeroTotals SumOrderZero(const Eigen::MatrixXd& r, const Eigen::MatrixXd* t, std::span<const double> w,
                             std::span<const double> s, double n_sub, int ng, int ne, int i);

}  // namespace nacre::fast
