#include "model/fast/fast_model.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <complex>
#include <limits>
#include <thread>

#include "base/check.h"
#include "base/threads.h"
#include "model/fast/adding.h"
#include "model/fast/internal/doubling_start.h"
#include "model/fast/internal/grid_single_scattering.h"
#include "model/fast/internal/kernel_fourier.h"
#include "model/fast/internal/kernel_samples.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/order_solve.h"
#include "model/fast/internal/order_zero_totals.h"
#include "model/fast/internal/polar_nodes.h"
#include "model/fast/internal/shadow_hiding.h"
#include "model/fast/internal/specular_env.h"
#include "model/fast/internal/stack_grid.h"
#include "model/fast/path_integrals.h"
#include "model/fast/quadrature.h"
#include "model/optics/fresnel.h"
#include "model/optics/materials.h"
#include "model/optics/thin_film.h"
#include "model/paint/flake_optics.h"

namespace nacre::fast {
namespace {

constexpr double kTwoPi = 2 * kPi;
// Sublayers whose doubling would take at least this many steps are solved exactly in depth instead
// (SolveSlabExactly costs about as much as four doublings).
constexpr int kMinDoublingsForExact = 5;
// The grid holds a flake lobe of spread sigma (degrees) with ceil(kLobeNodeDegrees / sigma) escape nodes
// (refine_for_narrow_lobes; measured in docs/benchmarks/fast.md §3c).
constexpr double kLobeNodeDegrees = 30;
// FastModel::Impl::polar_ok.
constexpr double kMinPolarIndex = 1.1;

// ---------------------------------------------------------------------------------------------------
}  // namespace

// ---------------------------------------------------------------------------------------------------
struct FastModel::Impl {
  const Paint* paint = nullptr;
  const FastModelOptions* opt = nullptr;
  std::vector<LayerSpec> layers;
  std::vector<std::vector<FlakeOptics>> flake_optics;  // per layer, flakes with pvc > 0
  bool any_flakes = false;                             // any layer has a flake with pvc > 0
  // Per layer, flakes with pvc > 0: the (layer, flake) of the first flake with the same optics (the same
  // stack or mirror in the same binder), whose table at a wavelength this one reuses; itself if none.
  std::vector<std::vector<std::pair<int, int>>> same_optics;
  // Per layer, flakes with pvc > 0: the orientation distribution, real [0] and as the grid holds it [1].
  std::vector<std::vector<std::array<Orientation, 2>>> orientations;
  StackIndex index;
  double grid_sigma_min_rad = 0;
  // Whether a batch of many directions may take its remainder from polar nodes: every layer's index is at
  // least kMinPolarIndex at every wavelength. Inside a medium of index near 1 a direction of air near
  // grazing runs near the layer's plane, where the remainder is not analytic (a slab without a top
  // interface has H(mu_i) H(mu_o) / (mu_i + mu_o), singular at the grazing corner), and the interpolation
  // fails (3 % at index 1; 4e-4 at 1.1: FastModelTest.ManyDirectionsAgreeWithTheirOwnNodes).
  bool polar_ok = false;

  // Everything a solve keeps per wavelength.
  struct PerLambda {
    std::vector<LayerOptics> optics;
    std::vector<MatrixXd> ms;       // smooth remainder per Fourier order, (n_out x n_in)
    std::vector<double> mu_user;    // per user node (in copies, then out copies), per layer: [u * L + l]
    std::vector<double> sigt_user;  // true sigma_t at scale 1, same layout
    std::vector<SpecularEnv> env;   // per user node, true extinction
    MatrixXd grid_r0;               // totals: m = 0 reflection, transfer form (grid + user)
    MatrixXd grid_t0;
    VectorXd w;
    int num_escape = 0, num_grid = 0;
    std::vector<double> s;
    double n_sub = 1;
    std::complex<double> substrate_eta;  // a conductor substrate's index at this wavelength
    double lambertian_albedo = 0;        // a lambertian substrate's albedo at this wavelength, else 0
    int orders = 0;
  };
  struct Solve {
    std::vector<double> in_s, out_s;
    bool totals = false;
    // > 0: the user nodes are the polar_nodes PolarNodes as incidence and as viewing directions, and the
    // Fourier series stops only when every node pair has converged relative to its own value
    // (EvalOnPolarNodes interpolates between them).
    int polar_nodes = 0;
    std::vector<PerLambda> per_lambda;
    bool shared_geometry = false;
    std::mutex geom_mutex;
    std::vector<std::shared_ptr<const LayerGeom>> geom;
  };

  mutable std::mutex cache_mutex;
  mutable std::vector<std::shared_ptr<const Solve>> cache;
  mutable std::vector<int> last_orders;  // per wavelength

