#include "model/fast/eigen_slab.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "model/fast/path_integrals.h"

namespace nacre::fast {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
// The slowest mode's lambda d below which the solution is refused. Measured against doubling from a 2^-26
// start (EigenSlabTest.SlowModesAreSolved): within the reference's own 1e-8 down to lambda d ~ 1e-7.
constexpr double kMinLambdaD = 1e-6;
}  // namespace

bool SolveSlabExactly(const GeneratorSlab& g, double d, MatrixXd* r_out, MatrixXd* t_out) {
  const int n = static_cast<int>(g.k.size());
  std::vector<int> grid, users;
  for (int x = 0; x < n; ++x) (g.role[x] == NodeRole::kGrid ? grid : users).push_back(x);
  const int ng = static_cast<int>(grid.size());
  if (ng == 0) return false;
  const bool infinite = std::isinf(d);

  // Grid generator, and its symmetric form in the basis scaled by W^(1/2).
  MatrixXd a(ng, ng), bm(ng, ng);
  VectorXd sq(ng);
  for (int c = 0; c < ng; ++c) {
    sq[c] = std::sqrt(g.w[grid[c]]);
    for (int rr = 0; rr < ng; ++rr) {
      a(rr, c) = -g.f(grid[rr], grid[c]);
      bm(rr, c) = g.b(grid[rr], grid[c]);
    }
    a(c, c) += g.k[grid[c]];
  }
  const MatrixXd p = a + bm, q = a - bm;
  const MatrixXd ps = sq.asDiagonal() * p * sq.cwiseInverse().asDiagonal();
  const MatrixXd qs = sq.asDiagonal() * q * sq.cwiseInverse().asDiagonal();
  const double pn = ps.cwiseAbs().maxCoeff();
  if (!(pn > 0) || !std::isfinite(pn)) return false;
  if ((ps - ps.transpose()).cwiseAbs().maxCoeff() > 1e-9 * pn ||
      (qs - qs.transpose()).cwiseAbs().maxCoeff() > 1e-9 * pn)
    return false;
  const Eigen::LLT<MatrixXd> llt(0.5 * (qs + qs.transpose()));
  if (llt.info() != Eigen::Success) return false;
  const MatrixXd l = llt.matrixL();
  const MatrixXd c = l.transpose() * (0.5 * (ps + ps.transpose())) * l;
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(c);
  if (es.info() != Eigen::Success) return false;
  const VectorXd lambda2 = es.eigenvalues();
  VectorXd lambda(ng);
  for (int j = 0; j < ng; ++j) {
    if (!(lambda2[j] > 0)) return false;
    lambda[j] = std::sqrt(lambda2[j]);
    if (!infinite && lambda[j] * d < kMinLambdaD) return false;
  }
  // Eigenvectors of P Q: L^-T Y in the scaled basis, back with W^(-1/2).
  const MatrixXd vs = l.transpose().triangularView<Eigen::Upper>().solve(es.eigenvectors());
  const MatrixXd v = sq.cwiseInverse().asDiagonal() * vs;
  const Eigen::PartialPivLU<MatrixXd> lu_p(p);
  const MatrixXd x = lu_p.solve(v) * lambda.asDiagonal();
  const MatrixXd gp = 0.5 * (v + x), gm = 0.5 * (v - x);
  const Eigen::PartialPivLU<MatrixXd> lu_gp(gp);
  const MatrixXd h = lu_gp.solve(gm);
  VectorXd e(ng);
  for (int j = 0; j < ng; ++j) e[j] = infinite ? 0.0 : std::exp(-lambda[j] * d);
  const MatrixXd he = h * e.asDiagonal();
  const Eigen::PartialPivLU<MatrixXd> lu_den(gp - gm * e.asDiagonal() * he);

  // Grid incidence: mode amplitudes for every grid column, then R and T on the grid.
  const MatrixXd amp_a = lu_den.solve(MatrixXd::Identity(ng, ng));
  const MatrixXd amp_b = -he * amp_a;
  MatrixXd r = MatrixXd::Zero(n, n), t = MatrixXd::Zero(n, n);
  {
    const MatrixXd rg = gm * amp_a + gp * e.asDiagonal() * amp_b;
    const MatrixXd tg = gp * e.asDiagonal() * amp_a + gm * amp_b;
    for (int cc = 0; cc < ng; ++cc)
      for (int rr = 0; rr < ng; ++rr) {
        r(grid[rr], grid[cc]) = rg(rr, cc);
        t(grid[rr], grid[cc]) = tg(rr, cc);
      }
  }

  // User nodes seen as viewing directions: the grid field scattered into them, integrated along their
  // path to the top (R) and to the bottom (T). Row vectors over the modes.
  struct ViewRow {
    // Exit to the top (R) and to the bottom (T) per unit mode amplitude: the coefficients of the diag(p) /
    // diag(q) terms times the path integrals p, q per mode.
    Eigen::RowVectorXd up_a, up_b, dn_a, dn_b;
    Eigen::RowVectorXd bx, fx;  // B(x, grid), F(x, grid)
  };
  auto view_row = [&](int xn) {
    ViewRow vr;
    vr.bx.resize(ng);
    vr.fx.resize(ng);
    for (int j = 0; j < ng; ++j) {
      vr.bx[j] = g.b(xn, grid[j]);
      vr.fx[j] = g.f(xn, grid[j]);
    }
    const Eigen::RowVectorXd bgp = vr.bx * gp, bgm = vr.bx * gm, fgp = vr.fx * gp, fgm = vr.fx * gm;
    Eigen::RowVectorXd pv(ng), qv(ng);
    for (int j = 0; j < ng; ++j) {
      pv[j] = PathIntegral(g.k[xn] + lambda[j], d);
      qv[j] = CrossIntegral(g.k[xn], lambda[j], d);
    }
    vr.up_a = (bgp + fgm).cwiseProduct(pv);  // R: (B G+ + F G-) diag(p) a + (B G- + F G+) diag(q) b
    vr.up_b = (bgm + fgp).cwiseProduct(qv);
    vr.dn_a = (fgp + bgm).cwiseProduct(qv);  // T: (F G+ + B G-) diag(q) a + (F G- + B G+) diag(p) b
    vr.dn_b = (fgm + bgp).cwiseProduct(pv);
    return vr;
  };
  auto exit_up = [&](const ViewRow& vr, const MatrixXd& aa, const MatrixXd& bb) -> MatrixXd {
    return vr.up_a * aa + vr.up_b * bb;
  };
  auto exit_down = [&](const ViewRow& vr, const MatrixXd& aa, const MatrixXd& bb) -> MatrixXd {
    return vr.dn_a * aa + vr.dn_b * bb;
  };

  std::vector<ViewRow> rows(users.size());
  for (size_t u = 0; u < users.size(); ++u) {
    const int xn = users[u];
    rows[u] = view_row(xn);
    const MatrixXd rx = exit_up(rows[u], amp_a, amp_b);    // 1 x ng
    const MatrixXd tx = exit_down(rows[u], amp_a, amp_b);  // 1 x ng
    for (int j = 0; j < ng; ++j) {
      if (g.role[xn] == NodeRole::kViewing) {
        r(xn, grid[j]) = rx(0, j);
        t(xn, grid[j]) = tx(0, j);
      } else {  // incidence: reciprocity, K(g, x) = K(x, g)
        const double ratio = g.w[xn] / g.w[grid[j]];
        r(grid[j], xn) = rx(0, j) * ratio;
        t(grid[j], xn) = tx(0, j) * ratio;
      }
    }
    t(xn, xn) = infinite ? 0.0 : std::exp(-g.k[xn] * d);
  }

  // Viewing x incidence entries: direct single scattering plus the grid field the incident beam drives.
  const Eigen::PartialPivLU<MatrixXd> lu_v(v);
  std::vector<int> viewing;
  for (size_t u = 0; u < users.size(); ++u)
    if (g.role[users[u]] == NodeRole::kViewing) viewing.push_back(static_cast<int>(u));
  const int nv = static_cast<int>(viewing.size());
  // The multiply scattered part for an incidence beam exp(-kappa z) along node `in` (its scattering into
  // the grid is the in-column of F and B): R and T into each viewing node.
  auto driven = [&](int in, double kappa, VectorXd* r_v, VectorXd* t_v) {
    VectorXd fc(ng), bc(ng);
    for (int j = 0; j < ng; ++j) {
      fc[j] = g.f(grid[j], in);
      bc[j] = g.b(grid[j], in);
    }
    // Particular solution u = Y_u exp(-kappa z), v = Y_v exp(-kappa z): (P Q - kappa^2) s = P (f + b) +
    // kappa (f - b) for s = Y_u + Y_v, and Delta = Y_u - Y_v = P^-1 (f - b + kappa s).
    VectorXd modal = lu_v.solve(p * (fc + bc) + kappa * (fc - bc));
    for (int j = 0; j < ng; ++j) modal[j] /= lambda2[j] - kappa * kappa;
    const VectorXd s = v * modal;
    const VectorXd delta = lu_p.solve(fc - bc + kappa * s);
    const VectorXd yu = 0.5 * (s + delta), yv = 0.5 * (s - delta);
    // Homogeneous part: no grid light enters at the top or the bottom.
    const double ek = infinite ? 0.0 : std::exp(-kappa * d);
    const VectorXd gyv = lu_gp.solve(yv) * ek;
    const VectorXd ai = lu_den.solve(-yu + gm * e.asDiagonal() * gyv);
    const VectorXd bi = -gyv - he * ai;
    r_v->resize(nv);
    t_v->resize(nv);
    for (int iv = 0; iv < nv; ++iv) {
      const int on = users[viewing[iv]];
      const ViewRow& vr = rows[viewing[iv]];
      const double p0 = PathIntegral(g.k[on] + kappa, d), q0 = CrossIntegral(kappa, g.k[on], d);
      (*r_v)[iv] = (vr.bx.dot(yu) + vr.fx.dot(yv)) * p0 + vr.up_a.dot(ai) + vr.up_b.dot(bi);
      (*t_v)[iv] = (vr.fx.dot(yu) + vr.bx.dot(yv)) * q0 + vr.dn_a.dot(ai) + vr.dn_b.dot(bi);
    }
  };
  // Smallest distance of kappa^2 to a mode's lambda^2, relative.
  auto gap = [&](double kappa) {
    double gmin = 1;
    for (int j = 0; j < ng; ++j)
      gmin = std::min(gmin, std::abs(lambda2[j] - kappa * kappa) / std::max(lambda2[j], kappa * kappa));
    return gmin;
  };
  for (size_t ui = 0; ui < users.size(); ++ui) {
    const int in = users[ui];
    if (g.role[in] != NodeRole::kIncidence || nv == 0) continue;
    const double kappa = g.k[in];
    VectorXd r_v, t_v;
    if (gap(kappa) >= 1e-6) {
      driven(in, kappa, &r_v, &t_v);
    } else {
      // The beam is in resonance with a mode (common: opaque flakes aligned with the layer have the same
      // extinction per unit depth along every direction, so many modes sit at the beam's exponent). The
      // response is a smooth (entire) function of kappa; take the mean of kappa (1 +- delta) off the
      // resonance, which is exact to O(delta^2).
      double dl = 1e-3;
      while (dl < 0.05 && (gap(kappa * (1 + dl)) < 1e-5 || gap(kappa * (1 - dl)) < 1e-5)) dl *= 2;
      if (dl >= 0.05) return false;
      VectorXd r_a, t_a, r_b, t_b;
      driven(in, kappa * (1 + dl), &r_a, &t_a);
      driven(in, kappa * (1 - dl), &r_b, &t_b);
      r_v = 0.5 * (r_a + r_b);
      t_v = 0.5 * (t_a + t_b);
    }
    for (int iv = 0; iv < nv; ++iv) {
      const int on = users[viewing[iv]];
      const double p0 = PathIntegral(g.k[on] + kappa, d), q0 = CrossIntegral(kappa, g.k[on], d);
      r(on, in) = g.b(on, in) * p0 + r_v[iv];
      t(on, in) = g.f(on, in) * q0 + t_v[iv];
    }
  }
  if (!r.allFinite() || !t.allFinite()) return false;
  *r_out = std::move(r);
  *t_out = std::move(t);
  return true;
}

