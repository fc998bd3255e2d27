// The fast paint model: the spectral BRDF of a layered paint (pigments with Henyey–Greenstein scattering,
// mirror and interference flakes, smooth interfaces, lambertian / black / conductor / transparent
// substrate) by adding-doubling in a Fourier series of the azimuth, with the light scattered once
// evaluated exactly at the requested directions. Equations, discretisation and validation: docs/model.md.
//
//   f(wi, wo) = f_single,exact(wi, wo) + [ f_grid(wi, wo) - f_single,grid(wi, wo) ]
//
// The grid solves the whole stack with the flake lobes sampled at its node pairs (renormalised to the
// true scattering totals), and with the requested directions added as zero-weight nodes (so that the first
// and last legs of every path are exact); its own single-scattering term (same kernel, same attenuation,
// same Fourier truncation) is subtracted order by order and replaced by the exact single scattering of
// the real, narrow lobes at the exact directions,
// including every path through specular reflections at interfaces, total internal reflection and a
// mirror substrate before or after the scattering event. The smooth remainder converges in a few Fourier
// orders. In flake layers the ways in and out of the light scattered once share their flakes (correlated
// paths, FastModelOptions::correlated_paths): the exact single scattering carries that, and the remainder
// gives up the light it adds (docs/model.md §1, "Correlated paths").
//
// Cost follows the request: a solve covers the distinct incidence and viewing polar angles of a batch
// (the 6 ASTM E2194 geometries need 1 + 5 user nodes), and its Fourier coefficients are cached per model
// so that any azimuth at those polar angles, or a repeated batch, costs only the exact single-scattering
// sum. Wavelengths are solved in parallel (deterministic: each wavelength is computed alone).
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/core/brdf.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"