  std::shared_ptr<const Solve> GetSolve(const std::vector<double>& in_s, const std::vector<double>& out_s,
                                        bool totals, int polar_nodes = 0) const;
  void SolveLambda(Solve* solve, size_t l) const;
  // The stages of SolveLambda (one wavelength).
  void BeginLambda(const Solve& solve, size_t l, StackGrid* sg, PerLambda* out) const;
  void LayerOpticsAt(double lambda, const std::vector<double>& n_layer,
                     std::vector<LayerOptics>* optics) const;
  void SampleLayers(Solve* solve, StackGrid* sg) const;
  void RenormaliseLayers(const KernelFourier& fourier, StackGrid* sg) const;
  void UserNodeData(const StackGrid& sg, PerLambda* out) const;
  void MakeStarts(StackGrid* sg) const;
  void SolveFourierSeries(const Solve& solve, size_t l, const StackGrid& sg, OrderKernels* kernels,
                          PerLambda* out) const;
  // The correlated paths' compensation of the remainder, per user node (see the definition).
  void PhantomCompensation(const StackGrid& sg, const PerLambda& out, const Kernels& km, const StackBelow& st,
                           const std::vector<char>& exact_depth, std::vector<double>* y_node) const;
  void EvalQueries(std::span<const Query> queries, std::span<double> single, std::span<double> rest) const;
  // Many directions at linear cost: the remainder from one solve on polar nodes, interpolated; the exact
  // single scattering at every direction.
  void EvalOnPolarNodes(std::span<const Query> queries, std::span<double> single,
                        std::span<double> rest) const;
  // The exact single scattering of query q at one wavelength, given both directions' cosines in every
  // layer (mu_i[L], mu_o[L]) and their specular environments with the true extinction.
  double ExactSingle(const PerLambda& pl, const Query& q, const double* mu_i, const double* mu_o,
                     const SpecularEnv& ei, const SpecularEnv& eo) const;
  // Correlated paths (FastModelOptions::correlated_paths) of the light a lambertian substrate reflects
  // without scattering on either way: the part the flakes' shared blockers add to the independent paths'
  // value, which the grid's remainder holds.
  double SubstrateHotSpot(const PerLambda& pl, const Query& q, const double* mu_i, const double* mu_o,
                          const SpecularEnv& ei, const SpecularEnv& eo) const;
  // The light a lambertian substrate returns from ei's direction into eo's without scattering on either
  // way, as independent paths give it: albedo / (pi n^2) a_i a_o at the substrate (0 without a lambertian
  // substrate or when a semi-infinite layer hides it). The correlated paths multiply it by e^E - 1.
  double SubstrateDirect(const PerLambda& pl, const SpecularEnv& ei, const SpecularEnv& eo) const;
};

namespace {

// Correlated paths (shadow_hiding.h): a flake's weight (1 - T_i)(1 - T_o) c as a blocker of two ways of
// cosines mu_i and mu_o in its binder, and the blockers a sublayer of concentration scale `scale` puts on
// them, one per flake (that weight times scale, and the diameter).
double SharedWeight(const LayerOptics::FlakeData& f, double mu_i, double mu_o) {
  return std::clamp(1 - f.table.TAt(mu_i), 0.0, 1.0) * std::clamp(1 - f.table.TAt(mu_o), 0.0, 1.0) * f.c;
}
void SharedBlockersOf(const LayerOptics& lo, double mu_i, double mu_o, double scale,
                      std::vector<SharedBlockers>* out) {
  out->clear();
  for (const auto& f : lo.flakes) out->push_back({SharedWeight(f, mu_i, mu_o) * scale, f.diameter_um});
}

// The exponent E of the flakes shared by two rays that meet at the substrate, through every layer from the
// substrate up: in layer L the rays part by separation(L) per unit height, flake f of the layer weighs
// weight(L, f) (its SharedWeight at the two rays' cosines there), and the separation accumulates from layer
// to layer.
template <typename Separation, typename Weight>
double SharedFromSubstrate(const std::vector<LayerOptics>& optics, const std::vector<LayerSpec>& layers,
                           Separation separation, Weight weight) {
  double e = 0, s = 0;
  for (int L = static_cast<int>(layers.size()) - 1; L >= 0; --L) {
    const double d = separation(L);
    const auto& subs = layers[L].sublayers;
    for (auto sl = subs.rbegin(); sl != subs.rend(); ++sl) {
      for (size_t f = 0; f < optics[L].flakes.size(); ++f)
        e += weight(L, f) * sl->scale *
             SharedDepthFrom(s, sl->thickness_um, d, optics[L].flakes[f].diameter_um);
      s += sl->thickness_um * d;
    }
  }
  return e;
}

// The media of one wavelength and the indices that cut its direction grid (quadrature.h).
struct GridMedia {
  std::vector<double> n_layer;  // binder index per layer
  double n_cap = 1;             // the largest index of a layer that scatters (at least 1)
  std::vector<double> cuts;     // for MakeDirectionGrid
};

// Directions above n_cap cannot be reached from air or from any scattering event; leaving them out also
// avoids undriven directions trapped between two total internal reflections in clear layers (a singular
// adding step). The grid is cut at n_cap and at the index of every layer (and transparent substrate) below
// it, or, when cut_layers is not empty (FastModelOptions::grid_cut_layers), of the ones it marks.
GridMedia GridMediaAt(const Paint& paint, double lambda, const std::vector<bool>& cut_layers) {
  const int num_layers = static_cast<int>(paint.layers.size());
  const Substrate& sub = paint.substrate;
  GridMedia m;
  m.n_layer.resize(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const Layer& layer = paint.layers[L];
    m.n_layer[L] = layer.binder.n(lambda);
    bool scat = !layer.flakes.empty();
    for (const Pigment& p : layer.pigments) scat = scat || (p.pvc > 0 && p.scattering_per_um.MaxValue() > 0);
    if (L == num_layers - 1 && sub.kind == SubstrateKind::kLambertian) scat = true;
    if (scat) m.n_cap = std::max(m.n_cap, m.n_layer[L]);
  }
  const bool all = cut_layers.empty();
  for (int L = 0; L < num_layers; ++L)
    if ((all || cut_layers[L]) && m.n_layer[L] <= m.n_cap) m.cuts.push_back(m.n_layer[L]);
  m.cuts.push_back(m.n_cap);
  if (sub.kind == SubstrateKind::kTransparent && (all || cut_layers[num_layers]) && sub.n < m.n_cap)
    m.cuts.push_back(sub.n);
  return m;
}

// Finds a cached solve whose node sets contain every s (within 1e-14).
bool Contains(const std::vector<double>& set, double s) {
  for (double v : set)
    if (std::abs(v - s) <= 1e-14) return true;
  return false;
}
int IndexOf(const std::vector<double>& set, double s) {
  for (size_t i = 0; i < set.size(); ++i)
    if (std::abs(set[i] - s) <= 1e-14) return static_cast<int>(i);
  return -1;
}

double SnellS(const Vector3& w) { return std::min(1.0, std::sqrt(w.x() * w.x() + w.y() * w.y())); }

// The worker count for `n` independent items: the option (0 = all hardware threads), at most n.
int WorkersFor(int threads_option, size_t n) {
  return static_cast<int>(
      std::min<size_t>(static_cast<size_t>(ThreadCount(threads_option)), std::max<size_t>(n, 1)));
}

// fn(i) for every i in [0, n) on `workers` threads (on the calling thread alone if workers <= 1), each
// thread taking the next index when it finishes one.
template <typename Fn>
void ForEachIndex(int workers, size_t n, const Fn& fn) {
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < workers; ++t)
    pool.emplace_back([&] {
      for (size_t i = next++; i < n; i = next++) fn(i);
    });
  for (auto& th : pool) th.join();
}

}  // namespace

std::shared_ptr<const FastModel::Impl::Solve> FastModel::Impl::GetSolve(const std::vector<double>& in_s,
                                                                        const std::vector<double>& out_s,
                                                                        bool totals, int polar_nodes) const {
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    for (const auto& c : cache) {
      if (c->totals != totals || c->polar_nodes != polar_nodes) continue;
      bool ok = true;
      for (double s : in_s) ok = ok && Contains(c->in_s, s);
      for (double s : out_s) ok = ok && Contains(c->out_s, s);
      if (ok) return c;
    }
  }
  auto solve = std::make_shared<Solve>();
  solve->in_s = in_s;
  solve->out_s = out_s;
  solve->totals = totals;
  solve->polar_nodes = polar_nodes;
  solve->shared_geometry = true;
  for (const Layer& layer : paint->layers)
    solve->shared_geometry =
        solve->shared_geometry && layer.binder.cauchy_b_um2 == 0 && layer.binder.cauchy_c_um4 == 0;
  solve->geom.resize(paint->layers.size());
  const size_t nw = opt->wavelengths.size();
  solve->per_lambda.resize(nw);
  std::mutex progress_mutex;
  size_t solved = 0;
  ForEachIndex(WorkersFor(opt->threads, nw), nw, [&](size_t l) {
    SolveLambda(solve.get(), l);
    if (!opt->solve_progress) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    opt->solve_progress(++solved, nw);
  });
  std::lock_guard<std::mutex> lock(cache_mutex);
  last_orders.clear();
  for (const auto& p : solve->per_lambda) last_orders.push_back(p.orders);
  if (cache.size() >= 32) cache.erase(cache.begin());
  cache.push_back(solve);
  return solve;
}

// One wavelength's solve, as the sequence of its stages: the grid and the layers' optics, the kernels
// sampled on the grid, their order 0 renormalised, the doubling starts, then every Fourier order (only
// order 0 for totals).
void FastModel::Impl::SolveLambda(Solve* solve, size_t l) const {
  PerLambda& out = solve->per_lambda[l];
  StackGrid sg;
  BeginLambda(*solve, l, &sg, &out);
  SampleLayers(solve, &sg);
  const int nphi = opt->azimuth_samples;
  const KernelFourier fourier{sg.N, nphi / 2 + 1, nphi};
  RenormaliseLayers(fourier, &sg);
  UserNodeData(sg, &out);
  MakeStarts(&sg);
  out.env.clear();
  for (int u = 0; u < sg.nu; ++u) out.env.push_back(sg.MakeEnv(sg.ng + u, false, {}));
  OrderKernels kernels(fourier, out.optics, sg.lg, sg.k0);
  if (solve->totals) {
    // Order 0 of the whole stack, with the transmission into a transparent substrate.
    const bool want_t = paint->substrate.kind == SubstrateKind::kTransparent;
    std::vector<char> exact_depth(sg.num_sub, 0);
    StackBelow st;
    SolveOrder(sg, 0, kernels.Of(0), kernels.azimuth_free(), {want_t, opt->exact_thick_sublayers},
               &exact_depth, &st);
    out.grid_r0 = st.r_top;
    out.grid_t0 = want_t ? st.t_down : MatrixXd();
    out.orders = 1;
    return;
  }
  SolveFourierSeries(*solve, l, sg, &kernels, &out);
}

