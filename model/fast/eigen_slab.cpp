#include "model/fast/eigen_slab.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "model/fast/path_integrals.h"

namespace nacre::fast {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
// The slowest mode's lambda d below which the solution is refused. Measured against doubling from a 2^-26
// start (EigenSlabTest.SlowModesAreSolved): within the reference's own 1e-8 down to lambda d ~ 1e-7.
constexpr double kMinLambdaD = 1e-6;
// The smallest lambda^2 trusted, relative to the largest: rounding leaves an error of about 1e-16 of the
// largest, so this keeps three digits of margin.
constexpr double kMinLambda2Ratio = 1e-13;
// The smallest extinction shift SolveConservativeSlab extrapolates from (c = 1e-10 still gave 1e-8,
// see there): thicker conservative sublayers are doubled.
constexpr double kMinConservativeShift = 1e-10;
// The grid nodes' modes in the sublayer and the factorisations of their boundary conditions: what every
// block of R and T is made from.
struct GridModes {
  std::vector<int> grid, users;  // node indices
  int ng = 0;
  bool infinite = false;
  MatrixXd p, q;  // P = A + B, Q = A - B on the grid
  VectorXd sq;    // W^(1/2)
  MatrixXd l, y;  // Q's Cholesky factor and the eigenvectors of L^T P L, in the scaled basis
  VectorXd lambda2, lambda;
  MatrixXd v;  // eigenvectors of P Q
  Eigen::PartialPivLU<MatrixXd> lu_p, lu_gp, lu_den;
  MatrixXd gp, gm, h, he, ehe;
  VectorXd e;      // exp(-lambda d)
  MatrixXd amp_a;  // D^-1, the mode amplitudes a of the grid columns