namespace nacre::fast {

struct FastModelOptions {
  // Gauss nodes of the Snell invariant on the escape cone of air [0, 1], and on each segment above it
  // (between critical angles of the layers): see quadrature.h.
  // Defaults measured against converged runs (docs/benchmarks/fast.md §3d): with the real flake lobes the
  // error is set mostly by the trapped nodes (light held by total internal reflection between flakes and
  // the top interface), not by the escape cone, whose sharp part the exact single scattering carries. The
  // red pearl is within 0.23 % at 8 + 8 nodes, 0.50 % at the former default 12 + 6.
  int escape_nodes = 8;
  int trapped_nodes = 8;
  // The Fourier series of the smooth (multiply scattered) remainder stops when two consecutive orders
  // change no requested value by more than this fraction of the largest one.
  double fourier_tolerance = 1e-4;
  int max_fourier_orders = 48;
  // Not empty: one count per wavelength, and exactly that many orders there, without the stopping test.
  // The test makes the model jump by up to the tolerance where a change of composition adds or drops an
  // order (on the Ershov pearl, 2e-5 in one value at isolated values of the pearl coat's sigma); a fit
  // needs the same counts for every composition it tries (FixedGridFor with geometries). Each count is at
  // most max_fourier_orders.
  std::vector<int> fourier_orders;
  // Doubling starts from sublayers of at most this optical thickness (single-scattering initialisation).
  double sublayer_optical_depth = 1.0 / 512;
  // Samples of the azimuth difference for the kernel's Fourier coefficients (trapezoidal rule).
  int azimuth_samples = 128;
  // The grid's flake lobes are widened to at least this orientation spread (degrees); <= 0: the grid holds
  // the real lobes (renormalised to the true scattering totals), which is the default. Widening was the
  // default until 2026-12-14 (60° / escape_nodes); measured against converged runs it only ever made the
  // multiply scattered remainder worse: on the Ershov pearl (sigma 5°) 8 escape nodes give 6.4 % error
  // widened to 7.5° and 0.21 % with the real lobes (docs/benchmarks/fast.md §3b).
  double grid_min_sigma_deg = 0;
  // When a flake's spread is below kLobeNodeDegrees (30°) / escape_nodes, raise escape_nodes to
  // ceil(30° / sigma), up to max_auto_escape_nodes: below that the escape cone's nodes are too far apart for
  // the light a narrow lobe scatters twice (silver metallic at sigma 1.5°: 6.6 % error on 12 escape nodes,
  // 0.04 % on 20; the trapped nodes change nothing there). Off when grid_min_sigma_deg > 0. Options() of
  // the model reports the nodes used.
  bool refine_for_narrow_lobes = true;
  int max_auto_escape_nodes = 40;
  // Which indices cut the direction grid into its segments (quadrature.h): one entry per layer, then one
  // for a transparent substrate. Empty (the default): every index up to the largest of a layer that
  // scatters, the most accurate grid for the composition at hand. A marked layer cuts the grid at its
  // current index; the largest scattering index always does. FixedGridFor marks the layers that cut the
  // grid of its start composition, so that two indices equal there stay one cut while a fit moves one of
  // them: otherwise a segment of n_trapped new nodes opens as they part, and the model jumps (by 5e-5 on
  // the Ershov pearl when its clear coat's index leaves the pearl coat's 1.45; docs/fit.md, "Derivatives").
  std::vector<bool> grid_cut_layers;
  // A depth profile scales every concentration of its layer alike, so the layer's transfer equation
  // depends on depth only through the optical depth, and the layer is exactly a uniform one at the
  // profile's mean scale (docs/model.md §1). 0: solved so, as one sublayer; p >= 1: cut into p uniform
  // sublayers with the concentrations of their mid-depth instead (a check of that reduction, p times the
  // cost).
  int profile_sublayers = 0;
  // Exact single scattering at the requested directions (the sharp/smooth split). false: the grid alone,
  // with the real lobes, which is only accurate with a very fine grid (used to test the split).
  bool exact_single_scattering = true;
  // Thick sublayers (those doubling would need several steps for) solved exactly in depth from the modes
  // of their generator (eigen_slab.h), falling back to doubling where that is not usable. false: always
  // double (used to test the two against each other).
  bool exact_thick_sublayers = true;
  // Shadow hiding in flake layers (docs/model.md §1, "Correlated paths"): the light scattered once in a
  // layer with flakes, on its way in from above and out upwards, meets the flakes that lie near both ways
  // once, not twice. Thin discs parallel to the layer, a Poisson field; the multiply scattered light stays
  // independent. false: every path independent, the physics of the implicit Monte Carlo (which the
  // fast-vs-implicit checks compare with). Part of the exact single scattering: without it
  // (exact_single_scattering = false) every path is independent.
  bool correlated_paths = true;
  // Multiplies every scattering kernel (pigments' and flakes') by s, keeping the extinction: every albedo
  // times s. A diagnostic, not a physical setting: the remainder after the exact single scattering is then
  // O(s^2) (tested), and its s^2 coefficient is the light scattered twice (docs/benchmarks/fast.md §3f).
  double scattering_scale = 1;
  // Many directions at linear cost (docs/model.md §2, "Many directions"). A batch with more distinct
  // polar angles (incidence and viewing counted together) than max_exact_polar_angles is not solved at
  // its own directions, which would make each of them a node of the solve (time growing with the cube of
  // their number): the smooth remainder is solved once, at polar_nodes Chebyshev polar angles of air over
  // [0°, 90°] (first kind), and interpolated between them in both polar angles; the exact single scattering
  // is still evaluated at every requested direction. That solve is cached like any other, so later
  // batches of any size cost only the sums. Its Fourier series stops when every node pair has converged
  // to fourier_tolerance of its own value (down to 1e-3 of the largest). polar_nodes = 0: every batch is
  // solved at its own directions. The default threshold is the polar solve's own count of user nodes
  // (2 x 16): a batch with fewer costs no more at its own directions (a fit's 6 geometries through a
  // 7-node aperture: 0.133 s an evaluation there, 0.259 s on polar nodes; docs/benchmarks/fit.md, "One
  // model evaluation" and "Tried and not kept").
  int max_exact_polar_angles = 32;
  int polar_nodes = 16;
  WavelengthGrid wavelengths = WavelengthGrid::Default();
  // Worker threads over wavelengths (and over the queries of a large batch); 0 = all hardware threads.
  int threads = 1;
  // Called after each wavelength of a solve with (wavelengths solved, wavelengths), one call at a time
  // (the model serialises them; they may come from any of its threads). A solve at 256 nodes takes
  // minutes: the command line shows its progress with this. Empty: not called.
  std::function<void(size_t done, size_t total)> solve_progress;