// The media and the direction grid of wavelength l (the grid's nodes, then the request's user nodes), the
// substrate at that wavelength, and the layers' optics; into *sg and the per-wavelength record *out.
void FastModel::Impl::BeginLambda(const Solve& solve, size_t l, StackGrid* sg, PerLambda* out_p) const {
  const FastModelOptions& o = *opt;
  const double lambda = o.wavelengths[l];
  PerLambda& out = *out_p;
  const int num_layers = static_cast<int>(paint->layers.size());
  const Substrate& sub = paint->substrate;

  // Media and the direction grid.
  const GridMedia media = GridMediaAt(*paint, lambda, o.grid_cut_layers);
  sg->layers = &layers;
  sg->index = &index;
  sg->sub = &sub;
  sg->lambda = lambda;
  sg->num_layers = num_layers;
  sg->num_sub = static_cast<int>(index.layer_of.size());
  sg->n_layer = media.n_layer;
  sg->grid = MakeDirectionGrid(media.cuts, o.escape_nodes, o.trapped_nodes);
  DirectionGrid& grid = sg->grid;
  sg->n_in = static_cast<int>(solve.in_s.size());
  sg->n_out = static_cast<int>(solve.out_s.size());
  for (double s : solve.in_s) grid.AddUserNode(s);
  for (double s : solve.out_s) grid.AddUserNode(s);
  sg->N = grid.size();
  sg->ng = grid.num_grid;
  sg->nu = sg->n_in + sg->n_out;
  Eigen::Map<const VectorXd> W(grid.w.data(), sg->N);
  out.w = W;
  out.s = grid.s;
  out.num_escape = grid.num_escape;
  out.num_grid = sg->ng;
  out.n_sub = sub.n;
  if (sub.kind == SubstrateKind::kLambertian)
    out.lambertian_albedo = std::clamp(sub.albedo(lambda), 0.0, 1.0);
  if (sub.kind == SubstrateKind::kConductor) out.substrate_eta = FindMaterial(sub.material)->Index(lambda);
  sg->substrate_eta = out.substrate_eta;

  LayerOpticsAt(lambda, sg->n_layer, &out.optics);
  sg->optics = &out.optics;
}

// Every layer's optics at wavelength lambda (binder index n_layer per layer): the pigments' absorption
// and scattering, the flakes' tables (shared between flakes of the same optics).
void FastModel::Impl::LayerOpticsAt(double lambda, const std::vector<double>& n_layer,
                                    std::vector<LayerOptics>* optics) const {
  const FastModelOptions& o = *opt;
  const int num_layers = static_cast<int>(paint->layers.size());
  optics->resize(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const Layer& layer = paint->layers[L];
    LayerOptics& lo = (*optics)[L];
    lo.n = n_layer[L];
    lo.kernel_scale = o.scattering_scale;
    for (const Pigment& p : layer.pigments) {
      lo.sigma_a += p.pvc * std::max(0.0, p.absorption_per_um(lambda));
      // Membership must not depend on the wavelength (the kernel geometry is shared between them).
      const double ss = p.pvc * std::max(0.0, p.scattering_per_um(lambda));
      if (p.pvc > 0 && p.scattering_per_um.MaxValue() > 0)
        lo.hg.emplace_back(ss, std::clamp(p.g, -kMaxAbsHgG, kMaxAbsHgG));
    }
    size_t fi = 0;
    for (const Flake& f : layer.flakes) {
      if (!(f.pvc > 0)) continue;
      LayerOptics::FlakeData fo;
      fo.c = f.AreaConcentrationPerUm();
      fo.diameter_um = SharedDiameter(f.diameter_um, f.diameter_sigma_um);
      fo.d_true = &orientations[L][fi][0];
      fo.d_grid = &orientations[L][fi][1];
      const auto [Ls, fs] = same_optics[L][fi];
      fo.table = (Ls == L && fs == static_cast<int>(fi)) ? MakeFlakeTable(flake_optics[L][fi], lambda)
                                                         : (*optics)[Ls].flakes[fs].table;
      ++fi;
      lo.flakes.push_back(std::move(fo));
    }
  }
}

// Per layer: the nodes alive in it (LiveNodes), their cosines, true coefficients and kernel samples
// (kernel_samples.h), the geometry shared between wavelengths when no binder is dispersive.
void FastModel::Impl::SampleLayers(Solve* solve, StackGrid* sg) const {
  const std::vector<std::vector<char>> alive = LiveNodes(*paint, sg->grid, sg->n_layer);
  sg->lg.resize(sg->num_layers);
  for (int L = 0; L < sg->num_layers; ++L)
    SampleLayer((*sg->optics)[L], alive[L], sg->grid, opt->azimuth_samples,
                solve->shared_geometry ? &solve->geom_mutex : nullptr, &solve->geom[L], &sg->lg[L]);
}

// Order 0 kernels of every scattering layer, renormalised (RenormaliseOrderZero).
void FastModel::Impl::RenormaliseLayers(const KernelFourier& fourier, StackGrid* sg) const {
  sg->k0.resize(sg->num_layers);
  for (int L = 0; L < sg->num_layers; ++L) {
    const LayerOptics& lo = (*sg->optics)[L];
    if (!lo.scatters()) continue;
    sg->k0[L] = RenormaliseOrderZero(fourier, lo, sg->grid.w, sg->ng, &sg->lg[L]);
  }
}

// User-node data for the exact single scattering and the grid's own single scattering.
void FastModel::Impl::UserNodeData(const StackGrid& sg, PerLambda* out) const {
  const int num_layers = sg.num_layers, nu = sg.nu, ng = sg.ng;
  out->mu_user.assign(static_cast<size_t>(nu) * num_layers, 0);
  out->sigt_user.assign(static_cast<size_t>(nu) * num_layers, 0);
  for (int u = 0; u < nu; ++u)
    for (int L = 0; L < num_layers; ++L) {
      out->mu_user[u * num_layers + L] = sg.lg[L].mu[ng + u];
      out->sigt_user[u * num_layers + L] = sg.lg[L].sigt[ng + u];
    }
}

// The start of the doubling of every flattened sublayer (doubling_start.h): the finer start as well
// where the sublayer is meant to be solved exactly in depth.
void FastModel::Impl::MakeStarts(StackGrid* sg) const {
  const FastModelOptions& o = *opt;
  sg->starts.assign(sg->num_sub, Start());
  sg->starts_fine.assign(sg->num_sub, Start());
  for (int q = 0; q < sg->num_sub; ++q) {
    const int L = index.layer_of[q];
    const Sublayer& sl = layers[L].sublayers[q - index.first[L]];
    auto thin_start = [&](double tau0, Start* s0, bool size_only) {
      ThinStart(sg->lg[L], (*sg->optics)[L], sg->k0[L], sg->grid.w, sg->ng, sl, tau0, s0, size_only);
    };
    thin_start(o.sublayer_optical_depth, &sg->starts[q], true);
    if (o.exact_thick_sublayers && (std::isinf(sl.thickness_um) || sg->starts[q].nd >= kMinDoublingsForExact))
      thin_start(o.sublayer_optical_depth / 64, &sg->starts_fine[q], false);
    else
      thin_start(o.sublayer_optical_depth, &sg->starts[q], false);
  }
}