  // V^-1 = Y^T L^T W^(1/2) (Y is orthogonal): no factorisation of V.
  MatrixXd VInverseTimes(const MatrixXd& z) const {
    return y.transpose() * (l.transpose().triangularView<Eigen::Upper>() * (sq.asDiagonal() * z));
  }
};

// The grid generator, A = diag(k) - F and B, as P = A + B and Q = A - B.
void BuildGridGenerator(const GeneratorSlab& g, GridModes* m) {
  const int ng = m->ng;
  const std::vector<int>& grid = m->grid;
  MatrixXd a(ng, ng), bm(ng, ng);
  m->sq.resize(ng);
  for (int c = 0; c < ng; ++c) {
    m->sq[c] = std::sqrt(g.w[grid[c]]);
    for (int rr = 0; rr < ng; ++rr) {
      a(rr, c) = -g.f(grid[rr], grid[c]);
      bm(rr, c) = g.b(grid[rr], grid[c]);
    }
    a(c, c) += g.k[grid[c]];
  }
  m->p = a + bm;
  m->q = a - bm;
}

// The modes: the symmetric eigenproblem of L^T P L (Q = L L^T) in the basis scaled by W^(1/2). False when
// P and Q are not symmetric there, Q is not positive definite, or a mode is too slow to trust.
bool SolveEigenproblem(double d, GridModes* m) {
  const int ng = m->ng;
  const VectorXd& sq = m->sq;
  const MatrixXd ps = sq.asDiagonal() * m->p * sq.cwiseInverse().asDiagonal();
  const MatrixXd qs = sq.asDiagonal() * m->q * sq.cwiseInverse().asDiagonal();
  const double pn = ps.cwiseAbs().maxCoeff();
  if (!(pn > 0) || !std::isfinite(pn)) return false;
  if ((ps - ps.transpose()).cwiseAbs().maxCoeff() > 1e-9 * pn ||
      (qs - qs.transpose()).cwiseAbs().maxCoeff() > 1e-9 * pn)
    return false;
  const Eigen::LLT<MatrixXd> llt(0.5 * (qs + qs.transpose()));
  if (llt.info() != Eigen::Success) return false;
  m->l = llt.matrixL();
  const MatrixXd c = m->l.transpose() * (0.5 * (ps + ps.transpose())) * m->l;
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(c);
  if (es.info() != Eigen::Success) return false;
  m->lambda2 = es.eigenvalues();
  m->lambda.resize(ng);
  // A mode that rounding cannot tell from lambda = 0 (a conservative order, whose diffusion mode comes out
  // as a few ulps of the largest lambda^2, either sign) is the caller's to double (adding.h, DiffusionTail):
  // taken as a decaying mode it gave UR1 1.0027 for a conservative half-space (issue 18 row 5).
  const double lambda2_max = m->lambda2.cwiseAbs().maxCoeff();
  for (int j = 0; j < ng; ++j) {
    if (!(m->lambda2[j] > kMinLambda2Ratio * lambda2_max)) return false;
    m->lambda[j] = std::sqrt(m->lambda2[j]);
    if (!m->infinite && m->lambda[j] * d < kMinLambdaD) return false;
  }
  // Eigenvectors of P Q: L^-T Y in the scaled basis, back with W^(-1/2).
  m->y = es.eigenvectors();
  const MatrixXd vs = m->l.transpose().triangularView<Eigen::Upper>().solve(m->y);
  m->v = sq.cwiseInverse().asDiagonal() * vs;
  return true;
}

// The boundary conditions of the modes at the top and the bottom, factorised. (X = P^-1 V Lambda also
// equals Q V Lambda^-1, but that loses the slow modes to cancellation in Q V: solved with P instead.)
void FactorBoundaryConditions(double d, GridModes* m) {
  const int ng = m->ng;
  m->lu_p.compute(m->p);
  const MatrixXd x = m->lu_p.solve(m->v) * m->lambda.asDiagonal();
  m->gp = 0.5 * (m->v + x);
  m->gm = 0.5 * (m->v - x);
  m->lu_gp.compute(m->gp);
  m->h = m->lu_gp.solve(m->gm);
  m->e.resize(ng);
  for (int j = 0; j < ng; ++j) m->e[j] = m->infinite ? 0.0 : std::exp(-m->lambda[j] * d);
  m->he = m->h * m->e.asDiagonal();
  m->ehe = m->e.asDiagonal() * m->he;
  m->lu_den.compute(m->gp - m->gm * m->ehe);
  m->amp_a = m->lu_den.solve(MatrixXd::Identity(ng, ng));
}

// Grid incidence: the mode amplitudes of the grid columns are a = D^-1 and b = -H E D^-1 (D the matrix
// FactorBoundaryConditions factorised last), so R = (G- - G+ E H E) D^-1 and T = (G+ - G- H) E D^-1.
void SetGridBlock(const GridModes& m, MatrixXd* r, MatrixXd* t) {
  const MatrixXd rg = (m.gm - m.gp * m.ehe) * m.amp_a;
  const MatrixXd tg = ((m.gp - m.gm * m.h) * m.e.asDiagonal()) * m.amp_a;
  for (int cc = 0; cc < m.ng; ++cc)
    for (int rr = 0; rr < m.ng; ++rr) {
      (*r)(m.grid[rr], m.grid[cc]) = rg(rr, cc);
      (*t)(m.grid[rr], m.grid[cc]) = tg(rr, cc);
    }
}

// The user nodes' scattering of the grid field (bx, fx: B and F from the grid into each user node), and
// their exits per unit mode amplitude: to the top (R) up_a a + up_b b, to the bottom (T) dn_a a + dn_b b.
struct UserRows {
  MatrixXd bx, fx, up_a, up_b, dn_a, dn_b;  // users x modes
};

// User nodes seen as viewing directions: the grid field scattered into them, integrated along their path
// to the top (R) and to the bottom (T). One row per user node, over the modes, all users at once; the
// incidence nodes' columns from their rows by reciprocity.
UserRows SetUserNodeRows(const GeneratorSlab& g, double d, const GridModes& m, MatrixXd* r, MatrixXd* t) {
  const int ng = m.ng, nus = static_cast<int>(m.users.size());
  const std::vector<int>& grid = m.grid;
  const std::vector<int>& users = m.users;
  UserRows u_rows;
  MatrixXd& bx = u_rows.bx;
  MatrixXd& fx = u_rows.fx;
  bx.resize(nus, ng);
  fx.resize(nus, ng);
  for (int u = 0; u < nus; ++u)
    for (int j = 0; j < ng; ++j) {
      bx(u, j) = g.b(users[u], grid[j]);
      fx(u, j) = g.f(users[u], grid[j]);
    }
  // Exit to the top (R) and to the bottom (T) per unit mode amplitude: the coefficients of the diag(p) /
  // diag(q) terms times the path integrals p, q per mode:
  //   R: (B G+ + F G-) diag(p) a + (B G- + F G+) diag(q) b,  T: (F G+ + B G-) diag(q) a + (F G- + B G+)
  //   diag(p) b.
  u_rows.up_a.resize(nus, ng);
  u_rows.up_b.resize(nus, ng);
  u_rows.dn_a.resize(nus, ng);
  u_rows.dn_b.resize(nus, ng);
  {
    const MatrixXd bgp = bx * m.gp, bgm = bx * m.gm, fgp = fx * m.gp, fgm = fx * m.gm;
    for (int j = 0; j < ng; ++j)
      for (int u = 0; u < nus; ++u) {
        const double kx = g.k[users[u]];
        const double pv = PathIntegral(kx + m.lambda[j], d), qv = CrossIntegral(kx, m.lambda[j], d);
        u_rows.up_a(u, j) = (bgp(u, j) + fgm(u, j)) * pv;
        u_rows.up_b(u, j) = (bgm(u, j) + fgp(u, j)) * qv;
        u_rows.dn_a(u, j) = (fgp(u, j) + bgm(u, j)) * qv;
        u_rows.dn_b(u, j) = (fgm(u, j) + bgp(u, j)) * pv;
      }
  }
  const MatrixXd rx = (u_rows.up_a - u_rows.up_b * m.he) * m.amp_a;  // nus x ng: up_a a + up_b b
  const MatrixXd tx = (u_rows.dn_a - u_rows.dn_b * m.he) * m.amp_a;
  for (int u = 0; u < nus; ++u) {
    const int xn = users[u];
    for (int j = 0; j < ng; ++j) {
      if (g.role[xn] == NodeRole::kViewing) {
        (*r)(xn, grid[j]) = rx(u, j);
        (*t)(xn, grid[j]) = tx(u, j);
      } else {  // incidence: reciprocity, K(g, x) = K(x, g)
        const double ratio = g.w[xn] / g.w[grid[j]];
        (*r)(grid[j], xn) = rx(u, j) * ratio;
        (*t)(grid[j], xn) = tx(u, j) * ratio;
      }
    }
    (*t)(xn, xn) = m.infinite ? 0.0 : std::exp(-g.k[xn] * d);
  }
  return u_rows;
}

// An incident beam to drive the grid field with.
struct Beam {
  int u;  // index into users
  double kappa;
  double weight;
};

// The beams to drive: each incidence node at its own kappa, or, in resonance with a mode (common: opaque
// flakes aligned with the layer have the same extinction per unit depth along every direction, so many
// modes sit at the beam's exponent), at kappa (1 +- delta) off the resonance with weight 1/2 each. The
// response is a smooth (entire) function of kappa, so the mean is exact to O(delta^2). False when no
// delta below 0.05 clears the modes.
bool ChooseBeams(const GeneratorSlab& g, const GridModes& m, const std::vector<int>& incidence,
                 std::vector<Beam>* beams) {
  // Smallest distance of kappa^2 to a mode's lambda^2, relative.
  auto gap = [&](double kappa) {
    double gmin = 1;
    for (int j = 0; j < m.ng; ++j)
      gmin = std::min(gmin, std::abs(m.lambda2[j] - kappa * kappa) / std::max(m.lambda2[j], kappa * kappa));
    return gmin;
  };
  for (int u : incidence) {
    const double kappa = g.k[m.users[u]];
    if (gap(kappa) >= 1e-6) {
      beams->push_back({u, kappa, 1.0});
      continue;
    }
    double dl = 1e-3;
    while (dl < 0.05 && (gap(kappa * (1 + dl)) < 1e-5 || gap(kappa * (1 - dl)) < 1e-5)) dl *= 2;
    if (dl >= 0.05) return false;
    beams->push_back({u, kappa * (1 + dl), 0.5});
    beams->push_back({u, kappa * (1 - dl), 0.5});
  }
  return true;
}

// The grid field each beam drives, integrated along the viewing nodes' paths, into their entries.
// Particular solution for a beam exp(-kappa z) along node `in` (its scattering into the grid is the
// in-column of F and B): u = Y_u exp(-kappa z), v = Y_v exp(-kappa z), with (P Q - kappa^2) s =
// P (f + b) + kappa (f - b) for s = Y_u + Y_v, and Delta = Y_u - Y_v = P^-1 (f - b + kappa s). One column
// per beam; the homogeneous part lets no grid light in at the top or the bottom.
void AddDrivenField(const GeneratorSlab& g, double d, const GridModes& m, const UserRows& rows,
                    const std::vector<int>& viewing, const std::vector<Beam>& beams, MatrixXd* r,
                    MatrixXd* t) {
  const int ng = m.ng, nb = static_cast<int>(beams.size()), nv = static_cast<int>(viewing.size());
  const std::vector<int>& users = m.users;
  MatrixXd fc(ng, nb), bc(ng, nb);
  VectorXd kap(nb), ek(nb);
  for (int col = 0; col < nb; ++col) {
    const int in = users[beams[col].u];
    for (int j = 0; j < ng; ++j) {
      fc(j, col) = g.f(m.grid[j], in);
      bc(j, col) = g.b(m.grid[j], in);
    }
    kap[col] = beams[col].kappa;
    ek[col] = m.infinite ? 0.0 : std::exp(-kap[col] * d);
  }
  MatrixXd modal = m.VInverseTimes(m.p * (fc + bc) + (fc - bc) * kap.asDiagonal());
  for (int col = 0; col < nb; ++col)
    for (int j = 0; j < ng; ++j) modal(j, col) /= m.lambda2[j] - kap[col] * kap[col];
  const MatrixXd s = m.v * modal;
  const MatrixXd delta = m.lu_p.solve(fc - bc + s * kap.asDiagonal());
  const MatrixXd yu = 0.5 * (s + delta), yv = 0.5 * (s - delta);
  const MatrixXd gyv = m.lu_gp.solve(yv) * ek.asDiagonal();
  const MatrixXd ai = m.lu_den.solve(m.gm * m.e.asDiagonal() * gyv - yu);
  const MatrixXd bi = -gyv - m.he * ai;
  MatrixXd bxv(nv, ng), fxv(nv, ng), upa(nv, ng), upb(nv, ng), dna(nv, ng), dnb(nv, ng);
  for (int iv = 0; iv < nv; ++iv) {
    const int u = viewing[iv];
    bxv.row(iv) = rows.bx.row(u);
    fxv.row(iv) = rows.fx.row(u);
    upa.row(iv) = rows.up_a.row(u);
    upb.row(iv) = rows.up_b.row(u);
    dna.row(iv) = rows.dn_a.row(u);
    dnb.row(iv) = rows.dn_b.row(u);
  }
  const MatrixXd r_dir = bxv * yu + fxv * yv, t_dir = fxv * yu + bxv * yv;  // nv x nb
  const MatrixXd r_hom = upa * ai + upb * bi, t_hom = dna * ai + dnb * bi;
  for (int col = 0; col < nb; ++col) {
    const int in = users[beams[col].u];
    for (int iv = 0; iv < nv; ++iv) {
      const int on = users[viewing[iv]];
      const double p0 = PathIntegral(g.k[on] + kap[col], d), q0 = CrossIntegral(kap[col], g.k[on], d);
      (*r)(on, in) += beams[col].weight * (r_dir(iv, col) * p0 + r_hom(iv, col));
      (*t)(on, in) += beams[col].weight * (t_dir(iv, col) * q0 + t_hom(iv, col));
    }
  }
}

// Viewing x incidence entries: direct single scattering plus the grid field the incident beam drives
// (the resonant columns solved off the resonance). False when a resonance cannot be avoided.
bool SetViewingIncidenceBlock(const GeneratorSlab& g, double d, const GridModes& m, const UserRows& rows,
                              MatrixXd* r, MatrixXd* t) {
  const std::vector<int>& users = m.users;
  std::vector<int> viewing, incidence;
  for (int u = 0; u < static_cast<int>(users.size()); ++u)
    (g.role[users[u]] == NodeRole::kViewing ? viewing : incidence).push_back(u);
  if (viewing.empty() || incidence.empty()) return true;
  std::vector<Beam> beams;
  if (!ChooseBeams(g, m, incidence, &beams)) return false;
  AddDrivenField(g, d, m, rows, viewing, beams, r, t);
  // The direct single scattering, at the beam's own kappa.
  for (int u : incidence) {
    const int in = users[u];
    for (int iv = 0; iv < static_cast<int>(viewing.size()); ++iv) {
      const int on = users[viewing[iv]];
      (*r)(on, in) += g.b(on, in) * PathIntegral(g.k[on] + g.k[in], d);
      (*t)(on, in) += g.f(on, in) * CrossIntegral(g.k[in], g.k[on], d);
    }
  }
  return true;
}

}  // namespace

