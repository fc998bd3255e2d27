#include "model/fast/adding.h"

#include <Eigen/LU>
#include <cmath>
#include <utility>

namespace nacre::fast {

void DoubleSymmetric(MatrixXd* r, MatrixXd* t) {
  const long n = r->rows();
  MatrixXd a = MatrixXd::Identity(n, n);
  a.noalias() -= (*r) * (*r);
  const MatrixXd x = a.partialPivLu().solve(*t);  // (I - R R)^-1 T
  const MatrixXd tr = (*t) * (*r);
  r->noalias() += tr * x;
  *t = (*t) * x;
}

namespace {

// Blocks of an N x N operator: G the grid, I the incidence nodes, O the viewing nodes.
struct Blocks {
  long g, i0, ni, o0, no;
  explicit Blocks(const UserNodes& u) : g(u.ng), i0(u.ng), ni(u.n_in), o0(u.ng + u.n_in), no(u.n_out) {}
};

}  // namespace

void AddSymmetricOnTop(const MatrixXd& r, const MatrixXd& t, const UserNodes& u, StackBelow* stack) {
  const Blocks b(u);
  const long n = r.rows(), g = b.g;
  const MatrixXd& s = stack->r_top;
  // X = (I - R S)^-1 T on the blocks that matter (adding.h): the grid solve, then incidence columns and
  // viewing rows, with the user diagonals as the only paths that stay on a user node.
  const auto rgg = r.topLeftCorner(g, g), tgg = t.topLeftCorner(g, g), sgg = s.topLeftCorner(g, g);
  MatrixXd a = MatrixXd::Identity(g, g);
  a.noalias() -= rgg * sgg;
  const Eigen::PartialPivLU<MatrixXd> lu(a);
  const MatrixXd xgg = lu.solve(tgg);
  const VectorXd td = t.diagonal(), sd = s.diagonal(), rd = r.diagonal();
  // Incidence columns: A_Gi = -(R_GG S_Gi + R_Gi S_ii), X_Gi = A^-1 (T_Gi - A_Gi T_ii), X_ii = T_ii.
  MatrixXd xgi;
  if (b.ni > 0) {
    const auto sgi = s.block(0, b.i0, g, b.ni), rgi = r.block(0, b.i0, g, b.ni),
               tgi = t.block(0, b.i0, g, b.ni);
    const auto tii = td.segment(b.i0, b.ni), sii = sd.segment(b.i0, b.ni);
    MatrixXd agi = -(rgg * sgi);
    agi -= rgi * sii.asDiagonal();
    xgi = lu.solve(tgi - agi * tii.asDiagonal());
  }
  // Viewing rows: A_oG = -R_oG S_GG, X_oG = T_oG - A_oG X_GG, and X_oi = T_oi - A_oG X_Gi - A_oi X_ii with
  // A_oi = -(R_oG S_Gi + R_oi S_ii).
  MatrixXd xog, xoi;
  if (b.no > 0) {
    const auto rog = r.block(b.o0, 0, b.no, g);
    const MatrixXd aog = -(rog * sgg);
    xog = t.block(b.o0, 0, b.no, g) - aog * xgg;
    if (b.ni > 0) {
      const auto tii = td.segment(b.i0, b.ni), sii = sd.segment(b.i0, b.ni);
      MatrixXd aoi = -(rog * s.block(0, b.i0, g, b.ni));
      aoi -= r.block(b.o0, b.i0, b.no, b.ni) * sii.asDiagonal();
      xoi = t.block(b.o0, b.i0, b.no, b.ni) - aog * xgi - aoi * tii.asDiagonal();
    }
  }
  // R_new = R + (T S) X, blockwise: B_GG = T_GG S_GG, B_Gi = T_GG S_Gi + T_Gi S_ii, B_oG = T_oG S_GG +
  // T_oo S_oG, B_oo = T_oo S_oo, B_oi = T_oG S_Gi + T_oo S_oi + T_oi S_ii.
  MatrixXd out = MatrixXd::Zero(n, n);
  const MatrixXd bgg = tgg * sgg;
  out.topLeftCorner(g, g) = rgg;
  out.topLeftCorner(g, g).noalias() += bgg * xgg;
  MatrixXd bog;
  VectorXd boo;
  if (b.no > 0) {
    const auto too = td.segment(b.o0, b.no);
    bog = t.block(b.o0, 0, b.no, g) * sgg;
    bog += too.asDiagonal() * s.block(b.o0, 0, b.no, g);
    boo = too.cwiseProduct(sd.segment(b.o0, b.no));
    out.block(b.o0, 0, b.no, g) = r.block(b.o0, 0, b.no, g) + bog * xgg + boo.asDiagonal() * xog;
  }
  if (b.ni > 0) {
    const auto sgi = s.block(0, b.i0, g, b.ni), tgi = t.block(0, b.i0, g, b.ni);
    const auto tii = td.segment(b.i0, b.ni), sii = sd.segment(b.i0, b.ni);
    MatrixXd bgi = tgg * sgi;
    bgi += tgi * sii.asDiagonal();
    out.block(0, b.i0, g, b.ni) = r.block(0, b.i0, g, b.ni) + bgg * xgi + bgi * tii.asDiagonal();
    if (b.no > 0) {
      MatrixXd boi = t.block(b.o0, 0, b.no, g) * sgi;
      boi += td.segment(b.o0, b.no).asDiagonal() * s.block(b.o0, b.i0, b.no, b.ni);
      boi += t.block(b.o0, b.i0, b.no, b.ni) * sii.asDiagonal();
      out.block(b.o0, b.i0, b.no, b.ni) =
          r.block(b.o0, b.i0, b.no, b.ni) + bog * xgi + boo.asDiagonal() * xoi + boi * tii.asDiagonal();
    }
  }
  for (long k = g; k < n; ++k) out(k, k) = rd[k] + td[k] * sd[k] * td[k];
  if (stack->t_down.size() > 0) {
    // T_new = D X: D_GG X_GG, D_GG X_Gi + D_Gi X_ii, and the diagonal D_ii X_ii.
    const MatrixXd& d = stack->t_down;
    MatrixXd tn = MatrixXd::Zero(n, n);
    tn.topLeftCorner(g, g) = d.topLeftCorner(g, g) * xgg;
    if (b.ni > 0)
      tn.block(0, b.i0, g, b.ni) =
          d.topLeftCorner(g, g) * xgi + d.block(0, b.i0, g, b.ni) * td.segment(b.i0, b.ni).asDiagonal();
    for (long k = g; k < n; ++k) tn(k, k) = d(k, k) * td[k];
    stack->t_down = std::move(tn);
  }
  stack->r_top = std::move(out);
}

void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t,
                       const UserNodes& u, StackBelow* stack) {
  const Blocks b(u);
  const long n = r_above.size(), g = b.g;
  const MatrixXd& s = stack->r_top;
  const VectorXd sd = s.diagonal();
  // A = I - diag(r_below) S. A user node's own entry a_u = 1 - r_below,u S_uu is O(1) (specular bounces
  // between the interface and the stack along that node); X = A^-1 diag(t) blockwise as in adding.h.
  const auto sgg = s.topLeftCorner(g, g);
  MatrixXd a = -(r_below.head(g).asDiagonal() * sgg);
  a.diagonal().array() += 1.0;
  const Eigen::PartialPivLU<MatrixXd> lu(a);
  const MatrixXd xgg = lu.solve(MatrixXd(t.head(g).asDiagonal()));
  VectorXd au(n - g);
  for (long k = g; k < n; ++k) au[k - g] = 1 - r_below[k] * sd[k];
  MatrixXd xgi;
  VectorXd xii;
  if (b.ni > 0) {
    // X_Gi = -A^-1 A_Gi t_i / a_i with A_Gi = -diag(r_below,G) S_Gi; X_ii = t_i / a_i.
    xii = t.segment(b.i0, b.ni).cwiseQuotient(au.segment(0, b.ni));
    xgi = lu.solve(r_below.head(g).asDiagonal() * s.block(0, b.i0, g, b.ni) * xii.asDiagonal());
  }
  MatrixXd xog, xoi;
  if (b.no > 0) {
    // X_oG = -A_oG X_GG / a_o with A_oG = -r_below,o S_oG; X_oi = r_below,o (S_oG X_Gi + S_oi X_ii) / a_o.
    const VectorXd f = r_below.segment(b.o0, b.no).cwiseQuotient(au.segment(b.ni, b.no));
    xog = f.asDiagonal() * (s.block(b.o0, 0, b.no, g) * xgg);
    if (b.ni > 0)
      xoi = f.asDiagonal() *
            (s.block(b.o0, 0, b.no, g) * xgi + s.block(b.o0, b.i0, b.no, b.ni) * xii.asDiagonal());
  }
  // R_new = diag(t) S X + diag(r_above).
  MatrixXd out = MatrixXd::Zero(n, n);
  out.topLeftCorner(g, g) = t.head(g).asDiagonal() * (sgg * xgg);
  out.diagonal().head(g) += r_above.head(g);
  if (b.ni > 0)
    out.block(0, b.i0, g, b.ni) =
        t.head(g).asDiagonal() * (sgg * xgi + s.block(0, b.i0, g, b.ni) * xii.asDiagonal());
  if (b.no > 0) {
    const auto to = t.segment(b.o0, b.no), so = sd.segment(b.o0, b.no);
    out.block(b.o0, 0, b.no, g) = to.asDiagonal() * (s.block(b.o0, 0, b.no, g) * xgg + so.asDiagonal() * xog);
    if (b.ni > 0)
      out.block(b.o0, b.i0, b.no, b.ni) =
          to.asDiagonal() * (s.block(b.o0, 0, b.no, g) * xgi + so.asDiagonal() * xoi +
                             s.block(b.o0, b.i0, b.no, b.ni) * xii.asDiagonal());
  }
  for (long k = g; k < n; ++k) out(k, k) = t[k] * sd[k] * t[k] / au[k - g] + r_above[k];
  if (stack->t_down.size() > 0) {
    const MatrixXd& d = stack->t_down;
    MatrixXd tn = MatrixXd::Zero(n, n);
    tn.topLeftCorner(g, g) = d.topLeftCorner(g, g) * xgg;
    if (b.ni > 0)
      tn.block(0, b.i0, g, b.ni) = d.topLeftCorner(g, g) * xgi + d.block(0, b.i0, g, b.ni) * xii.asDiagonal();
    for (long k = g; k < n; ++k) tn(k, k) = d(k, k) * t[k] / au[k - g];
    stack->t_down = std::move(tn);
  }
  stack->r_top = std::move(out);
}

