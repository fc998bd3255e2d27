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
void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t,
                       const UserNodes& u, StackBelow* stack);

}  // namespace nacre::fast

namespace nacre::fast {

// Makes a conservative slab's operators conserve energy again, column by column: w^T (R + T) = w^T, with
// w the transfer-form node weights (zero at the nodes absent from the slab). A conservative order's energy
// error is not damped by doubling: each doubling adds the errors of its two halves and its own rounding,
// so after doubling from a start of thickness d0 it had grown to about 1e-16 d / d0 (4e-7 at 536 mean free
// paths from d0 = 2.5e-7, issue 18 row 5). The factors applied are 1 + O(1e-15) per doubling.
void ConserveEnergy(const VectorXd& w, MatrixXd* r, MatrixXd* t);

// The thick end of a conservative slab's doubling (the m = 0 order of a medium that does not absorb).
// Its diffusion mode makes I - R R ever closer to singular as the slab thickens (condition ~ its optical
// thickness), and rounding grows with each doubling until R + T leaves 1 (issue 18 row 5: UR1 1.0118).
// Transport theory gives the way out: once every other mode has died, a conservative slab of thickness
// d obeys, entry by entry,
//   T(d) = T(d_c) (d_c + a) / (d + a),   R(d) + T(d) = R_inf,
// up to terms exp(-lambda_2 d) (the escape function K(mu) K(mu0) / (d + 2 q0) of van de Hulst, "Multiple
// Light Scattering" (1980), ch. 14, with a = 2 q0 the extrapolation length). Observe() is called after
// each doubling and says when the slab has reached that regime, seen in the operators themselves: T
// halves with each doubling (1 / d, the same a from the last two doublings to 1e-4 of the thickness) while
// R + T stays put to 1e-6 of its largest entry and has stopped settling: its change no longer falls (the
// other modes are gone and what is left is rounding; for g = 0.9, n = 3, 8 nodes, with ConserveEnergy, the
// change is 5e-8 at 134 mean free paths, 4e-15 at 268, 1e-16 from 536 on, and the test passes at 4290;
// without ConserveEnergy an energy drift that doubles with each doubling took over from 268). From then on
// Extrapolate() gives the operators at any greater thickness, infinity included, without further doubling. An
// absorbing slab does not pass the test: its T falls faster than 1 / d.
class DiffusionTail {
 public:
  bool Observe(const MatrixXd& r, const MatrixXd& t, double thickness);
  void Extrapolate(double d, MatrixXd* r, MatrixXd* t) const;

 private:
  MatrixXd s_;             // R + T at the last thickness
  MatrixXd t_;             // T at the last thickness
  double thickness_ = 0;   // the last thickness
  double sum_t_prev_ = 0;  // sum of T at the thickness before it
  double a_prev_ = 0;      // a from the doubling before the last
  double ds_prev_ = 0;     // the largest change of R + T in the doubling before the last
  int seen_ = 0;
  static constexpr double kMaxChange = 1e-6;
  static constexpr double kMaxExtrapolationDrift = 1e-4;
};

}  // namespace nacre::fast
