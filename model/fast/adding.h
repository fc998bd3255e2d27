// The algebra of adding-doubling on transfer matrices, for one Fourier order and one wavelength.
//
// A slab is described by four operators on vectors of basic radiance (L / n^2) at the nodes of a
// DirectionGrid, in transfer form: the outgoing vector is the matrix times the incoming vector, with the
// quadrature weights already inside the matrix (M = 2 pi K W + diag(E): kernel K, node weights W, unscattered
// transmission E). r_top reflects light arriving from above back up, t_down carries it through, and r_bottom,
// t_up do the same for light arriving from below. Reciprocity is the symmetry of K = (M - diag E) W^-1 / 2pi.
// Zero-weight user nodes (weight kUserWeight) keep their rows and columns exact: they never act as
// intermediate directions to better than 1e-12, and a response to them is read as M(o, i) / (2 pi W_i).
//
// Adding (slab 1 above slab 2), with linear solves and never explicit inverses:
//   X = (I - R_b1 R_t2)^-1 T_d1,   T_down = T_d2 X,   R_top = R_t1 + T_u1 R_t2 X,
//   Y = (I - R_t2 R_b1)^-1 T_u2,   T_up = T_u1 Y,     R_bottom = R_b2 + T_d2 R_b1 Y.
#pragma once

#include <Eigen/Core>

namespace nacre::fast {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// What a stack below a plane does to light arriving from above: its reflection, and its transmission into
// the medium under it (zero for an opaque stack).
struct StackBelow {
  MatrixXd r_top;
  MatrixXd t_down;
};

// Doubles a slab symmetric under z -> -z (r_top == r_bottom, t_down == t_up) in place.
void DoubleSymmetric(MatrixXd* r, MatrixXd* t);

// Puts a slab symmetric under z -> -z (operators r, t) on top of `stack`.
void AddSymmetricOnTop(const MatrixXd& r, const MatrixXd& t, StackBelow* stack);

// Puts a smooth interface on top of `stack`: r_above is the reflectance for light arriving from above,
// r_below from below, t the transmittance of basic radiance (the same both ways). All diagonal.
void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t,
                       StackBelow* stack);

// The same two steps for operators whose last nodes are zero-weight user nodes: `ng` grid nodes, then
// `n_in` incidence nodes, then `n_out` viewing nodes. Only what is ever read is computed: the grid block,
// the incidence columns on the grid, the viewing rows on the grid, viewing x incidence, and the diagonal
// of every user node (its unscattered and specularly reflected beam); of t_down, the grid rows and the
// diagonal (what the totals read). Everything else of the result is 0.
// A path through a user node costs a factor kUserWeight unless it stays on that node (its diagonal), so
// the grid block is solved alone (ng^3 instead of N^3) and each user node adds O(ng^2); the result differs
// from the full one by O(kUserWeight) relative.
struct UserNodes {
  int ng = 0, n_in = 0, n_out = 0;
};
void AddSymmetricOnTop(const MatrixXd& r, const MatrixXd& t, const UserNodes& u, StackBelow* stack);
void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t, const UserNodes& u,
                       StackBelow* stack);

}  // namespace nacre::fast