bool SolveConservativeSlab(const GeneratorSlab& g, double d, MatrixXd* r_out, MatrixXd* t_out) {
  if (std::isinf(d)) return false;  // a semi-infinite medium's R goes as sqrt(eps): not analytic
  // The operators change on the scale eps tau^2 = 1 (the diffusion length of the absorbing medium reaching
  // the thickness), tau the optical thickness along the least attenuated node; keep eps tau^2 small.
  double k_min = std::numeric_limits<double>::infinity();
  for (int i = 0; i < static_cast<int>(g.k.size()); ++i)
    if (g.role[i] == NodeRole::kGrid) k_min = std::min(k_min, g.k[i]);
  const double tau = k_min * d;
  if (!(tau > 0) || !std::isfinite(tau)) return false;
  for (double c : {1e-8, 1e-6}) {
    const double eps = c / std::max(1.0, tau * tau);
    GeneratorSlab g1 = g, g2 = g;
    g1.k *= 1 + eps;
    g2.k *= 1 + 2 * eps;
    MatrixXd r1, t1, r2, t2;
    if (!SolveSlabExactly(g1, d, &r1, &t1) || !SolveSlabExactly(g2, d, &r2, &t2)) continue;
    *r_out = 2 * r1 - r2;
    *t_out = 2 * t1 - t2;
    return true;
  }
  return false;
}

}  // namespace nacre::fast