// The Fourier series of the smooth remainder at wavelength l: per order, the grid's reflection at the user
// pairs minus its own single scattering, until two consecutive orders change nothing (or the fixed
// count); with the correlated paths' compensation of the remainder (PhantomCompensation).
void FastModel::Impl::SolveFourierSeries(const Solve& solve, size_t l, const StackGrid& sg,
                                         OrderKernels* kernels, PerLambda* out_p) const {
  const FastModelOptions& o = *opt;
  PerLambda& out = *out_p;
  const int ng = sg.ng, n_in = sg.n_in, n_out = sg.n_out;
  const std::vector<double>& W = sg.grid.w;
  const OrderSolveOptions order_opt{false, o.exact_thick_sublayers};
  // Sublayers that the last SolveOrder solved exactly in depth rather than by doubling.
  std::vector<char> exact_depth(sg.num_sub, 0);
  GridSingleScattering grid_single(sg, o.exact_single_scattering);
  std::vector<double> y_node(sg.nu, 0.0);
  const bool compensate = o.correlated_paths && o.exact_single_scattering && any_flakes && !solve.totals;

  out.ms.clear();
  double scale = 0;
  MatrixXd pair_scale;
  int quiet = 0;
  const bool fixed_orders = !o.fourier_orders.empty();
  const int orders = fixed_orders ? o.fourier_orders[l] : o.max_fourier_orders;
  for (int m = 0; m < orders; ++m) {
    StackBelow st;
    const Kernels km = kernels->Of(m);
    SolveOrder(sg, m, km, kernels->azimuth_free(), order_opt, &exact_depth, &st);
    MatrixXd f(n_out, n_in);
    for (int a = 0; a < n_in; ++a)
      for (int b = 0; b < n_out; ++b) f(b, a) = st.r_top(ng + n_in + b, ng + a) / (kTwoPi * W[ng + a]);
    if (m == 0) scale = f.cwiseAbs().maxCoeff();
    if (m == 0 && solve.polar_nodes > 0) {
      // Each node pair converges relative to its own value (down to 1e-3 of the largest): the nodes span
      // the whole hemisphere, and grazing values are orders of magnitude below normal ones.
      pair_scale = f.cwiseAbs().cwiseMax(std::max(1e-3 * scale, 1e-300));
    }
    if (m == 0 && compensate) PhantomCompensation(sg, out, km, st, exact_depth, &y_node);
    f -= grid_single.Of(km, exact_depth);
    const double change = (m == 0 ? 1 : 2) * f.cwiseAbs().maxCoeff();
    const bool converged =
        solve.polar_nodes > 0
            ? ((m == 0 ? 1 : 2) * f.cwiseAbs().cwiseQuotient(pair_scale).maxCoeff() <= o.fourier_tolerance)
            : change <= o.fourier_tolerance * scale;
    out.ms.push_back(std::move(f));
    if (m > 0 && !fixed_orders) {
      quiet = converged ? quiet + 1 : 0;
      if (quiet >= 2) break;
    }
  }
  if (compensate) {
    for (MatrixXd& f : out.ms)
      for (int a = 0; a < n_in; ++a)
        for (int b = 0; b < n_out; ++b) f(b, a) *= (1 - y_node[n_in + b]) * (1 - y_node[a]);
  }
  out.orders = static_cast<int>(out.ms.size());
}

// Correlated paths (ExactSingle): the light that the shared blockers let out after one event is light
// that the grid's independent paths sent on to further events, off blockers that are not there; it is
// taken from the remainder (docs/model.md section 1, "Correlated paths"). Per user node u, over the
// escape nodes at order 0: Phi, the energy the correlation adds to the light scattered once (the grid's
// own single scattering times the correlated-to-independent ratio of its depth integral in the plane of
// the flake lobe, and the substrate's direct return averaged over the azimuth), R1 the grid's single
// scattering, Rest = r_sce - R1, and q = Rest / (Rest + absorbed), the part of the light that enters and
// is not scattered out at once that escapes later (1 without absorption). Then y_u = q Phi / (2 Rest),
// and every order of the remainder is scaled by (1 - y_o)(1 - y_i): reciprocal, and to first order in y
// it removes Phi q from the light leaving each incidence.
// Fills y_node (per user node) at order 0 (kernels km, stack st, exact_depth of that order).
void FastModel::Impl::PhantomCompensation(const StackGrid& sg, const PerLambda& out, const Kernels& km,
                                          const StackBelow& st, const std::vector<char>& exact_depth,
                                          std::vector<double>* y_node) const {
  const DirectionGrid& grid = sg.grid;
  const int N = sg.N, ng = sg.ng, n_in = sg.n_in, nu = sg.nu, num_layers = sg.num_layers;
  const std::vector<double>& W = grid.w;
  const std::vector<LayerGrid>& lg = sg.lg;
  const int ne = grid.num_escape;
  std::vector<SpecularEnv> env(N);
  for (int k = 0; k < ne; ++k) env[k] = sg.MakeEnv(k, true, exact_depth);
  for (int u = 0; u < nu; ++u) env[ng + u] = sg.MakeEnv(ng + u, true, exact_depth);
  std::vector<SharedBlockers> blockers;
  // 1 - T of every flake along every node used here, per layer: [L][f * N + node] (the substrate term
  // below asks for them at every azimuth).
  std::vector<std::vector<double>> opaque(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const LayerOptics& lo = out.optics[L];
    opaque[L].assign(lo.flakes.size() * static_cast<size_t>(N), 0.0);
    for (size_t f = 0; f < lo.flakes.size(); ++f)
      for (int node = 0; node < N; ++node)
        if (node < ne || node >= ng)
          opaque[L][f * N + node] = std::clamp(1 - lo.flakes[f].table.TAt(lg[L].mu[node]), 0.0, 1.0);
  }
  for (int u = 0; u < nu; ++u) {
    const int i = ng + u;
    // The solve drives the incidence copies (columns of r_top) and reads the viewing copies (rows); by
    // reciprocity either gives a node's directional-hemispherical reflectance.
    double r_sce = 0;
    if (u < n_in) {
      for (int k = 0; k < ne; ++k) r_sce += st.r_top(k, i) * W[k];
      r_sce /= W[i];
    } else {
      for (int k = 0; k < ne; ++k) r_sce += st.r_top(i, k);
    }
    const double r_spec = st.r_top(i, i);
    double r1 = 0, phi = 0;
    const SpecularEnv& ei = env[i];
    for (int k = 0; k < ne; ++k) {
      const SpecularEnv& ek = env[k];
      double ss = 0, extra = 0;
      for (int L = 0; L < num_layers; ++L) {
        const LayerOptics& lo = out.optics[L];
        if (!lo.scatters() || km[L][0].size() == 0) continue;
        const LayerGrid& g = lg[L];
        if (!(g.mu[i] > 0 && g.mu[k] > 0)) continue;
        const double scale = g.alpha[i] * g.alpha[k] / (lo.n * lo.n * g.mu[i] * g.mu[k]);
        // The flake lobe's plane: the way out on the far side of the normal from the way in.
        const double sep = grid.s[i] / (lo.n * g.mu[i]) + grid.s[k] / (lo.n * g.mu[k]);
        double acc_r = 0, acc_t = 0, acc_corr = 0, depth = 0;
        for (int q = index.first[L]; q < index.first[L] + static_cast<int>(layers[L].sublayers.size()); ++q) {
          const Sublayer& sl = layers[L].sublayers[q - index.first[L]];
          const double z0 = depth;
          depth += sl.thickness_um;
          if (sl.scale <= 0) continue;
          const double P = PathIntegral(ei.k[q] + ek.k[q], sl.thickness_um);
          const double Q = CrossIntegral(ei.k[q], ek.k[q], sl.thickness_um);
          SharedBlockersOf(lo, g.mu[i], g.mu[k], sl.scale, &blockers);
          const double Pc = CorrelatedPathIntegral(ei.k[q] + ek.k[q], z0, sl.thickness_um, sep, blockers);
          acc_r += sl.scale * (ei.a_down[q] * ek.a_down[q] + ei.a_up[q] * ek.a_up[q]) * P;
          acc_t += sl.scale * (ei.a_down[q] * ek.a_up[q] + ei.a_up[q] * ek.a_down[q]) * Q;
          acc_corr += sl.scale * ei.a_down[q] * ek.a_down[q] * (Pc - P);
        }
        ss += (km[L][0](k, i) * acc_r + km[L][1](k, i) * acc_t) * scale;
        extra += km[L][0](k, i) * acc_corr * scale;
      }
      // The substrate's direct return (SubstrateHotSpot), averaged over the azimuth between the two.
      const double direct = SubstrateDirect(out, ei, ek);
      constexpr int kAzimuths = 4;
      double mean = 0;
      for (int j = 0; j < kAzimuths && direct > 0; ++j) {
        const double c = std::cos(kPi * (j + 0.5) / kAzimuths);
        auto separation = [&](int L) {
          const double ti = grid.s[i] / (out.optics[L].n * lg[L].mu[i]),
                       tk = grid.s[k] / (out.optics[L].n * lg[L].mu[k]);
          return std::sqrt(std::max(0.0, ti * ti + tk * tk - 2 * ti * tk * c));
        };
        const double e = SharedFromSubstrate(out.optics, layers, separation, [&](int L, size_t f) {
          return opaque[L][f * N + i] * opaque[L][f * N + k] * out.optics[L].flakes[f].c;
        });
        mean += std::expm1(e) / kAzimuths;
      }
      extra += direct * mean;
      r1 += kTwoPi * W[k] * ss;
      phi += kTwoPi * W[k] * extra;
    }
    const double rest = r_sce - r1;
    if (!(rest > 0) || !(phi > 0)) continue;
    const double absorbed = std::max(0.0, 1 - r_sce - r_spec);
    const double q = rest / (rest + absorbed);
    (*y_node)[u] = std::clamp(0.5 * q * phi / rest, 0.0, 0.5);
  }
}