  // escape_nodes = trapped_nodes = n: the proportion of the defaults, which the command line's single
  // --quadrature option sets.
  void SetQuadrature(int n) {
    escape_nodes = n;
    trapped_nodes = n;
  }

  Status Validate() const;
};

// Integrated quantities at one incidence, one value per wavelength. From the grid solution (which
// conserves energy exactly in its discrete form).
struct FastTotals {
  std::vector<double> r_sci;   // directional-hemispherical reflectance, specular (delta) parts included
  std::vector<double> r_sce;   // the same without the specular parts (the top mirror and any below it)
  std::vector<double> t;       // total transmittance into a transparent substrate, else 0
  std::vector<double> rd_sci;  // bihemispherical reflectance under diffuse illumination, specular included
  std::vector<double> td;      // bihemispherical transmittance under diffuse illumination
};

// A BRDF table for rendering: f at theta_in[a], theta_out[b], phi_out[c] (phi_in = 0, degrees), layout
// f[((a * n_theta + b) * n_phi + c) * nw + l].
struct FastTable {
  std::vector<double> theta_deg;
  std::vector<double> phi_deg;
  std::vector<double> f;
};

class FastModel : public SpectralBrdf {
 public:
  static StatusOr<std::unique_ptr<FastModel>> Create(const Paint& paint, const FastModelOptions& options);
  ~FastModel() override;

  const std::vector<double>& wavelengths_nm() const override { return options_.wavelengths.nm(); }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                 std::span<double> u_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override;
  std::string Name() const override { return "fast"; }

  // The two parts of Eval for the same queries (layout as EvalBatch): the exact single scattering and
  // the grid's smooth remainder; f = single + remainder.
  void EvalParts(std::span<const Query> queries, std::span<double> single_out,
                 std::span<double> remainder_out) const;
  // Integrated reflectance and transmittance at incidence theta_i (radians, in air). From the grid, whose
  // paths are independent: the correlated paths (correlated_paths) are not in them, and Eval integrated
  // over the hemisphere differs from them by that correction for a paint with flakes.
  FastTotals Totals(double theta_i_rad) const;
  // The full table on n_theta polar angles (uniform in theta over [0, 89.9°)) and n_phi azimuths over
  // [0, 360°).
  FastTable BuildTable(int n_theta, int n_phi) const;

  const FastModelOptions& options() const { return options_; }
  const Paint& paint() const { return paint_; }
  // Fourier orders used by the last solve, max over wavelengths (for benchmarks), and at each wavelength.
  int last_fourier_orders() const;
  std::vector<int> last_fourier_orders_by_wavelength() const;

  struct Impl;

 private:
  FastModel(Paint paint, FastModelOptions options);
  Paint paint_;
  FastModelOptions options_;
  std::unique_ptr<Impl> impl_;
};

StatusOr<std::unique_ptr<SpectralBrdf>> MakeFastModel(const Paint& paint, const FastModelOptions& options);

// The options a model of `paint` is built with: `options` with the grid refined for its narrowest flake
// lobe (refine_for_narrow_lobes). FixedGridFor returns the same grid with the refinement switched off, for
// callers that evaluate many compositions and need one grid for all of them: the node count is an integer
// function of sigma, so a refined grid would make the model jump where sigma crosses 30° / k (a fit would
// see a discontinuity in its derivatives). It also keeps the start composition's cuts of the grid
// (grid_cut_layers), for the same reason, and, given the geometries a caller will ask for, the number of
// Fourier orders the start needs there at each wavelength (fourier_orders), unless the start cannot be
// modelled (then the orders stay adaptive). The fit uses the grid of its start composition.
FastModelOptions WithGridFor(const Paint& paint, const FastModelOptions& options);
FastModelOptions FixedGridFor(const Paint& paint, const FastModelOptions& options,
                              std::span<const Geometry> geometries = {});
// Whether models built with a and with b discretise alike: the same nodes, grid cuts, narrow-lobe
// refinement and Fourier order counts (FixedGridFor at a fit's solution against the options in use).
bool SameDiscretisation(const FastModelOptions& a, const FastModelOptions& b);

}  // namespace nacre::fast
