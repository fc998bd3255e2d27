#include "model/fast/slab.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "model/fast/adding.h"
#include "model/fast/internal/hg_order_zero.h"
#include "model/fast/internal/kernel_fourier.h"
#include "model/fast/internal/kernel_samples.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/order_solve.h"
#include "model/fast/internal/order_zero_totals.h"
#include "model/fast/internal/stack_grid.h"
#include "model/fast/quadrature.h"

namespace nacre::fast {

namespace {
// Optical depths from here on are solved as the semi-infinite slab. The doubling starts from a sublayer
// d / 2^n thinner than 1/262144 of a mean free path along the most grazing node, and n comes from
// log2(d * sigma_max * 262144): for depths near 1e303 that product overflows to inf and the start is
// garbage (the slab came out fully transmitting). Well below that, from 1e200 on, the finite slab's
// transmission is at most about 4 / (3 tau (1 - g)) < 1e-183 even for g = 1 - 2^-53 (conservative
// diffusion): physically it is the semi-infinite slab. (Numerically the ~700 doublings of such a depth
// round differently from the semi-infinite solve: up to 3e-4 in UR1 at 256 nodes, n = 4, albedo 1.)
constexpr double kSemiInfiniteDepth = 1e200;
// The start of the doubling the slab falls back to where its modes are not usable (a conservative slab
// that is semi-infinite or thicker than 100 mean free paths, or one too thin for them): at most 1/262144
// of a mean free path along every node: the finer start (1/64) that a FastModel of the slab's paint with
// sublayer_optical_depth 1/4096 gives a sublayer it solves exactly, so that the two agree
// (SlabTest.OrderZeroSolveAgreesWithTheWholeModel).
constexpr double kStartOpticalDepth = 1.0 / (4096 * 64);

Status Validate(const SlabSpec& spec) {
  if (!(spec.albedo >= 0 && spec.albedo <= 1)) return Status::Error("albedo: must be in [0, 1]");
  if (!(spec.optical_depth > 0)) return Status::Error("optical depth: must be > 0 or inf");
  if (!(spec.g > -1 && spec.g < 1)) return Status::Error("g: must be in (-1, 1)");
  if (!(spec.n >= 1 && spec.n <= 4)) return Status::Error("n: must be in [1, 4]");
  if (spec.n_slide != 0 && !(spec.n_slide >= 1 && spec.n_slide <= 4))
    return Status::Error("slide: index must be in [1, 4]");
  if (!(spec.mu0 > 0 && spec.mu0 <= 1)) return Status::Error("mu0: must be in (0, 1]");
  if (spec.quadrature < 2 || spec.quadrature > 256) return Status::Error("quadrature: must be in [2, 256]");
  return Status::Ok();
}

// The stack that StackGrid points into: the slab between its slides (a semi-infinite slab has none below),
// one sublayer a layer, over a transparent substrate of index 1 (air).
struct SlabStack {
  std::vector<LayerSpec> layers;
  StackIndex index;
  Substrate sub;
  std::vector<LayerOptics> optics;
  int slab = 0;  // the slab's layer
};

void MakeStack(const SlabSpec& spec, double depth, SlabStack* s) {
  auto add = [&](double thickness, double n) {
    s->index.first.push_back(static_cast<int>(s->layers.size()));
    s->index.layer_of.push_back(static_cast<int>(s->layers.size()));
    s->layers.push_back({{{thickness, 1.0}}});
    LayerOptics lo;
    lo.n = n;
    s->optics.push_back(lo);
  };
  // Unit extinction per um: the slab's thickness is its optical depth. A slide does not attenuate, so its
  // thickness is immaterial.
  if (spec.n_slide != 0) add(1, spec.n_slide);
  s->slab = static_cast<int>(s->layers.size());
  add(depth, spec.n);
  if (spec.n_slide != 0 && !std::isinf(depth)) add(1, spec.n_slide);
  LayerOptics& lo = s->optics[s->slab];
  lo.sigma_a = 1 - spec.albedo;
  if (spec.albedo > 0) lo.hg.emplace_back(spec.albedo, std::clamp(spec.g, -kMaxAbsHgG, kMaxAbsHgG));
  s->sub.kind = SubstrateKind::kTransparent;
  s->sub.n = 1;
}

// The direction grid (quadrature.h) cut at 1, at the slab's index when it scatters (no direction beyond
// it is reached: the grid's cap) and at every slide index below that cap, with the incidence s_i as the one
// user node; and each layer's cosines and coefficients on it. Every grid node exists in the slab (s < cap),
// so wherever a node exists it belongs to a run of layers that holds the slab or reaches air: no node is
// dropped (stack_grid.h, LiveNodes).
void MakeGrid(const SlabSpec& spec, const SlabStack& s, StackGrid* sg) {
  const double n_cap = s.optics[s.slab].scatters() ? std::max(1.0, spec.n) : 1.0;
  std::vector<double> cuts;
  for (const LayerOptics& lo : s.optics)
    if (lo.n <= n_cap) cuts.push_back(lo.n);
  cuts.push_back(n_cap);
  const bool mismatched = spec.n != 1 || (spec.n_slide != 0 && spec.n_slide != 1);
  const int escape = mismatched ? (spec.quadrature + 1) / 2 : spec.quadrature;
  sg->grid = MakeDirectionGrid(cuts, escape, std::max(1, spec.quadrature / 2));
  sg->grid.AddUserNode(std::min(1.0, std::sin(std::acos(spec.mu0))));
  sg->layers = &s.layers;
  sg->index = &s.index;
  sg->sub = &s.sub;
  sg->optics = &s.optics;
  sg->num_layers = static_cast<int>(s.layers.size());
  sg->num_sub = sg->num_layers;
  for (const LayerOptics& lo : s.optics) sg->n_layer.push_back(lo.n);
  sg->N = sg->grid.size();
  sg->ng = sg->grid.num_grid;
  sg->n_in = sg->nu = 1;
  // The slab's kernel is its phase function's azimuthal mean (OrderZeroKernels), so every layer is sampled
  // without the azimuth samples of the whole model's kernel.
  sg->lg.resize(sg->num_layers);
  const std::vector<char> every_node(sg->N, 1);
  for (int L = 0; L < sg->num_layers; ++L)
    SampleLayerWithoutKernel(s.optics[L], every_node, sg->grid, &sg->lg[L]);
}

// The slab's order-0 kernels on the grid, straight from the azimuthal mean of its phase function
// (hg_order_zero.h), renormalised as the fast model's are (kernel_fourier.h: with one "azimuth sample",
// which the trapezoid rule returns unchanged, the packed samples are already the order-0 coefficients).
void OrderZeroKernels(const SlabStack& s, StackGrid* sg) {
  const int N = sg->N, L = s.slab;
  const LayerOptics& lo = s.optics[L];
  LayerGrid& g = sg->lg[L];
  const auto [sigma_s, hg_g] = lo.hg[0];
  const size_t pairs = static_cast<size_t>(N) * (N + 1) / 2;
  g.samples_r.assign(pairs, 0.0);
  g.samples_t.assign(pairs, 0.0);
  for (int k = 0; k < N; ++k) {
    if (g.mu[k] <= 0) continue;
    for (int i = 0; i <= k; ++i) {
      if (g.mu[i] <= 0) continue;
      const double z = g.mu[i] * g.mu[k], r = (sg->grid.s[i] / lo.n) * (sg->grid.s[k] / lo.n);
      const size_t idx = static_cast<size_t>(k) * (k + 1) / 2 + i;
      g.samples_r[idx] = lo.kernel_scale * sigma_s * HenyeyGreensteinOrderZero(hg_g, -z, r);
      g.samples_t[idx] = lo.kernel_scale * sigma_s * HenyeyGreensteinOrderZero(hg_g, z, r);
    }
  }
  sg->k0.resize(sg->num_layers);
  sg->k0[L] = RenormaliseOrderZero(KernelFourier{N, 1, 1}, lo, sg->grid.w, sg->ng, &g);
}

// UR1, UT1 at the user node and URU, UTU over the air nodes, as FastModel::Totals reads them.
SlabResult TotalsOf(const StackGrid& sg, const StackBelow& st) {
  const OrderZeroTotals t =
      SumOrderZero(st.r_top, &st.t_down, sg.grid.w, sg.grid.s, sg.sub->n, sg.ng, sg.grid.num_escape, sg.ng);
  return {t.r_sci, t.t, t.rd_sci, t.td};
}

}  // namespace

StatusOr<SlabResult> SolveSlab(const SlabSpec& spec) {
  NACRE_RETURN_IF_ERROR(Validate(spec));
  const double depth =
      spec.optical_depth >= kSemiInfiniteDepth ? std::numeric_limits<double>::infinity() : spec.optical_depth;
  SlabStack stack;
  MakeStack(spec, depth, &stack);
  StackGrid sg;
  MakeGrid(spec, stack, &sg);
  sg.starts.assign(sg.num_sub, Start());
  sg.starts_fine.assign(sg.num_sub, Start());
  const LayerOptics& lo = stack.optics[stack.slab];
  if (lo.scatters()) {
    OrderZeroKernels(stack, &sg);
    // The slab is solved from its modes (eigen_slab.h) whenever they are usable; SolveOrder falls back to
    // doubling from this start where they are not.
    ThinStart(sg.lg[stack.slab], lo, sg.k0[stack.slab], sg.grid.w, sg.ng,
              stack.layers[stack.slab].sublayers[0], kStartOpticalDepth, &sg.starts_fine[stack.slab], false);
  } else {
    sg.k0.resize(sg.num_layers);
  }
  std::vector<char> exact_depth(sg.num_sub, 0);
  StackBelow st;
  SolveOrder(sg, 0, sg.k0, std::vector<char>(sg.num_layers, 0), {true, true}, &exact_depth, &st);
  return TotalsOf(sg, st);
}

}  // namespace nacre::fast