double FastModel::Impl::ExactSingle(const PerLambda& pl, const Query& q, const double* mu_i,
                                    const double* mu_o, const SpecularEnv& ei, const SpecularEnv& eo) const {
  double ss = 0;
  const int num_layers = static_cast<int>(paint->layers.size());
  for (int L = 0; L < num_layers; ++L) {
    const LayerOptics& lo = pl.optics[L];
    if (!lo.scatters()) continue;
    const double mui = mu_i[L], muo = mu_o[L];
    const Vector3 pi_dn(-q.wi.x() / lo.n, -q.wi.y() / lo.n, -mui);
    const Vector3 pi_up(pi_dn.x(), pi_dn.y(), mui);
    const Vector3 po_up(q.wo.x() / lo.n, q.wo.y() / lo.n, muo);
    const Vector3 po_dn(po_up.x(), po_up.y(), -muo);
    const double k_du = Kernel(lo, pi_dn, po_up, false), k_ud = Kernel(lo, pi_up, po_dn, false);
    const double k_dd = Kernel(lo, pi_dn, po_dn, false), k_uu = Kernel(lo, pi_up, po_up, false);
    // Correlated paths (shadow_hiding.h): the way in from above and the way out upwards share the
    // layer's flakes near both; the other pairs of ways (through a reflection below) are left independent.
    const int nf = static_cast<int>(lo.flakes.size());
    thread_local std::vector<SharedBlockers> blockers;
    double sep = 0;
    const bool correlated = opt->correlated_paths && nf > 0 && mui > 0 && muo > 0;
    if (correlated) {
      // Lateral offsets per unit height of the way back towards the light (-pi_dn) and of the way out.
      const double ax = -pi_dn.x() / mui - po_up.x() / muo, ay = -pi_dn.y() / mui - po_up.y() / muo;
      sep = std::sqrt(ax * ax + ay * ay);
    }
    double depth = 0;  // of the sublayer's top below the top of the layer
    double acc = 0;
    for (int qq = index.first[L]; qq < index.first[L] + static_cast<int>(layers[L].sublayers.size()); ++qq) {
      const Sublayer& sl = layers[L].sublayers[qq - index.first[L]];
      const double z0 = depth;
      depth += sl.thickness_um;
      if (sl.scale <= 0) continue;
      double P;
      if (correlated) {
        SharedBlockersOf(lo, mui, muo, sl.scale, &blockers);
        P = CorrelatedPathIntegral(ei.k[qq] + eo.k[qq], z0, sl.thickness_um, sep, blockers);
      } else {
        P = PathIntegral(ei.k[qq] + eo.k[qq], sl.thickness_um);
      }
      const double Q = CrossIntegral(ei.k[qq], eo.k[qq], sl.thickness_um);
      acc += sl.scale * ((k_du * ei.a_down[qq] * eo.a_down[qq] + k_ud * ei.a_up[qq] * eo.a_up[qq]) * P +
                         (k_dd * ei.a_down[qq] * eo.a_up[qq] + k_uu * ei.a_up[qq] * eo.a_down[qq]) * Q);
    }
    ss += acc / (lo.n * lo.n * mui * muo);
  }
  if (opt->correlated_paths && pl.lambertian_albedo > 0) ss += SubstrateHotSpot(pl, q, mu_i, mu_o, ei, eo);
  return ss;
}

double FastModel::Impl::SubstrateDirect(const PerLambda& pl, const SpecularEnv& ei,
                                        const SpecularEnv& eo) const {
  if (!(pl.lambertian_albedo > 0)) return 0;
  const int num_layers = static_cast<int>(paint->layers.size());
  const int last = static_cast<int>(index.layer_of.size()) - 1;
  const double h_last = layers[num_layers - 1].sublayers.back().thickness_um;
  if (!std::isfinite(h_last)) return 0;
  const double ai = ei.a_down[last] * std::exp(-ei.k[last] * h_last);
  const double ao = eo.a_down[last] * std::exp(-eo.k[last] * h_last);
  if (!(ai > 0 && ao > 0)) return 0;
  const double n = pl.optics[num_layers - 1].n;
  return pl.lambertian_albedo / (kPi * n * n) * ai * ao;
}

double FastModel::Impl::SubstrateHotSpot(const PerLambda& pl, const Query& q, const double* mu_i,
                                         const double* mu_o, const SpecularEnv& ei,
                                         const SpecularEnv& eo) const {
  if (!any_flakes) return 0;
  const int num_layers = static_cast<int>(paint->layers.size());
  for (int L = 0; L < num_layers; ++L)
    if (!(mu_i[L] > 0 && mu_o[L] > 0)) return 0;
  const double direct = SubstrateDirect(pl, ei, eo);
  if (!(direct > 0)) return 0;
  // The rays' lateral offsets per unit height towards the light and towards the viewer, in each layer.
  auto separation = [&](int L) {
    const double n = pl.optics[L].n;
    const double ax = q.wi.x() / (n * mu_i[L]) - q.wo.x() / (n * mu_o[L]);
    const double ay = q.wi.y() / (n * mu_i[L]) - q.wo.y() / (n * mu_o[L]);
    return std::sqrt(ax * ax + ay * ay);
  };
  const double e = SharedFromSubstrate(pl.optics, layers, separation, [&](int L, size_t f) {
    return SharedWeight(pl.optics[L].flakes[f], mu_i[L], mu_o[L]);
  });
  return direct * std::expm1(e);
}

namespace {

// The weights 2 cos(m dphi) (1 for m = 0) of the Fourier series at the azimuth difference of the
// propagation directions, dphi = phi_o - (phi_i + pi); the same at every wavelength.
void FourierWeights(const SpectralBrdf::Query& q, size_t orders, std::vector<double>* weight) {
  const double phi_i = std::atan2(q.wi.y(), q.wi.x()), phi_o = std::atan2(q.wo.y(), q.wo.x());
  const double dphi = phi_o - phi_i - kPi;
  weight->resize(orders);
  for (size_t m = 0; m < orders; ++m)
    (*weight)[m] = (m == 0 ? 1.0 : 2.0) * std::cos(static_cast<double>(m) * dphi);
}

// A table's thousands of queries are worth threads; a few geometries are not.
constexpr size_t kQueriesPerWorker = 64;

}  // namespace

