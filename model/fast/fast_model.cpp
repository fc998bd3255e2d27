#include "model/fast/fast_model.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <complex>
#include <limits>
#include <thread>

#include "model/core/check.h"
#include "model/fast/adding.h"
#include "model/fast/eigen_slab.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/polar_nodes.h"
#include "model/fast/internal/shadow_hiding.h"
#include "model/fast/internal/specular_env.h"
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
  bool any_flakes = false;                               // any layer has a flake with pvc > 0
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
    std::vector<MatrixXd> ms;        // smooth remainder per Fourier order, (n_out x n_in)
    std::vector<double> mu_user;     // per user node (in copies, then out copies), per layer: [u * L + l]
    std::vector<double> sigt_user;   // true sigma_t at scale 1, same layout
    std::vector<SpecularEnv> env;    // per user node, true extinction
    MatrixXd grid_r0;                // totals: m = 0 reflection, transfer form (grid + user)
    MatrixXd grid_t0;
    VectorXd w;
    int num_escape = 0, num_grid = 0;
    std::vector<double> s;
    double n_sub = 1;
    std::complex<double> substrate_eta;  // a conductor substrate's index at this wavelength
    double lambertian_albedo = 0;        // a lambertian substrate's albedo at this wavelength, else 0
    int orders = 0;
  };
  // The wavelength-independent part of a layer's kernel samples and projected-cosine weights, shared by
  // all wavelengths when no binder is dispersive (the nodes are then the same at every wavelength).
  // Samples are indexed idx = (t * pairs + k (k + 1) / 2 + i) * J + j for the node pairs k >= i (pairs =
  // N (N + 1) / 2), t = 0 reflection, 1 transmission.
  struct FlakeSample {
    size_t idx;
    int bin;          // flake optics bin below |p_in . h|
    double frac;      // linear weight of bin + 1
    double d;         // D_grid(h)
  };
  struct LayerGeom {
    int P = 0, F = 0;
    std::vector<double> hg;                        // [idx * P + p]
    std::vector<std::vector<FlakeSample>> flake;   // per flake: the samples where D_grid > 0, idx ascending
    std::vector<std::vector<double>> h;            // per flake: [k * kCosBins + b]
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
  void EvalQueries(std::span<const Query> queries, std::span<double> single, std::span<double> rest) const;
  // Many directions at linear cost: the remainder from one solve on polar nodes, interpolated; the exact
  // single scattering at every direction.
  void EvalOnPolarNodes(std::span<const Query> queries, std::span<double> single, std::span<double> rest) const;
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
void SharedBlockersOf(const LayerOptics& lo, double mu_i, double mu_o, double scale, std::vector<SharedBlockers>* out) {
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
        e += weight(L, f) * sl->scale * SharedDepthFrom(s, sl->thickness_um, d, optics[L].flakes[f].diameter_um);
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

// Specular reflectance of the substrate for a direction of cosine mu in the last layer (index n); eta: a
// conductor substrate's index at the wavelength.
double SubstrateSpecular(const Substrate& sub, std::complex<double> eta, double mu, double n) {
  switch (sub.kind) {
    case SubstrateKind::kConductor:
      return FresnelConductor(mu, eta / n);
    case SubstrateKind::kTransparent:
      return FresnelDielectric(mu, sub.n / n);
    default:
      return 0;
  }
}

double SnellS(const Vector3& w) { return std::min(1.0, std::sqrt(w.x() * w.x() + w.y() * w.y())); }

// The worker count for `n` independent items: the option (0 = all hardware threads), at most n.
int WorkersFor(int threads_option, size_t n) {
  int threads = threads_option;
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return static_cast<int>(std::min<size_t>(static_cast<size_t>(threads), std::max<size_t>(n, 1)));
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
    solve->shared_geometry = solve->shared_geometry && layer.binder.cauchy_b_um2 == 0 && layer.binder.cauchy_c_um4 == 0;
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

void FastModel::Impl::SolveLambda(Solve* solve, size_t l) const {
  const FastModelOptions& o = *opt;
  const double lambda = o.wavelengths[l];
  PerLambda& out = solve->per_lambda[l];
  const int num_layers = static_cast<int>(paint->layers.size());
  const Substrate& sub = paint->substrate;

  // Media and the direction grid.
  const GridMedia media = GridMediaAt(*paint, lambda, o.grid_cut_layers);
  const std::vector<double>& n_layer = media.n_layer;
  const bool transparent = sub.kind == SubstrateKind::kTransparent;
  DirectionGrid grid = MakeDirectionGrid(media.cuts, o.escape_nodes, o.trapped_nodes);
  const int n_in = static_cast<int>(solve->in_s.size());
  const int n_out = static_cast<int>(solve->out_s.size());
  for (double s : solve->in_s) grid.AddUserNode(s);
  for (double s : solve->out_s) grid.AddUserNode(s);
  const int N = grid.size();
  const int ng = grid.num_grid;
  const int nu = n_in + n_out;
  Eigen::Map<const VectorXd> W(grid.w.data(), N);
  out.w = W;
  out.s = grid.s;
  out.num_escape = grid.num_escape;
  out.num_grid = ng;
  out.n_sub = sub.n;
  if (sub.kind == SubstrateKind::kLambertian) out.lambertian_albedo = std::clamp(sub.albedo(lambda), 0.0, 1.0);
  if (sub.kind == SubstrateKind::kConductor) out.substrate_eta = FindMaterial(sub.material)->Index(lambda);

  // Layer optics at this wavelength.
  out.optics.resize(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const Layer& layer = paint->layers[L];
    LayerOptics& lo = out.optics[L];
    lo.n = n_layer[L];
    lo.kernel_scale = o.scattering_scale;
    for (const Pigment& p : layer.pigments) {
      lo.sigma_a += p.pvc * std::max(0.0, p.absorption_per_um(lambda));
      // Membership must not depend on the wavelength (the kernel geometry is shared between them).
      const double ss = p.pvc * std::max(0.0, p.scattering_per_um(lambda));
      if (p.pvc > 0 && p.scattering_per_um.MaxValue() > 0) lo.hg.emplace_back(ss, std::clamp(p.g, -0.999, 0.999));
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
                                                         : out.optics[Ls].flakes[fs].table;
      ++fi;
      lo.flakes.push_back(std::move(fo));
    }
  }

  // Flattened sublayers.
  const int num_sub = static_cast<int>(index.layer_of.size());

  // Per layer: node cosines, true and grid coefficients, kernel samples.
  const int nphi = o.azimuth_samples;
  const int J = nphi / 2 + 1;
  struct LayerGrid {
    VectorXd mu, sigt, sigs, sigt_grid, alpha;
    // Kernel samples of the node pairs k >= i, [(k (k + 1) / 2 + i) * J + j]: the kernel is symmetric,
    // K(k, i) = K(i, k) at the same azimuth difference (reciprocity; exact for HG and for flakes).
    std::vector<double> samples_r, samples_t;
    double sigt_max = 0;
  };
  // A direction lives in the run of consecutive layers where it exists (s < n). A run that neither
  // reaches air (s < 1) nor contains a scatterer nor ends on a scattering or transmitting substrate holds
  // no light (it is undriven, trapped between total internal reflections); its nodes are dropped there,
  // which keeps every adding step regular.
  std::vector<std::vector<char>> alive(num_layers, std::vector<char>(N, 0));
  {
    std::vector<char> layer_scatters(num_layers);
    for (int L = 0; L < num_layers; ++L) {
      const Layer& layer = paint->layers[L];
      bool scat = false;
      for (const Flake& f : layer.flakes) scat = scat || f.pvc > 0;
      for (const Pigment& p : layer.pigments) scat = scat || (p.pvc > 0 && p.scattering_per_um.MaxValue() > 0);
      layer_scatters[L] = scat;
    }
    for (int k = 0; k < N; ++k) {
      int L = 0;
      while (L < num_layers) {
        if (!grid.ExistsIn(k, n_layer[L])) {
          ++L;
          continue;
        }
        int end = L;
        while (end < num_layers && grid.ExistsIn(k, n_layer[end])) ++end;
        bool live = (L == 0 && grid.s[k] < 1);
        for (int q = L; q < end; ++q) live = live || layer_scatters[q];
        if (end == num_layers)
          live = live || sub.kind == SubstrateKind::kLambertian ||
                 (transparent && grid.s[k] < sub.n);
        for (int q = L; q < end; ++q) alive[q][k] = live;
        L = end;
      }
    }
  }

  std::vector<LayerGrid> lg(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const LayerOptics& lo = out.optics[L];
    LayerGrid& g = lg[L];
    g.mu.resize(N);
    g.sigt = VectorXd::Zero(N);
    g.sigs = VectorXd::Zero(N);
    for (int k = 0; k < N; ++k) g.mu[k] = alive[L][k] ? grid.Mu(k, lo.n) : 0;
    g.sigt_grid = g.sigt;
    g.alpha = VectorXd::Ones(N);
    // Geometry: built once per solve (shared) or per wavelength (dispersive binder).
    std::shared_ptr<const LayerGeom> geo;
    auto build = [&] {
      auto gm = std::make_shared<LayerGeom>();
      gm->P = static_cast<int>(lo.hg.size());
      gm->F = static_cast<int>(lo.flakes.size());
      const size_t pairs = static_cast<size_t>(N) * (N + 1) / 2;
      const size_t total = 2 * pairs * J;
      gm->hg.assign(total * gm->P, 0.0);
      gm->flake.assign(gm->F, {});
      gm->h.assign(gm->F, std::vector<double>(static_cast<size_t>(N) * kCosBins, 0.0));
      for (int f = 0; f < gm->F; ++f)
        for (int k = 0; k < N; ++k)
          if (g.mu[k] > 0) ProjectedCosineWeights(*lo.flakes[f].d_true, g.mu[k], &gm->h[f][static_cast<size_t>(k) * kCosBins]);
      for (int t = 0; t < 2; ++t)
        for (int k = 0; k < N; ++k) {
          if (g.mu[k] <= 0) continue;
          const double sk = grid.s[k] / lo.n;
          for (int i = 0; i <= k; ++i) {  // the pair (i, k) is the same kernel (mirror)
            if (g.mu[i] <= 0) continue;
            const Vector3 p_in(grid.s[i] / lo.n, 0, -g.mu[i]);
            for (int j = 0; j < J; ++j) {
              const double ph = kTwoPi * j / nphi;
              const Vector3 p_out(sk * std::cos(ph), sk * std::sin(ph), t == 0 ? g.mu[k] : -g.mu[k]);
              const size_t idx = (t * pairs + static_cast<size_t>(k) * (k + 1) / 2 + i) * J + j;
              if (gm->P > 0) {
                const double ct = std::clamp(p_in.dot(p_out), -1.0, 1.0);
                for (int q = 0; q < gm->P; ++q) gm->hg[idx * gm->P + q] = HenyeyGreenstein(lo.hg[q].second, ct);
              }
              if (gm->F > 0) {
                Vector3 hv = p_out - p_in;
                const double nrm = hv.norm();
                if (nrm <= 1e-12) continue;
                hv /= nrm;
                for (int f = 0; f < gm->F; ++f) {
                  const double dv = lo.flakes[f].d_grid->D(std::abs(hv.z()));
                  if (!(dv > 0)) continue;
                  // The bin and weight of FlakeTable::RAt, found once for every wavelength.
                  const double xb = std::clamp(std::abs(p_in.dot(hv)), 0.0, 1.0) * (kCosBins - 1);
                  const int b = std::min(static_cast<int>(xb), kCosBins - 2);
                  gm->flake[f].push_back({idx, b, xb - b, dv});
                }
              }
            }
          }
        }
      return gm;
    };
    if (!lo.scatters() && lo.flakes.empty()) {
      const auto no_flakes = [](size_t) -> const double* { return nullptr; };
      for (int k = 0; k < N; ++k)
        if (g.mu[k] > 0) Coefficients(lo, no_flakes, &g.sigt[k], &g.sigs[k]);
      g.sigt_grid = g.sigt;
      continue;
    }
    if (solve->shared_geometry) {
      std::lock_guard<std::mutex> lock(solve->geom_mutex);
      if (!solve->geom[L]) solve->geom[L] = build();
      geo = solve->geom[L];
    } else {
      geo = build();
    }
    // Coefficients at this wavelength, from the flakes' projected-cosine weights of the geometry.
    for (int k = 0; k < N; ++k) {
      if (g.mu[k] <= 0) continue;
      const auto weights = [&](size_t f) { return &geo->h[f][static_cast<size_t>(k) * kCosBins]; };
      Coefficients(lo, weights, &g.sigt[k], &g.sigs[k]);
    }
    g.sigt_grid = g.sigt;
    // Samples at this wavelength: the pigments' HG terms (dense), then each flake's sparse terms.
    const size_t pairs = static_cast<size_t>(N) * (N + 1) / 2;
    std::vector<double> all(2 * pairs * J, 0.0);
    if (geo->P > 0)
      for (size_t idx = 0; idx < all.size(); ++idx) {
        double v = 0;
        for (int q = 0; q < geo->P; ++q) v += lo.hg[q].first * geo->hg[idx * geo->P + q];
        all[idx] = lo.kernel_scale * v;
      }
    for (int f = 0; f < geo->F; ++f) {
      const double c4 = lo.kernel_scale * 0.25 * lo.flakes[f].c;
      const FlakeTable& tab = lo.flakes[f].table;
      for (const FlakeSample& e : geo->flake[f])
        all[e.idx] += c4 * e.d * (tab.R[e.bin] * (1 - e.frac) + tab.R[e.bin + 1] * e.frac);
    }
    g.samples_r.assign(all.begin(), all.begin() + static_cast<long>(pairs * J));
    g.samples_t.assign(all.begin() + static_cast<long>(pairs * J), all.end());
  }
  // Fourier coefficients of a kernel: the trapezoidal rule over the J azimuth samples of every pair, as one
  // product of the packed samples (pairs x J, row-major) with the orders' cosines (J x orders); column b
  // of the result unpacked to the symmetric N x N matrix of that order.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  auto cosines = [&](int m0, int count) {  // trapezoid weights times cos(m dphi_j), J x count
    MatrixXd c(J, count);
    for (int b = 0; b < count; ++b)
      for (int j = 0; j < J; ++j) {
        const double wj = (j == 0 || j == J - 1) ? 1.0 : 2.0;
        c(j, b) = wj * std::cos((m0 + b) * kTwoPi * j / nphi) / nphi;
      }
    return c;
  };
  auto fourier_block = [&](const std::vector<double>& samples, int m0, int count) {
    const Eigen::Map<const RowMajor> S(samples.data(), static_cast<long>(N) * (N + 1) / 2, J);
    return MatrixXd(S * cosines(m0, count));
  };
  auto unpack = [&](const MatrixXd& coef, int b) {
    MatrixXd k(N, N);
    const double* col = coef.col(b).data();
    for (int r = 0; r < N; ++r)
      for (int c = 0; c <= r; ++c) k(r, c) = k(c, r) = col[static_cast<size_t>(r) * (r + 1) / 2 + c];
    return k;
  };

  // Order 0 kernels, symmetric renormalisation so that the grid scatters exactly the true amount from
  // every node, and the grid extinction that makes the discrete problem conserve energy exactly.
  std::vector<std::array<MatrixXd, 2>> k0(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const LayerOptics& lo = out.optics[L];
    LayerGrid& g = lg[L];
    if (!lo.scatters()) continue;
    k0[L][0] = unpack(fourier_block(g.samples_r, 0, 1), 0);
    k0[L][1] = unpack(fourier_block(g.samples_t, 0, 1), 0);
    const MatrixXd ksum = k0[L][0] + k0[L][1];
    VectorXd wt = VectorXd::Zero(N);  // solid-angle weight of each grid node
    for (int j = 0; j < ng; ++j)
      if (g.mu[j] > 0) wt[j] = kTwoPi * W[j] / (lo.n * lo.n * g.mu[j]);
    VectorXd& a = g.alpha;
    for (int it = 0; it < 60; ++it) {
      double worst = 0;
      for (int i = 0; i < ng; ++i) {
        if (g.mu[i] <= 0 || g.sigs[i] <= 0) continue;
        double r = 0;
        for (int j = 0; j < ng; ++j) r += ksum(j, i) * a[j] * wt[j];
        r *= a[i];
        if (r <= 0) continue;
        const double ratio = g.sigs[i] / r;
        worst = std::max(worst, std::abs(ratio - 1));
        a[i] *= std::sqrt(ratio);
      }
      if (worst < 1e-13) break;
    }
    for (int i = 0; i < N; ++i) {
      if (g.mu[i] <= 0) continue;
      double r = 0;
      for (int j = 0; j < ng; ++j) r += ksum(j, i) * a[j] * wt[j];
      if (i >= ng) {  // user node: exact one-step scaling (it does not feed back on the grid)
        a[i] = (r > 0 && g.sigs[i] > 0) ? g.sigs[i] / r : 0;
        r *= a[i];
      } else {
        r *= a[i];
      }
      g.sigt_grid[i] = std::max(0.0, g.sigt[i] - g.sigs[i] + r);
      g.sigt_max = std::max(g.sigt_max, g.sigt_grid[i]);
    }
    (void)wt;
  }

  // User-node data for the exact single scattering and the grid's own single scattering.
  out.mu_user.assign(static_cast<size_t>(nu) * num_layers, 0);
  out.sigt_user.assign(static_cast<size_t>(nu) * num_layers, 0);
  for (int u = 0; u < nu; ++u)
    for (int L = 0; L < num_layers; ++L) {
      out.mu_user[u * num_layers + L] = lg[L].mu[ng + u];
      out.sigt_user[u * num_layers + L] = lg[L].sigt[ng + u];
    }

  auto substrate_specular = [&](double mu, double n) { return SubstrateSpecular(sub, out.substrate_eta, mu, n); };
  struct Start {
    double d0 = 0;
    int nd = 0;
    VectorXd kk, e;
    // The thin start's R and T without their kernel: R(k, i) = pr(k, i) K_r,m(k, i), and likewise T
    // (plus diag e). They do not depend on the Fourier order, so the path integrals are done once.
    MatrixXd pr, pt;
    // The same without the path integrals: the generator per unit thickness (SolveSlabExactly).
    MatrixXd pre;
  };
  std::vector<Start> starts(num_sub);
  // For sublayers meant to be solved exactly: the start of the doubling they fall back to, 64 times
  // thinner. The fallback serves the orders the exact solution cannot (a conservative medium's m = 0); its
  // start error would not cancel against the exact orders' (it does, largely, between doubled orders) and a
  // remainder that is a small difference of large Fourier terms would carry it.
  std::vector<Start> starts_fine(num_sub);
  // grid_ext: the grid's extinction; exact (per flattened sublayer, may be empty): the sublayer was solved
  // exactly in depth, so its unscattered beam carries no start correction.
  auto make_env = [&](int node, bool grid_ext, const std::vector<char>& exact) {
    std::vector<double> k(num_sub), mu(num_layers);
    for (int L = 0; L < num_layers; ++L) mu[L] = lg[L].mu[node];
    for (int q = 0; q < num_sub; ++q) {
      const int L = index.layer_of[q];
      const Sublayer& sl = layers[L].sublayers[q - index.first[L]];
      k[q] = (grid_ext ? lg[L].sigt_grid[node] : lg[L].sigt[node]) * sl.scale / mu[L];
      const bool exact_q = !exact.empty() && exact[q] == 1;
      const Start& st_q = (!exact.empty() && exact[q] == 2) ? starts_fine[q] : starts[q];
      if (grid_ext && !exact_q && st_q.e.size() > 0 && st_q.e[node] > 0) k[q] = -std::log(st_q.e[node]) / st_q.d0;
    }
    const double mu_air = std::sqrt(std::max(0.0, 1 - grid.s[node] * grid.s[node]));
    return MakeSpecularEnv(mu_air, mu, std::move(k), n_layer, substrate_specular(mu[num_layers - 1], n_layer[num_layers - 1]),
                           layers, index);
  };
  // Start of the doubling of each scattering sublayer: thickness d0 = d / 2^nd, and the unscattered
  // transmission E of the thin start (the same for every Fourier order: it is the delta part).
  // size_only: just the thickness d0 and the number of doublings nd (a sublayer that will be solved
  // exactly, or doubled from the finer start, never reads the rest of this one).
  auto thin_start = [&](int L, const Sublayer& sl, double tau0, Start* s0, bool size_only) {
    const LayerGrid& g = lg[L];
    const LayerOptics& lo = out.optics[L];
    s0->kk.resize(N);
    for (int k = 0; k < N; ++k) s0->kk[k] = g.mu[k] > 0 ? sl.scale * g.sigt_grid[k] / g.mu[k] : 0;
    if (!lo.scatters() || sl.scale <= 0) return;
    // The initial sublayer must be optically thin along every direction, grazing ones included.
    const double sig_max = s0->kk.maxCoeff();
    const double d = sl.thickness_um;
    s0->d0 = d;
    if (std::isinf(d)) {
      s0->d0 = tau0 / std::max(sig_max, 1e-300);
    } else if (sig_max * d > tau0) {
      s0->nd = static_cast<int>(std::ceil(std::log2(sig_max * d / tau0)));
      s0->d0 = std::ldexp(d, -s0->nd);
    }
    if (size_only) return;
    const double d0 = s0->d0;
    // The single-scattering start misses light scattered twice inside the thin sublayer (O(d0^2)); the
    // scattering share of what it attenuated on the way out goes back into the unscattered beam, so that
    // the discrete problem conserves energy (a conservative medium stays conservative through any number
    // of doublings). The grid's own single scattering then uses the matching effective extinction.
    const double inv_n2 = 1 / (lo.n * lo.n);
    const MatrixXd& kr = k0[L][0];
    const MatrixXd& kt = k0[L][1];
    s0->e.setZero(N);
    for (int i = 0; i < N; ++i) {
      if (g.mu[i] <= 0) continue;
      const double e = std::exp(-s0->kk[i] * d0);
      double scattered = 0;
      for (int k = 0; k < ng; ++k) {
        if (g.mu[k] <= 0) continue;
        const double pre = kTwoPi * sl.scale * inv_n2 / (g.mu[i] * g.mu[k]) * W[k];
        scattered += pre * g.alpha[i] * g.alpha[k] *
                     (kr(k, i) * PathIntegral(s0->kk[i] + s0->kk[k], d0) +
                      kt(k, i) * CrossIntegral(s0->kk[i], s0->kk[k], d0));
      }
      const double sig_a = g.sigt[i] - g.sigs[i];
      const double albedo = g.sigt_grid[i] > 0 ? std::clamp((g.sigt_grid[i] - sig_a) / g.sigt_grid[i], 0.0, 1.0) : 0;
      const double missing = std::max(0.0, albedo * (1 - e) - scattered);
      s0->e[i] = std::min(1.0, e + albedo * missing);
    }
    s0->pr.setZero(N, N);
    s0->pt.setZero(N, N);
    s0->pre.setZero(N, N);
    for (int i = 0; i < N; ++i) {
      if (g.mu[i] <= 0) continue;
      for (int k = 0; k < N; ++k) {
        if (g.mu[k] <= 0) continue;
        const double pre = kTwoPi * sl.scale * inv_n2 / (g.mu[i] * g.mu[k]) * W[i] * g.alpha[i] * g.alpha[k];
        s0->pre(k, i) = pre;
        s0->pr(k, i) = pre * PathIntegral(s0->kk[i] + s0->kk[k], d0);
        s0->pt(k, i) = pre * CrossIntegral(s0->kk[i], s0->kk[k], d0);
      }
    }
  };
  for (int q = 0; q < num_sub; ++q) {
    const int L = index.layer_of[q];
    const Sublayer& sl = layers[L].sublayers[q - index.first[L]];
    thin_start(L, sl, o.sublayer_optical_depth, &starts[q], true);
    if (o.exact_thick_sublayers && (std::isinf(sl.thickness_um) || starts[q].nd >= kMinDoublingsForExact))
      thin_start(L, sl, o.sublayer_optical_depth / 64, &starts_fine[q], false);
    else
      thin_start(L, sl, o.sublayer_optical_depth, &starts[q], false);
  }

  out.env.clear();
  for (int u = 0; u < nu; ++u) out.env.push_back(make_env(ng + u, false, {}));

  // Diagonal interface operators at every node between media n_a (above) and n_b (below).
  // Layer index -1 is air, num_layers the transparent substrate.
  auto interface_ops = [&](int La, int Lb, VectorXd* ra, VectorXd* rb, VectorXd* t) {
    const double n_a = La < 0 ? 1.0 : n_layer[La];
    const double n_b = Lb >= num_layers ? sub.n : n_layer[Lb];
    ra->setZero(N);
    rb->setZero(N);
    t->setZero(N);
    for (int k = 0; k < N; ++k) {
      const bool ea = La < 0 ? grid.s[k] < 1 : lg[La].mu[k] > 0;
      const bool eb = Lb >= num_layers ? grid.s[k] < sub.n : lg[Lb].mu[k] > 0;
      if (ea && eb) {
        const double r = FresnelDielectric(grid.Mu(k, n_a), n_b / n_a);
        (*ra)[k] = (*rb)[k] = r;
        (*t)[k] = 1 - r;
      } else if (ea) {
        (*ra)[k] = 1;
      } else if (eb) {
        (*rb)[k] = 1;
      }
    }
  };

  // One Fourier order of the whole stack.
  const bool want_t = solve->totals && transparent;
  // Kernel Fourier coefficients of order m per scattering layer (reflection, transmission), unscaled.
  // Orders m >= 1 come in blocks of kOrderBlock: one matrix product of the samples (N^2 x J) with the
  // block's cosines (J x kOrderBlock) instead of one matrix-vector product per order, which streams the
  // samples from memory once per block rather than once per order.
  using Kernels = std::vector<std::array<MatrixXd, 2>>;
  constexpr int kOrderBlock = 8;
  struct OrderBlock {
    int m0 = -1;
    std::array<MatrixXd, 2> coef;  // (pairs x kOrderBlock), column b is order m0 + b
    // The pairs whose samples vary with the azimuth, and those samples gathered (rows x J): a sample row
    // that is constant (an isotropic pigment's, or all zero: a narrow lobe's transmission kernel) has no
    // orders m >= 1 (the trapezoid rule's cosines sum to zero), so it is left out of the products.
    std::array<std::vector<int>, 2> varying;
    std::array<RowMajor, 2> gathered;
  };
  std::vector<OrderBlock> blocks(num_layers);
  // A layer none of whose sample rows varies with the azimuth (isotropic pigments only) has no kernel of
  // order m >= 1: for those orders it only attenuates, exactly, and is not solved.
  std::vector<char> azimuth_free(num_layers, 0);
  for (int L = 0; L < num_layers; ++L) {
    if (!out.optics[L].scatters()) continue;
    OrderBlock& blk = blocks[L];
    for (int t = 0; t < 2; ++t) {
      const std::vector<double>& samples = t == 0 ? lg[L].samples_r : lg[L].samples_t;
      const long pairs = static_cast<long>(N) * (N + 1) / 2;
      for (long r = 0; r < pairs; ++r) {
        const double* row = &samples[static_cast<size_t>(r) * J];
        bool varies = false;
        for (int j = 1; j < J && !varies; ++j) varies = row[j] != row[0];
        if (varies) blk.varying[t].push_back(static_cast<int>(r));
      }
      blk.gathered[t].resize(static_cast<long>(blk.varying[t].size()), J);
      for (size_t q = 0; q < blk.varying[t].size(); ++q)
        blk.gathered[t].row(static_cast<long>(q)) =
            Eigen::Map<const Eigen::RowVectorXd>(&samples[static_cast<size_t>(blk.varying[t][q]) * J], J);
    }
    azimuth_free[L] = blk.varying[0].empty() && blk.varying[1].empty();
  }
  auto kernels_of_order = [&](int m) {
    Kernels km(num_layers);
    for (int L = 0; L < num_layers; ++L) {
      if (!out.optics[L].scatters()) continue;
      if (m == 0) {
        km[L] = k0[L];
        continue;
      }
      if (azimuth_free[L]) continue;
      OrderBlock& blk = blocks[L];
      if (blk.m0 < 0 || m < blk.m0 || m >= blk.m0 + kOrderBlock) {
        blk.m0 = m;
        const MatrixXd c = cosines(m, kOrderBlock);
        for (int t = 0; t < 2; ++t) {
          blk.coef[t] = MatrixXd::Zero(static_cast<long>(N) * (N + 1) / 2, kOrderBlock);
          if (blk.varying[t].empty()) continue;
          const MatrixXd v = blk.gathered[t] * c;
          for (size_t q = 0; q < blk.varying[t].size(); ++q) blk.coef[t].row(blk.varying[t][q]) = v.row(static_cast<long>(q));
        }
      }
      for (int t = 0; t < 2; ++t) km[L][t] = unpack(blk.coef[t], m - blk.m0);
    }
    return km;
  };
  // The adding computes only what is read of the user nodes (adding.h).
  const UserNodes users{ng, n_in, n_out};
  // Sublayers that the last solve_order solved exactly in depth rather than by doubling.
  std::vector<char> exact_depth(num_sub, 0);
  auto solve_order = [&](int m, const Kernels& km, StackBelow* st) {
    std::fill(exact_depth.begin(), exact_depth.end(), 0);
    const int Lb = num_layers - 1;
    const double nb = n_layer[Lb];
    st->r_top = MatrixXd::Zero(N, N);
    if (want_t) st->t_down = MatrixXd::Zero(N, N);
    switch (sub.kind) {
      case SubstrateKind::kBlack:
        break;
      case SubstrateKind::kConductor:
        for (int k = 0; k < N; ++k)
          if (lg[Lb].mu[k] > 0) st->r_top(k, k) = substrate_specular(lg[Lb].mu[k], nb);
        break;
      case SubstrateKind::kLambertian:
        if (m == 0) {
          const double a = std::clamp(sub.albedo(lambda), 0.0, 1.0);
          for (int i = 0; i < N; ++i)
            for (int k = 0; k < N; ++k)
              if (lg[Lb].mu[i] > 0 && lg[Lb].mu[k] > 0) st->r_top(k, i) = 2 * a * W[i] / (nb * nb);
        }
        break;
      case SubstrateKind::kTransparent: {
        VectorXd ra, rb, t;
        interface_ops(Lb, num_layers, &ra, &rb, &t);
        st->r_top.diagonal() = ra;
        if (want_t) st->t_down.diagonal() = t;
        break;
      }
    }
    for (int L = num_layers - 1; L >= 0; --L) {
      const LayerOptics& lo = out.optics[L];
      const LayerGrid& g = lg[L];
      const auto& subs = layers[L].sublayers;
      for (int q = static_cast<int>(subs.size()) - 1; q >= 0; --q) {
        const double d = subs[q].thickness_um, sc = subs[q].scale;
        VectorXd kk(N);
        for (int k = 0; k < N; ++k) kk[k] = g.mu[k] > 0 ? sc * g.sigt_grid[k] / g.mu[k] : 0;
        const bool scat = lo.scatters() && sc > 0 && !(m > 0 && azimuth_free[L]);
        if (!scat) {
          // Its unscattered beam is the plain exponential (no thin start), as for an exact sublayer.
          if (lo.scatters()) exact_depth[index.first[L] + q] = 1;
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
        const int qf = index.first[L] + q;
        const bool eligible = o.exact_thick_sublayers && starts_fine[qf].e.size() > 0;
        const Start& s0 = eligible ? starts_fine[qf] : starts[qf];
        const int nd = s0.nd;
        const bool semi_infinite = std::isinf(d);
        // A thick sublayer: exactly in depth from its generator's modes, when usable.
        if (eligible) {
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
          if (SolveSlabExactly(gen, d, &Rl, &Tl) || SolveConservativeSlab(gen, d, &Rl, &Tl)) {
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
            exact_depth[qf] = 1;
            if (semi_infinite) {
              st->r_top = R;
              if (want_t) st->t_down.setZero();
            } else {
              AddSymmetricOnTop(R, T, users, st);
            }
            continue;
          }
        }
        // Thin sublayer of thickness d0 = d / 2^nd with single scattering, then doubling.
        if (eligible) exact_depth[qf] = 2;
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
          continue;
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
      // Interface above this layer.
      VectorXd ra, rb, t;
      interface_ops(L - 1, L, &ra, &rb, &t);
      // Two layers of the same index, holding the same directions, meet without an interface.
      bool same_medium = L > 0 && n_layer[L - 1] == n_layer[L];
      for (int k = 0; same_medium && k < N; ++k) same_medium = (lg[L - 1].mu[k] > 0) == (lg[L].mu[k] > 0);
      if (!same_medium) AddInterfaceOnTop(ra, rb, t, users, st);
    }
  };

  if (solve->totals) {
    StackBelow st;
    solve_order(0, kernels_of_order(0), &st);
    out.grid_r0 = st.r_top;
    out.grid_t0 = want_t ? st.t_down : MatrixXd();
    out.orders = 1;
    return;
  }

  // Grid single scattering at the user pairs for order m (same kernel, extinction and truncation as the
  // grid), in BRDF units: ss(o, i) = sum over layers of K_r,m(o, i) C_r(o, i) + K_t,m(o, i) C_t(o, i).
  // The depth factors C (path integrals through the specular environments) do not depend on the order,
  // only on which sublayers it solved exactly (exact_depth, the same for most orders): made once per
  // pattern.
  struct DepthFactors {
    std::vector<char> pattern;
    std::vector<std::array<MatrixXd, 2>> c;  // per layer: C_r, C_t (n_out x n_in)
  };
  std::vector<DepthFactors> depth_factors;
  auto depth_factors_for = [&](const std::vector<char>& pattern) -> const DepthFactors& {
    for (const DepthFactors& df : depth_factors)
      if (df.pattern == pattern) return df;
    DepthFactors df;
    df.pattern = pattern;
    df.c.resize(num_layers);
    std::vector<SpecularEnv> env_grid;
    for (int u = 0; u < nu; ++u) env_grid.push_back(make_env(ng + u, true, pattern));
    for (int L = 0; L < num_layers; ++L) {
      const LayerOptics& lo = out.optics[L];
      if (!lo.scatters()) continue;
      const LayerGrid& g = lg[L];
      MatrixXd cr = MatrixXd::Zero(n_out, n_in), ct = MatrixXd::Zero(n_out, n_in);
      for (int a = 0; a < n_in; ++a)
        for (int b = 0; b < n_out; ++b) {
          const int i = ng + a, k = ng + n_in + b;
          const double scale = g.alpha[i] * g.alpha[k] / (lo.n * lo.n * g.mu[i] * g.mu[k]);
          const SpecularEnv& ei = env_grid[a];
          const SpecularEnv& eo = env_grid[n_in + b];
          double acc_r = 0, acc_t = 0;
          for (int q = index.first[L]; q < index.first[L] + static_cast<int>(layers[L].sublayers.size()); ++q) {
            const Sublayer& sl = layers[L].sublayers[q - index.first[L]];
            if (sl.scale <= 0) continue;
            const double P = PathIntegral(ei.k[q] + eo.k[q], sl.thickness_um);
            const double Q = CrossIntegral(ei.k[q], eo.k[q], sl.thickness_um);
            acc_r += sl.scale * (ei.a_down[q] * eo.a_down[q] + ei.a_up[q] * eo.a_up[q]) * P;
            acc_t += sl.scale * (ei.a_down[q] * eo.a_up[q] + ei.a_up[q] * eo.a_down[q]) * Q;
          }
          cr(b, a) = acc_r * scale;
          ct(b, a) = acc_t * scale;
        }
      df.c[L] = {std::move(cr), std::move(ct)};
    }
    depth_factors.push_back(std::move(df));
    return depth_factors.back();
  };
  auto grid_single = [&](const Kernels& km) {
    MatrixXd ss = MatrixXd::Zero(n_out, n_in);
    if (!o.exact_single_scattering) return ss;
    const DepthFactors& df = depth_factors_for(exact_depth);
    for (int L = 0; L < num_layers; ++L) {
      if (!out.optics[L].scatters() || km[L][0].size() == 0) continue;  // no kernel of this order
      ss += km[L][0].block(ng + n_in, ng, n_out, n_in).cwiseProduct(df.c[L][0]) +
            km[L][1].block(ng + n_in, ng, n_out, n_in).cwiseProduct(df.c[L][1]);
    }
    return ss;
  };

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
  std::vector<double> y_node(nu, 0.0);
  const bool compensate = o.correlated_paths && o.exact_single_scattering && any_flakes && !solve->totals;
  auto phantom_compensation = [&](const Kernels& km, const StackBelow& st) {
    const int ne = grid.num_escape;
    std::vector<SpecularEnv> env(N);
    for (int k = 0; k < ne; ++k) env[k] = make_env(k, true, exact_depth);
    for (int u = 0; u < nu; ++u) env[ng + u] = make_env(ng + u, true, exact_depth);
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
            const double ti = grid.s[i] / (out.optics[L].n * lg[L].mu[i]), tk = grid.s[k] / (out.optics[L].n * lg[L].mu[k]);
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
      y_node[u] = std::clamp(0.5 * q * phi / rest, 0.0, 0.5);
    }
  };

  out.ms.clear();
  double scale = 0;
  MatrixXd pair_scale;
  int quiet = 0;
  const bool fixed_orders = !o.fourier_orders.empty();
  const int orders = fixed_orders ? o.fourier_orders[l] : o.max_fourier_orders;
  for (int m = 0; m < orders; ++m) {
    StackBelow st;
    const Kernels km = kernels_of_order(m);
    solve_order(m, km, &st);
    MatrixXd f(n_out, n_in);
    for (int a = 0; a < n_in; ++a)
      for (int b = 0; b < n_out; ++b) f(b, a) = st.r_top(ng + n_in + b, ng + a) / (kTwoPi * W[ng + a]);
    if (m == 0) scale = f.cwiseAbs().maxCoeff();
    if (m == 0 && solve->polar_nodes > 0) {
      // Each node pair converges relative to its own value (down to 1e-3 of the largest): the nodes span
      // the whole hemisphere, and grazing values are orders of magnitude below normal ones.
      pair_scale = f.cwiseAbs().cwiseMax(std::max(1e-3 * scale, 1e-300));
    }
    if (m == 0 && compensate) phantom_compensation(km, st);
    f -= grid_single(km);
    const double change = (m == 0 ? 1 : 2) * f.cwiseAbs().maxCoeff();
    const bool converged = solve->polar_nodes > 0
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

double FastModel::Impl::ExactSingle(const PerLambda& pl, const Query& q, const double* mu_i, const double* mu_o,
                                   const SpecularEnv& ei, const SpecularEnv& eo) const {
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

double FastModel::Impl::SubstrateDirect(const PerLambda& pl, const SpecularEnv& ei, const SpecularEnv& eo) const {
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

double FastModel::Impl::SubstrateHotSpot(const PerLambda& pl, const Query& q, const double* mu_i, const double* mu_o,
                                         const SpecularEnv& ei, const SpecularEnv& eo) const {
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
  for (size_t m = 0; m < orders; ++m) (*weight)[m] = (m == 0 ? 1.0 : 2.0) * std::cos(static_cast<double>(m) * dphi);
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
                                ? ExactSingle(pl, q, &pl.mu_user[ui * num_layers], &pl.mu_user[uo * num_layers],
                                              pl.env[ui], pl.env[uo])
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
        for (int b = 0; b < M; ++b) stacked[l](static_cast<long>(m) * M + b, a) = pl.ms[m](at_out[b], at_in[a]);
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
        for (long m = 0; m < orders; ++m)
          r += weight(m, cc) * t.col(cc).segment(m * M, M).dot(wo.col(cc));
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
          const double r_sub =
              SubstrateSpecular(paint->substrate, pl.substrate_eta, mu[num_layers - 1], n_layer[num_layers - 1]);
          FillSpecularEnv(std::sqrt(std::max(0.0, 1 - s * s)), std::span<const double>(mu, num_layers), k, n_layer,
                          r_sub, layers, index, &scratch, side == 0 ? &env_i : &env_o);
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
  if (!(fourier_tolerance > 0 && fourier_tolerance < 1)) return Status::Error("fourier_tolerance: must be in (0, 1)");
  if (max_fourier_orders < 1 || max_fourier_orders > 2048) return Status::Error("max_fourier_orders: must be in [1, 2048]");
  if (max_exact_polar_angles < 2 || max_exact_polar_angles > 4096)
    return Status::Error("max_exact_polar_angles: must be in [2, 4096]");
  if (polar_nodes != 0 && (polar_nodes < 4 || polar_nodes > 128))
    return Status::Error("polar_nodes: must be 0 or in [4, 128]");
  if (!(sublayer_optical_depth > 0 && sublayer_optical_depth <= 1))
    return Status::Error("sublayer_optical_depth: must be in (0, 1]");
  if (!fourier_orders.empty() && fourier_orders.size() != wavelengths.size())
    return Status::Error("fourier_orders: has " + std::to_string(fourier_orders.size()) + " counts; expected none or one per wavelength (" +
                         std::to_string(wavelengths.size()) + ")");
  for (int k : fourier_orders)
    if (k < 1 || k > max_fourier_orders) return Status::Error("fourier_orders: each count must be in [1, max_fourier_orders]");
  if (azimuth_samples < 8 || azimuth_samples % 2 != 0 || azimuth_samples > 1 << 16)
    return Status::Error("azimuth_samples: must be even and in [8, 65536]");
  if (azimuth_samples < 2 * max_fourier_orders)
    return Status::Error("azimuth_samples: must be at least 2 * max_fourier_orders");
  if (profile_sublayers < 0 || profile_sublayers > 256) return Status::Error("profile_sublayers: must be in [0, 256]");
  if (threads < 0) return Status::Error("threads: must be >= 0");
  if (!(scattering_scale > 0 && scattering_scale <= 1)) return Status::Error("scattering_scale: must be in (0, 1]");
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
    return Status::Error("fast model options: grid_cut_layers has " + std::to_string(options.grid_cut_layers.size()) +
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
    for (double lambda : effective.wavelengths.nm()) im.polar_ok = im.polar_ok && layer.binder.n(lambda) >= kMinPolarIndex;
  // Two flakes have the same optics when they have the same stack or mirror material (no tabulated
  // reflectance) in binders of the same dispersion.
  auto same_optics = [](const Flake& a, const Binder& ba, const Flake& b, const Binder& bb) {
    if (a.kind != b.kind || a.reflectance || b.reflectance || a.material != b.material) return false;
    if (ba.cauchy_a != bb.cauchy_a || ba.cauchy_b_um2 != bb.cauchy_b_um2 || ba.cauchy_c_um4 != bb.cauchy_c_um4)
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
    const int p = layer.depth_profile.IsUniform() || options.profile_sublayers == 0 ? 1 : options.profile_sublayers;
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
    const int ng = pl.num_grid, ne = pl.num_escape, i = ng;
    double r = 0;
    for (int k = 0; k < ne; ++k) r += pl.grid_r0(k, i) * pl.w[k];
    r /= pl.w[i];
    t.r_sce[l] = r;
    t.r_sci[l] = r + pl.grid_r0(i, i);
    double rd = 0;
    for (int j = 0; j < ne; ++j)
      for (int k = 0; k < ne; ++k) rd += pl.w[k] * pl.grid_r0(k, j);
    t.rd_sci[l] = 2 * rd;
    if (pl.grid_t0.size() > 0) {
      double tt = 0, td = 0;
      for (int k = 0; k < ng; ++k)
        if (pl.s[k] < pl.n_sub) tt += pl.grid_t0(k, i) * pl.w[k];
      t.t[l] = tt / pl.w[i] + pl.grid_t0(i, i);
      for (int j = 0; j < ne; ++j)
        for (int k = 0; k < ng; ++k)
          if (pl.s[k] < pl.n_sub) td += pl.w[k] * pl.grid_t0(k, j);
      t.td[l] = 2 * td;
    }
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

FastModelOptions FixedGridFor(const Paint& paint, const FastModelOptions& options, std::span<const Geometry> geometries) {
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
    if (paint.substrate.kind == SubstrateKind::kTransparent && claim(paint.substrate.n)) cut[num_layers] = true;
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
  auto m = FastModel::Create(paint, options);
  if (!m.ok()) return m.status();
  return std::unique_ptr<SpectralBrdf>(std::move(m).value());
}

}  // namespace nacre::fast
