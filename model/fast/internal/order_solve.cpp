#include "model/fast/internal/order_solve.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "model/fast/eigen_slab.h"
#include "model/fast/internal/stack_grid.h"

namespace nacre::fast {
namespace {

// The substrate's operators at order m: the stack below the last layer.
void SubstrateBelow(const StackGrid& sg, int m, bool want_t, StackBelow* st) {
  const int N = sg.N;
  const int num_layers = sg.num_layers;
  const Substrate& sub = *sg.sub;
  const std::vector<double>& W = sg.grid.w;
  const int Lb = num_layers - 1;
  const double nb = sg.n_layer[Lb];
  const std::vector<LayerGrid>& lg = sg.lg;
  st->r_top = MatrixXd::Zero(N, N);
  if (want_t) st->t_down = MatrixXd::Zero(N, N);
  switch (sub.kind) {
    case SubstrateKind::kBlack:
      break;
    case SubstrateKind::kConductor:
      for (int k = 0; k < N; ++k)
        if (lg[Lb].mu[k] > 0) st->r_top(k, k) = sg.SubstrateSpecularAt(lg[Lb].mu[k], nb);
      break;
    case SubstrateKind::kLambertian:
      if (m == 0) {
        const double a = std::clamp(sub.albedo(sg.lambda), 0.0, 1.0);
        for (int i = 0; i < N; ++i)
          for (int k = 0; k < N; ++k)
            if (lg[Lb].mu[i] > 0 && lg[Lb].mu[k] > 0) st->r_top(k, i) = 2 * a * W[i] / (nb * nb);
      }
      break;
    case SubstrateKind::kTransparent: {
      VectorXd ra, rb, t;
      sg.InterfaceOps(Lb, num_layers, &ra, &rb, &t);
      st->r_top.diagonal() = ra;
      if (want_t) st->t_down.diagonal() = t;
      break;
    }
  }
}

// A thick sublayer of layer L (thickness d, extinction kk per node, start s0): exactly in depth from its
// generator's modes at order m, added on *st. False when the modes are not usable (nothing is changed).
bool AddExactSublayer(const StackGrid& sg, int L, const Kernels& km, const Start& s0, const VectorXd& kk,
                      double d, bool want_t, StackBelow* st) {
  const int N = sg.N, ng = sg.ng, n_in = sg.n_in;
  const std::vector<double>& W = sg.grid.w;
  const LayerGrid& g = sg.lg[L];
  const UserNodes users{sg.ng, sg.n_in, sg.n_out};
  const bool semi_infinite = std::isinf(d);
  std::vector<int> live;
  for (int k = 0; k < N; ++k)
    if (g.mu[k] > 0) live.push_back(k);
  const int na = static_cast<int>(live.size());
  GeneratorSlab gen;
  gen.f.resize(na, na);
  gen.b.resize(na, na);
  gen.k.resize(na);
  gen.w.resize(na);
  gen.role.resize(na);
  for (int c = 0; c < na; ++c) {
    const int i = live[c];
    for (int r = 0; r < na; ++r) {
      const int k = live[r];
      gen.f(r, c) = s0.pre(k, i) * km[L][1](k, i);
      gen.b(r, c) = s0.pre(k, i) * km[L][0](k, i);
    }
    gen.k[c] = kk[i];
    gen.w[c] = W[i];
    gen.role[c] = i < ng ? NodeRole::kGrid : i < ng + n_in ? NodeRole::kIncidence : NodeRole::kViewing;
  }
  MatrixXd Rl, Tl;
  if (!(SolveSlabExactly(gen, d, &Rl, &Tl) || SolveConservativeSlab(gen, d, &Rl, &Tl))) return false;
  MatrixXd R, T;
  if (na == N) {  // every node lives here: no remapping
    R = std::move(Rl);
    T = std::move(Tl);
  } else {
    R.setZero(N, N);
    T.setZero(N, N);
    for (int c = 0; c < na; ++c)
      for (int r = 0; r < na; ++r) {
        R(live[r], live[c]) = Rl(r, c);
        T(live[r], live[c]) = Tl(r, c);
      }
  }
  if (semi_infinite) {
    st->r_top = R;
    if (want_t) st->t_down.setZero();
  } else {
    AddSymmetricOnTop(R, T, users, st);
  }
  return true;
}

// A sublayer of layer L (thickness d) from the thin start s0 of thickness d0 = d / 2^nd with single
// scattering at order m, then doubling, added on *st.
void AddDoubledSublayer(const StackGrid& sg, int L, int m, const Kernels& km, const Start& s0, double d,
                        bool want_t, StackBelow* st) {
  const int N = sg.N;
  const std::vector<double>& W = sg.grid.w;
  const LayerGrid& g = sg.lg[L];
  const UserNodes users{sg.ng, sg.n_in, sg.n_out};
  const int nd = s0.nd;
  const bool semi_infinite = std::isinf(d);
  MatrixXd R = s0.pr.cwiseProduct(km[L][0]);
  MatrixXd T = s0.pt.cwiseProduct(km[L][1]);
  T.diagonal() += s0.e;
  // The m = 0 order of a medium that does not absorb (to 1e-12 of its extinction at every node) is
  // conservative: its energy is kept exact through the doublings, and its diffusion mode lets a thick
  // one be extrapolated (adding.h).
  bool conservative = m == 0;
  VectorXd w_live = VectorXd::Zero(N);
  for (int k = 0; k < N && conservative; ++k) {
    if (g.mu[k] <= 0) continue;
    conservative = g.sigt[k] - g.sigs[k] <= 1e-12 * g.sigt[k];
    w_live[k] = W[k];
  }
  DiffusionTail tail;
  double thick = s0.d0;
  auto double_once = [&] {
    DoubleSymmetric(&R, &T);
    if (conservative) ConserveEnergy(w_live, &R, &T);
    thick *= 2;
  };
  if (semi_infinite) {
    for (int it = 0; it < 200; ++it) {
      double_once();
      if (T.cwiseAbs().maxCoeff() < 1e-13) break;
      if (conservative && tail.Observe(R, T, thick)) {
        tail.Extrapolate(d, &R, &T);
        break;
      }
    }
    st->r_top = R;
    if (want_t) st->t_down.setZero();
    return;
  }
  // Once the doubled sublayer transmits nothing (every entry below 1e-16 of the unscattered
  // beam), further doublings leave R unchanged to rounding and T below that: stop there.
  for (int it = 0; it < nd; ++it) {
    double_once();
    if (T.cwiseAbs().maxCoeff() < 1e-16) {
      T.setZero();
      break;
    }
    if (conservative && it + 1 < nd && tail.Observe(R, T, thick)) {
      tail.Extrapolate(d, &R, &T);
      break;
    }
  }
  AddSymmetricOnTop(R, T, users, st);
}

}  // namespace

void SolveOrder(const StackGrid& sg, int m, const Kernels& km, const std::vector<char>& azimuth_free,
                const OrderSolveOptions& opt, std::vector<char>* exact_depth_out, StackBelow* st) {
  std::vector<char>& exact_depth = *exact_depth_out;
  std::fill(exact_depth.begin(), exact_depth.end(), 0);
  const int N = sg.N;
  const int num_layers = sg.num_layers;
  const bool want_t = opt.want_t;
  const UserNodes users{sg.ng, sg.n_in, sg.n_out};
  SubstrateBelow(sg, m, want_t, st);
  for (int L = num_layers - 1; L >= 0; --L) {
    const LayerOptics& lo = (*sg.optics)[L];
    const LayerGrid& g = sg.lg[L];
    const auto& subs = (*sg.layers)[L].sublayers;
    for (int q = static_cast<int>(subs.size()) - 1; q >= 0; --q) {
      const double d = subs[q].thickness_um, sc = subs[q].scale;
      VectorXd kk(N);
      for (int k = 0; k < N; ++k) kk[k] = g.mu[k] > 0 ? sc * g.sigt_grid[k] / g.mu[k] : 0;
      const bool scat = lo.scatters() && sc > 0 && !(m > 0 && azimuth_free[L]);
      if (!scat) {
        // Its unscattered beam is the plain exponential (no thin start), as for an exact sublayer.
        if (lo.scatters()) exact_depth[sg.index->first[L] + q] = 1;
        if (std::isinf(d)) {
          st->r_top.setZero();
          if (want_t) st->t_down.setZero();
          continue;
        }
        VectorXd e(N);
        for (int k = 0; k < N; ++k) e[k] = g.mu[k] > 0 ? std::exp(-kk[k] * d) : 0;
        st->r_top = e.asDiagonal() * st->r_top * e.asDiagonal();
        if (want_t) st->t_down = st->t_down * e.asDiagonal();
        continue;
      }
      const int qf = sg.index->first[L] + q;
      const bool eligible = opt.exact_thick_sublayers && sg.starts_fine[qf].e.size() > 0;
      const Start& s0 = eligible ? sg.starts_fine[qf] : sg.starts[qf];
      // A thick sublayer: exactly in depth from its generator's modes, when usable.
      if (eligible && AddExactSublayer(sg, L, km, s0, kk, d, want_t, st)) {
        exact_depth[qf] = 1;
        continue;
      }
      // Thin sublayer of thickness d0 = d / 2^nd with single scattering, then doubling.
      if (eligible) exact_depth[qf] = 2;
      AddDoubledSublayer(sg, L, m, km, s0, d, want_t, st);
    }
    // Interface above this layer.
    VectorXd ra, rb, t;
    sg.InterfaceOps(L - 1, L, &ra, &rb, &t);
    // Two layers of the same index, holding the same directions, meet without an interface.
    bool same_medium = L > 0 && sg.n_layer[L - 1] == sg.n_layer[L];
    for (int k = 0; same_medium && k < N; ++k) same_medium = (sg.lg[L - 1].mu[k] > 0) == (sg.lg[L].mu[k] > 0);
    if (!same_medium) AddInterfaceOnTop(ra, rb, t, users, st);
  }
}

}  // namespace nacre::fast