void FastModel::Impl::EvalQueries(std::span<const Query> queries, std::span<double> single,
                                  std::span<double> rest) const {
  const size_t nw = opt->wavelengths.size();
  std::vector<double> in_s, out_s;
  for (const Query& q : queries) {
    const double si = SnellS(q.wi), so = SnellS(q.wo);
    if (!Contains(in_s, si)) in_s.push_back(si);
    if (!Contains(out_s, so)) out_s.push_back(so);
    if (opt->polar_nodes > 0 && polar_ok &&
        static_cast<int>(in_s.size() + out_s.size()) > opt->max_exact_polar_angles) {
      EvalOnPolarNodes(queries, single, rest);
      return;
    }
  }
  std::sort(in_s.begin(), in_s.end());
  std::sort(out_s.begin(), out_s.end());
  const auto solve = GetSolve(in_s, out_s, false);
  const int num_layers = static_cast<int>(paint->layers.size());
  const int n_in = static_cast<int>(solve->in_s.size());
  size_t max_orders = 0;
  for (const PerLambda& pl : solve->per_lambda) max_orders = std::max(max_orders, pl.ms.size());
  auto eval_query = [&](size_t qi) {
    const Query& q = queries[qi];
    const int a = IndexOf(solve->in_s, SnellS(q.wi));
    const int b = IndexOf(solve->out_s, SnellS(q.wo));
    NACRE_CHECK(a >= 0 && b >= 0);
    std::vector<double> weight;
    FourierWeights(q, max_orders, &weight);
    for (size_t l = 0; l < nw; ++l) {
      const PerLambda& pl = solve->per_lambda[l];
      double r = 0;
      for (size_t m = 0; m < pl.ms.size(); ++m) r += weight[m] * pl.ms[m](b, a);
      const int ui = a, uo = n_in + b;
      single[qi * nw + l] = opt->exact_single_scattering
                                ? ExactSingle(pl, q, &pl.mu_user[ui * num_layers],
                                              &pl.mu_user[uo * num_layers], pl.env[ui], pl.env[uo])
                                : 0.0;
      // Multiple scattering is positive; a truncated Fourier series may dip just below zero far from
      // every lobe.
      rest[qi * nw + l] = std::max(0.0, r);
    }
  };
  ForEachIndex(WorkersFor(opt->threads, queries.size() / kQueriesPerWorker), queries.size(), eval_query);
}

void FastModel::Impl::EvalOnPolarNodes(std::span<const Query> queries, std::span<double> single,
                                       std::span<double> rest) const {
  const size_t nw = opt->wavelengths.size();
  const int num_layers = static_cast<int>(paint->layers.size());
  const int num_sub = static_cast<int>(index.layer_of.size());
  const PolarNodes nodes(opt->polar_nodes);
  const int M = nodes.size();
  // Every node as an incidence and as a viewing direction.
  std::vector<double> node_s;
  for (int j = 0; j < M; ++j) node_s.push_back(std::sin(nodes.theta(j)));
  const auto solve = GetSolve(node_s, node_s, false, M);
  std::vector<int> at_in(M), at_out(M);
  for (int j = 0; j < M; ++j) {
    at_in[j] = IndexOf(solve->in_s, node_s[j]);
    at_out[j] = IndexOf(solve->out_s, node_s[j]);
    NACRE_CHECK(at_in[j] >= 0 && at_out[j] >= 0);
  }
  size_t max_orders = 0;
  for (const PerLambda& pl : solve->per_lambda) max_orders = std::max(max_orders, pl.ms.size());
  // Per wavelength, the remainder's coefficients of the node pairs stacked as one matrix, row m M + b
  // (order m, viewing node b), column a (incidence node a): a block of queries interpolates in the
  // incidence angle with one matrix product, then in the viewing angle and over the orders per query.
  // And the true sigma_t at scale 1 along each node's direction, [L * M + j], which the solve computed for
  // its user nodes: interpolated on the same nodes, it gives the extinction between them.
  std::vector<MatrixXd> stacked(nw);
  std::vector<std::vector<double>> sigt_nodes(nw, std::vector<double>(static_cast<size_t>(num_layers) * M));
  for (size_t l = 0; l < nw; ++l) {
    const PerLambda& pl = solve->per_lambda[l];
    for (int L = 0; L < num_layers; ++L)
      for (int j = 0; j < M; ++j) sigt_nodes[l][L * M + j] = pl.sigt_user[at_in[j] * num_layers + L];
    stacked[l].resize(static_cast<long>(pl.ms.size()) * M, M);
    for (size_t m = 0; m < pl.ms.size(); ++m)
      for (int a = 0; a < M; ++a)
        for (int b = 0; b < M; ++b)
          stacked[l](static_cast<long>(m) * M + b, a) = pl.ms[m](at_out[b], at_in[a]);
  }
  constexpr size_t kBlock = 128;
  const size_t num_blocks = (queries.size() + kBlock - 1) / kBlock;
  auto eval_block = [&](size_t blk) {
    const size_t q0 = blk * kBlock, nq = std::min(kBlock, queries.size() - q0);
    MatrixXd wi(M, nq), wo(M, nq), weight(max_orders, nq);
    std::vector<double> fw;
    for (size_t c = 0; c < nq; ++c) {
      const Query& q = queries[q0 + c];
      nodes.Weights(std::acos(std::clamp(q.wi.z(), 0.0, 1.0)), wi.col(static_cast<long>(c)).data());
      nodes.Weights(std::acos(std::clamp(q.wo.z(), 0.0, 1.0)), wo.col(static_cast<long>(c)).data());
      FourierWeights(q, max_orders, &fw);
      for (size_t m = 0; m < max_orders; ++m) weight(static_cast<long>(m), static_cast<long>(c)) = fw[m];
    }
    std::vector<double> mu_i(num_layers), mu_o(num_layers), n_layer(num_layers), k(num_sub);
    SpecularEnv env_i, env_o;
    SpecularEnvScratch scratch;
    MatrixXd t;
    for (size_t l = 0; l < nw; ++l) {
      const PerLambda& pl = solve->per_lambda[l];
      // The remainder: the Fourier series of the node pairs' coefficients, interpolated in both polar
      // angles.
      t.noalias() = stacked[l] * wi;
      const long orders = static_cast<long>(pl.ms.size());
      for (size_t c = 0; c < nq; ++c) {
        const long cc = static_cast<long>(c);
        double r = 0;
        for (long m = 0; m < orders; ++m) r += weight(m, cc) * t.col(cc).segment(m * M, M).dot(wo.col(cc));
        rest[(q0 + c) * nw + l] = std::max(0.0, r);
      }
      if (!opt->exact_single_scattering) {
        for (size_t c = 0; c < nq; ++c) single[(q0 + c) * nw + l] = 0;
        continue;
      }
      for (int L = 0; L < num_layers; ++L) n_layer[L] = pl.optics[L].n;
      for (size_t c = 0; c < nq; ++c) {
        const Query& q = queries[q0 + c];
        for (int side = 0; side < 2; ++side) {
          const Vector3& w = side == 0 ? q.wi : q.wo;
          const double* wt = (side == 0 ? wi : wo).col(static_cast<long>(c)).data();
          double* mu = side == 0 ? mu_i.data() : mu_o.data();
          const double s = SnellS(w);
          for (int L = 0; L < num_layers; ++L) {
            const double sn = s / n_layer[L];
            mu[L] = std::sqrt(std::max(0.0, 1 - sn * sn));
          }
          for (int qq = 0; qq < num_sub; ++qq) {
            const int L = index.layer_of[qq];
            double sigt = 0;
            for (int j = 0; j < M; ++j) sigt += wt[j] * sigt_nodes[l][L * M + j];
            k[qq] = sigt * layers[L].sublayers[qq - index.first[L]].scale / mu[L];
          }
          const double r_sub = SubstrateSpecular(paint->substrate, pl.substrate_eta, mu[num_layers - 1],
                                                 n_layer[num_layers - 1]);
          FillSpecularEnv(std::sqrt(std::max(0.0, 1 - s * s)), std::span<const double>(mu, num_layers), k,
                          n_layer, r_sub, layers, index, &scratch, side == 0 ? &env_i : &env_o);
        }
        single[(q0 + c) * nw + l] = ExactSingle(pl, q, mu_i.data(), mu_o.data(), env_i, env_o);
      }
    }
  };
  // Blocks of queries on the worker threads (one block is already 128 queries).
  ForEachIndex(WorkersFor(opt->threads, num_blocks), num_blocks, eval_block);
}