// Every node a grid node: the blockwise steps are then the plain N x N adding.
void AddSymmetricOnTop(const MatrixXd& r, const MatrixXd& t, StackBelow* stack) {
  AddSymmetricOnTop(r, t, UserNodes{static_cast<int>(r.rows()), 0, 0}, stack);
}

void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t,
                       StackBelow* stack) {
  AddInterfaceOnTop(r_above, r_below, t, UserNodes{static_cast<int>(r_above.size()), 0, 0}, stack);
}

}  // namespace nacre::fast

namespace nacre::fast {

void ConserveEnergy(const VectorXd& w, MatrixXd* r, MatrixXd* t) {
  const VectorXd out = (r->transpose() * w) + (t->transpose() * w);  // column sums of w^T (R + T)
  for (long i = 0; i < w.size(); ++i) {
    if (!(w[i] > 0) || !(out[i] > 0)) continue;
    const double f = w[i] / out[i];
    r->col(i) *= f;
    t->col(i) *= f;
  }
}

bool DiffusionTail::Observe(const MatrixXd& r, const MatrixXd& t, double thickness) {
  MatrixXd s = r + t;
  const double sum_t = t.sum();
  bool steady = false;
  double a = 0, ds = 0;
  if (seen_ > 0) {
    ds = (s - s_).cwiseAbs().maxCoeff();
    if (sum_t > 0 && sum_t_prev_ > 0) {
      // sum T(d / 2) / sum T(d) = (d + a) / (d / 2 + a) = q gives a = (d / 2) (2 - q) / (q - 1).
      const double half = thickness / 2, q = sum_t_prev_ / sum_t;
      a = q > 1 ? half * (2 - q) / (q - 1) : -thickness;
      steady = seen_ > 1 && q > 1 && q <= 2 && a > -half && ds <= kMaxChange * s.cwiseAbs().maxCoeff() &&
               ds >= 0.9 * ds_prev_ && std::abs(a - a_prev_) <= kMaxExtrapolationDrift * thickness;
    }
  }
  s_ = std::move(s);
  t_ = t;
  thickness_ = thickness;
  sum_t_prev_ = sum_t;
  a_prev_ = a;
  ds_prev_ = ds;
  ++seen_;
  return steady;
}

void DiffusionTail::Extrapolate(double d, MatrixXd* r, MatrixXd* t) const {
  if (std::isinf(d)) {
    *r = s_;
    t->setZero(s_.rows(), s_.cols());
    return;
  }
  *t = t_ * ((thickness_ + a_prev_) / (d + a_prev_));
  *r = s_ - *t;
}

}  // namespace nacre::fast