bool SolveSlabExactly(const GeneratorSlab& g, double d, MatrixXd* r_out, MatrixXd* t_out) {
  const int n = static_cast<int>(g.k.size());
  GridModes m;
  for (int x = 0; x < n; ++x) (g.role[x] == NodeRole::kGrid ? m.grid : m.users).push_back(x);
  m.ng = static_cast<int>(m.grid.size());
  if (m.ng == 0) return false;
  m.infinite = std::isinf(d);
  BuildGridGenerator(g, &m);
  if (!SolveEigenproblem(d, &m)) return false;
  FactorBoundaryConditions(d, &m);
  MatrixXd r = MatrixXd::Zero(n, n), t = MatrixXd::Zero(n, n);
  SetGridBlock(m, &r, &t);
  const UserRows rows = SetUserNodeRows(g, d, m, &r, &t);
  if (!SetViewingIncidenceBlock(g, d, m, rows, &r, &t)) return false;
  if (!r.allFinite() || !t.allFinite()) return false;
  *r_out = std::move(r);
  *t_out = std::move(t);
  return true;
}

bool SolveConservativeSlab(const GeneratorSlab& g, double d, MatrixXd* r_out, MatrixXd* t_out) {
  if (std::isinf(d)) return false;  // a semi-infinite medium's R goes as sqrt(eps): not analytic
  // The operators change on the scale eps tau^2 = 1 (the diffusion length of the absorbing medium reaching
  // the thickness), tau the optical thickness along the least attenuated node; keep eps tau^2 small.
  // Not too small either: the diffusion pair of modes +-lambda, lambda ~ sqrt(eps), nearly coincide, and
  // the rounding of the two solves grows as eps falls. Measured on the conservative slabs of
  // EigenSlabTest.ConservativeLayerByExtrapolation (worst energy error over tau = 0.4..37; g++ builds for
  // x86-64 and x86-64-v3, clang for x86-64-v3): c = 1e-10: 8e-9..1.1e-8, 1e-8: 6e-10..1.8e-9, 1e-6:
  // 0.8..1.3e-10 (rounding and truncation balanced), 1e-4: 2e-8 (truncation, O(eps^2)).
  double k_min = std::numeric_limits<double>::infinity();
  for (int i = 0; i < static_cast<int>(g.k.size()); ++i)
    if (g.role[i] == NodeRole::kGrid) k_min = std::min(k_min, g.k[i]);
  const double tau = k_min * d;
  if (!(tau > 0) || !std::isfinite(tau)) return false;
  for (double c : {1e-6, 1e-5}) {
    const double eps = c / std::max(1.0, tau * tau);
    // Below this the two shifted solves are the same problem to rounding (at tau = 1e10, 1 + eps == 1 and
    // the "extrapolation" was the conservative order solved as if it absorbed: UT1 7e-21 for 1e-10).
    if (eps < kMinConservativeShift) continue;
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