// ---------------------------------------------------------------------------------------------------
Status FastModelOptions::Validate() const {
  if (escape_nodes < 1 || escape_nodes > 256) return Status::Error("escape_nodes: must be in [1, 256]");
  if (trapped_nodes < 1 || trapped_nodes > 256) return Status::Error("trapped_nodes: must be in [1, 256]");
  if (!(fourier_tolerance > 0 && fourier_tolerance < 1))
    return Status::Error("fourier_tolerance: must be in (0, 1)");
  if (max_fourier_orders < 1 || max_fourier_orders > 2048)
    return Status::Error("max_fourier_orders: must be in [1, 2048]");
  if (max_exact_polar_angles < 2 || max_exact_polar_angles > 4096)
    return Status::Error("max_exact_polar_angles: must be in [2, 4096]");
  if (polar_nodes != 0 && (polar_nodes < 4 || polar_nodes > 128))
    return Status::Error("polar_nodes: must be 0 or in [4, 128]");
  if (!(sublayer_optical_depth > 0 && sublayer_optical_depth <= 1))
    return Status::Error("sublayer_optical_depth: must be in (0, 1]");
  if (!fourier_orders.empty() && fourier_orders.size() != wavelengths.size())
    return Status::Error("fourier_orders: has " + std::to_string(fourier_orders.size()) +
                         " counts; expected none or one per wavelength (" +
                         std::to_string(wavelengths.size()) + ")");
  for (int k : fourier_orders)
    if (k < 1 || k > max_fourier_orders)
      return Status::Error("fourier_orders: each count must be in [1, max_fourier_orders]");
  if (azimuth_samples < 8 || azimuth_samples % 2 != 0 || azimuth_samples > 1 << 16)
    return Status::Error("azimuth_samples: must be even and in [8, 65536]");
  if (azimuth_samples < 2 * max_fourier_orders)
    return Status::Error("azimuth_samples: must be at least 2 * max_fourier_orders");
  if (profile_sublayers < 0 || profile_sublayers > 256)
    return Status::Error("profile_sublayers: must be in [0, 256]");
  if (threads < 0) return Status::Error("threads: must be >= 0");
  if (!(scattering_scale > 0 && scattering_scale <= 1))
    return Status::Error("scattering_scale: must be in (0, 1]");
  if (!(grid_min_sigma_deg <= 90)) return Status::Error("grid_min_sigma_deg: must be <= 90");
  if (max_auto_escape_nodes < 1 || max_auto_escape_nodes > 256)
    return Status::Error("max_auto_escape_nodes: must be in [1, 256]");
  return Status::Ok();
}

FastModel::FastModel(Paint paint, FastModelOptions options)
    : paint_(std::move(paint)), options_(std::move(options)), impl_(std::make_unique<Impl>()) {}
FastModel::~FastModel() = default;

StatusOr<std::unique_ptr<FastModel>> FastModel::Create(const Paint& paint, const FastModelOptions& options) {
  NACRE_RETURN_IF_ERROR(options.Validate().WithContext("fast model options"));
  if (paint.layers.empty()) return Status::Error("layers: the fast model needs at least one layer");
  if (!options.grid_cut_layers.empty() && options.grid_cut_layers.size() != paint.layers.size() + 1)
    return Status::Error("fast model options: grid_cut_layers has " +
                         std::to_string(options.grid_cut_layers.size()) +
                         " entries; expected one per layer and one for the substrate (" +
                         std::to_string(paint.layers.size() + 1) + ")");
  for (size_t L = 0; L < paint.layers.size(); ++L) {
    const Layer& layer = paint.layers[L];
    const std::string where = "layers[" + std::to_string(L) + "]";
    if (!(layer.thickness_um > 0)) return Status::Error(where + ".thickness_um: must be > 0");
    for (double lambda : options.wavelengths.nm()) {
      const double n = layer.binder.n(lambda);
      if (!(n >= 1 && n <= 4))
        return Status::Error(where + ".binder: index " + std::to_string(n) + " at " + std::to_string(lambda) +
                             " nm is outside [1, 4]");
    }
    for (size_t p = 0; p < layer.pigments.size(); ++p) {
      const Pigment& pig = layer.pigments[p];
      const std::string pw = where + ".pigments[" + std::to_string(p) + "]";
      if (!(pig.pvc >= 0 && pig.pvc <= 1)) return Status::Error(pw + ".pvc: must be in [0, 1]");
      if (!(pig.g > -1 && pig.g < 1)) return Status::Error(pw + ".g: must be in (-1, 1)");
      if (pig.absorption_per_um.MinValue() < 0) return Status::Error(pw + ".absorption: must be >= 0");
      if (pig.scattering_per_um.MinValue() < 0) return Status::Error(pw + ".scattering: must be >= 0");
    }
    for (size_t f = 0; f < layer.flakes.size(); ++f) {
      const std::string fw = where + ".flakes[" + std::to_string(f) + "]";
      NACRE_RETURN_IF_ERROR(CheckFlake(layer.flakes[f], fw));
      auto fo = FlakeOptics::Create(layer.flakes[f], layer.binder);
      if (!fo.ok()) return fo.status().WithContext(fw);
    }
    if (layer.depth_profile.pvc_scale_top < 0 || layer.depth_profile.pvc_scale_bottom < 0)
      return Status::Error(where + ".depth_profile: scales must be >= 0");
  }
  const Substrate& sub = paint.substrate;
  if (sub.kind == SubstrateKind::kConductor && FindMaterial(sub.material) == nullptr)
    return Status::Error("substrate.material: unknown material \"" + sub.material + "\"");
  if (sub.kind == SubstrateKind::kTransparent && !(sub.n >= 1 && sub.n <= 4))
    return Status::Error("substrate.n: must be in [1, 4]");
  if (sub.kind == SubstrateKind::kLambertian && (sub.albedo.MinValue() < 0 || sub.albedo.MaxValue() > 1))
    return Status::Error("substrate.albedo: values must lie in [0, 1]");

  const FastModelOptions effective = WithGridFor(paint, options);
  std::unique_ptr<FastModel> model(new FastModel(paint, effective));
  Impl& im = *model->impl_;
  im.paint = &model->paint_;
  im.opt = &model->options_;
  im.grid_sigma_min_rad = effective.grid_min_sigma_deg > 0 ? Radians(effective.grid_min_sigma_deg) : 0.0;
  im.polar_ok = true;
  for (const Layer& layer : paint.layers)
    for (double lambda : effective.wavelengths.nm())
      im.polar_ok = im.polar_ok && layer.binder.n(lambda) >= kMinPolarIndex;
  // Two flakes have the same optics when they have the same stack or mirror material (no tabulated
  // reflectance) in binders of the same dispersion.
  auto same_optics = [](const Flake& a, const Binder& ba, const Flake& b, const Binder& bb) {
    if (a.kind != b.kind || a.reflectance || b.reflectance || a.material != b.material) return false;
    if (ba.cauchy_a != bb.cauchy_a || ba.cauchy_b_um2 != bb.cauchy_b_um2 ||
        ba.cauchy_c_um4 != bb.cauchy_c_um4)
      return false;
    if (a.stack.size() != b.stack.size()) return false;
    for (size_t i = 0; i < a.stack.size(); ++i)
      if (a.stack[i].material != b.stack[i].material || a.stack[i].thickness_nm != b.stack[i].thickness_nm)
        return false;
    return true;
  };
  struct Registered {
    std::pair<int, int> at;  // (layer, index among its flakes with pvc > 0)
    const Flake* flake;
    const Binder* binder;
  };
  std::vector<Registered> registered;  // the flakes before this one
  for (const Layer& layer : model->paint_.layers) {
    im.flake_optics.emplace_back();
    im.orientations.emplace_back();
    im.same_optics.emplace_back();
    for (const Flake& f : layer.flakes) {
      if (!(f.pvc > 0)) continue;
      im.flake_optics.back().push_back(*FlakeOptics::Create(f, layer.binder));
      const std::pair<int, int> here{static_cast<int>(im.same_optics.size()) - 1,
                                     static_cast<int>(im.same_optics.back().size())};
      std::pair<int, int> src = here;
      for (const Registered& r : registered)
        if (same_optics(f, layer.binder, *r.flake, *r.binder)) {
          src = r.at;
          break;
        }
      registered.push_back({here, &f, &layer.binder});
      im.same_optics.back().push_back(src);
      const double sigma = Radians(f.orientation_sigma_deg);
      const Orientation real = MakeOrientation(sigma);
      const Orientation grid = effective.exact_single_scattering && im.grid_sigma_min_rad > sigma
                                   ? MakeOrientation(im.grid_sigma_min_rad)
                                   : real;
      im.orientations.back().push_back({real, grid});
    }
    LayerSpec spec;
    // One sublayer at the profile's mean scale, ScaleAt(1/2) (the profile is linear), unless asked to cut.
    const int p =
        layer.depth_profile.IsUniform() || options.profile_sublayers == 0 ? 1 : options.profile_sublayers;
    for (int q = 0; q < p; ++q)
      spec.sublayers.push_back({layer.thickness_um / p, layer.depth_profile.ScaleAt((q + 0.5) / p)});
    im.index.first.push_back(static_cast<int>(im.index.layer_of.size()));
    for (int q = 0; q < p; ++q) im.index.layer_of.push_back(static_cast<int>(im.layers.size()));
    im.layers.push_back(std::move(spec));
  }
  for (const auto& flakes : im.flake_optics) im.any_flakes = im.any_flakes || !flakes.empty();
  return model;
}

void FastModel::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  const Query q{wi, wo};
  EvalBatch(std::span<const Query>(&q, 1), f_out, {});
}

void FastModel::EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                          std::span<double> u_out) const {
  const size_t nw = wavelengths_nm().size();
  NACRE_CHECK_EQ(f_out.size(), queries.size() * nw);
  std::vector<double> single(f_out.size()), rest(f_out.size());
  impl_->EvalQueries(queries, single, rest);
  for (size_t i = 0; i < f_out.size(); ++i) f_out[i] = single[i] + rest[i];
  if (!u_out.empty()) std::fill(u_out.begin(), u_out.end(), 0.0);
}

void FastModel::EvalParts(std::span<const Query> queries, std::span<double> single_out,
                          std::span<double> remainder_out) const {
  impl_->EvalQueries(queries, single_out, remainder_out);
}

void FastModel::SurfaceReflectance(double cos_theta, std::span<double> r_out) const {
  const auto& nm = wavelengths_nm();
  for (size_t l = 0; l < nm.size(); ++l)
    r_out[l] = FresnelDielectric(std::clamp(cos_theta, 0.0, 1.0), paint_.layers[0].binder.n(nm[l]));
}

FastTotals FastModel::Totals(double theta_i_rad) const {
  const double s_i = std::min(1.0, std::sin(std::abs(theta_i_rad)));
  const auto solve = impl_->GetSolve({s_i}, {}, true);
  FastTotals t;
  const size_t nw = wavelengths_nm().size();
  t.r_sci.resize(nw);
  t.r_sce.resize(nw);
  t.t.assign(nw, 0);
  t.rd_sci.resize(nw);
  t.td.assign(nw, 0);
  for (size_t l = 0; l < nw; ++l) {
    const auto& pl = solve->per_lambda[l];
    const OrderZeroTotals o =
        SumOrderZero(pl.grid_r0, &pl.grid_t0, {pl.w.data(), static_cast<size_t>(pl.w.size())}, pl.s, pl.n_sub,
                     pl.num_grid, pl.num_escape, pl.num_grid);
    t.r_sce[l] = o.r_sce;
    t.r_sci[l] = o.r_sci;
    t.rd_sci[l] = o.rd_sci;
    t.t[l] = o.t;
    t.td[l] = o.td;
  }
  return t;
}

FastTable FastModel::BuildTable(int n_theta, int n_phi) const {
  FastTable table;
  for (int a = 0; a < n_theta; ++a) table.theta_deg.push_back(89.9 * a / n_theta);
  for (int c = 0; c < n_phi; ++c) table.phi_deg.push_back(360.0 * c / n_phi);
  std::vector<Query> queries;
  for (int a = 0; a < n_theta; ++a)
    for (int b = 0; b < n_theta; ++b)
      for (int c = 0; c < n_phi; ++c)
        queries.push_back({DirectionFromDeg({table.theta_deg[a], 0}),
                           DirectionFromDeg({table.theta_deg[b], table.phi_deg[c]})});
  table.f.resize(queries.size() * wavelengths_nm().size());
  EvalBatch(queries, table.f, {});
  return table;
}

int FastModel::last_fourier_orders() const {
  std::lock_guard<std::mutex> lock(impl_->cache_mutex);
  int orders = 0;
  for (int k : impl_->last_orders) orders = std::max(orders, k);
  return orders;
}

std::vector<int> FastModel::last_fourier_orders_by_wavelength() const {
  std::lock_guard<std::mutex> lock(impl_->cache_mutex);
  return impl_->last_orders;
}

FastModelOptions WithGridFor(const Paint& paint, const FastModelOptions& options) {
  FastModelOptions effective = options;
  if (!options.refine_for_narrow_lobes || options.grid_min_sigma_deg > 0) return effective;
  double sigma_min = 90;
  for (const Layer& layer : paint.layers)
    for (const Flake& f : layer.flakes)
      if (f.pvc > 0 && f.orientation_sigma_deg > 0) sigma_min = std::min(sigma_min, f.orientation_sigma_deg);
  const int needed = static_cast<int>(std::ceil(kLobeNodeDegrees / sigma_min - 1e-9));
  const int nodes = std::min(needed, std::max(options.max_auto_escape_nodes, options.escape_nodes));
  if (nodes > options.escape_nodes) effective.escape_nodes = nodes;
  return effective;
}

FastModelOptions FixedGridFor(const Paint& paint, const FastModelOptions& options,
                              std::span<const Geometry> geometries) {
  FastModelOptions fixed = WithGridFor(paint, options);
  fixed.refine_for_narrow_lobes = false;
  // A layer cuts the fixed grid when, at some wavelength, its index is a cut of the start composition's
  // grid that no earlier layer makes (MakeDirectionGrid merges cuts within 1e-6); the largest scattering
  // index cuts it anyway. The substrate's entry is the last.
  const size_t num_layers = paint.layers.size();
  std::vector<bool> cut(num_layers + 1, false);
  constexpr double kSame = 1e-6;
  for (double lambda : options.wavelengths.nm()) {
    const GridMedia m = GridMediaAt(paint, lambda, {});
    std::vector<double> made{1.0, m.n_cap};
    auto claim = [&](double n) {
      if (n > m.n_cap + kSame) return false;
      for (double c : made)
        if (std::abs(n - c) <= kSame) return false;
      made.push_back(n);
      return true;
    };
    for (size_t L = 0; L < num_layers; ++L)
      if (claim(m.n_layer[L])) cut[L] = true;
    if (paint.substrate.kind == SubstrateKind::kTransparent && claim(paint.substrate.n))
      cut[num_layers] = true;
  }
  fixed.grid_cut_layers = std::move(cut);
  if (geometries.empty() || !fixed.fourier_orders.empty()) return fixed;
  auto start = FastModel::Create(paint, fixed);
  if (!start.ok()) return fixed;
  std::vector<SpectralBrdf::Query> queries;
  for (const Geometry& g : geometries) {
    const Vector3 wi = DirectionFromDeg(g.in), wo = DirectionFromDeg(g.out);
    if (wi.z() > 0 && wo.z() > 0) queries.push_back({wi, wo});  // the fit refuses the others
  }
  if (queries.empty()) return fixed;
  std::vector<double> f(queries.size() * fixed.wavelengths.size());
  (*start)->EvalBatch(queries, f, {});
  fixed.fourier_orders = (*start)->last_fourier_orders_by_wavelength();
  return fixed;
}

bool SameDiscretisation(const FastModelOptions& a, const FastModelOptions& b) {
  return a.escape_nodes == b.escape_nodes && a.trapped_nodes == b.trapped_nodes &&
         a.refine_for_narrow_lobes == b.refine_for_narrow_lobes && a.grid_cut_layers == b.grid_cut_layers &&
         a.fourier_orders == b.fourier_orders;
}

StatusOr<std::unique_ptr<SpectralBrdf>> MakeFastModel(const Paint& paint, const FastModelOptions& options) {
  NACRE_ASSIGN_OR_RETURN(auto m, FastModel::Create(paint, options));
  return std::unique_ptr<SpectralBrdf>(std::move(m));
}

}  // namespace nacre::fast
