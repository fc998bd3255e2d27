// The full paint model (Ershov, Kolchin & Myszkowski, Eurographics 2001, "the full model"): a Monte Carlo
// random walk of light through the layered paint, with the flakes as explicit discs in a laterally periodic
// cell (FlakeTreatment::kExplicit), or, for checking the fast model's numerics, with the flakes as a
// continuous medium carrying exactly the fast model's physics (FlakeTreatment::kImplicit, "mc-implicit").
//
// Estimator (docs/model-full.md): the BRDF averaged uniformly over the solid angle of a cone of half-angle
// cone_half_angle_deg around each requested wo (the detector's aperture), from (a) the light leaving the
// top within the cone and (b) next-event estimates toward a random direction of the cone at every event
// with a smooth angular kernel (pigment scattering, a Lambertian substrate, implicit flakes). Both are
// unbiased for the cone average; the standard error comes from the spread of the independent paths (or,
// with explicit flakes, of independent batches, each with its own flake realisation).
//
// Runs are deterministic for a given seed whatever the thread count: a path's random numbers come from
// hash(seed, incidence, wavelength group, path index) and batch tallies are summed in batch order. The
// stopping rule (target relative error, checked at fixed round boundaries) is deterministic too; a time
// budget is not.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "base/status.h"
#include "model/core/brdf.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"

namespace nacre {

// Changes with every change of the code that alters the model's values (beyond its statistical error), so
// that results kept on disk (`nacre sim --model full`'s cache) are not reused across it.
inline constexpr int kFullModelRevision = 1;

enum class FlakeTreatment { kExplicit, kImplicit };
const char* ToString(FlakeTreatment t);  // "explicit", "implicit"
StatusOr<FlakeTreatment> FlakeTreatmentFromString(const std::string& s);

// How explicit flakes are placed in each realisation (docs/model-full.md): independent uniform positions
// (discs may interpenetrate), or random sequential addition of discs that intersect no other (a hard core
// with the flakes' thickness; each disc keeps its drawn normal and diameter, only its position is redrawn,
// at most 1000 times).
enum class FlakePlacementMode { kIndependent, kNonOverlapping };
const char* ToString(FlakePlacementMode m);  // "independent", "non-overlapping"
StatusOr<FlakePlacementMode> FlakePlacementModeFromString(const std::string& s);

struct MonteCarloOptions {
  FlakeTreatment flakes = FlakeTreatment::kExplicit;
  FlakePlacementMode placement = FlakePlacementMode::kIndependent;  // explicit flakes only
  std::vector<double> wavelengths_nm;  // empty: the default grid 380-780 nm every 10 nm
  double cone_half_angle_deg = 2.0;    // detector cone, (0, 20]
  // Source divergence: each path's incidence is drawn uniformly over the solid angle of a cone of this
  // half-angle around the requested wi (directions below the horizon are redrawn), so a result is the
  // BRDF averaged uniformly over both cones, as a gonioreflectometer measures it (model/core/aperture.h
  // averages the same way by quadrature). [0, 20]; 0: a collimated source.
  double source_half_angle_deg = 0;
  uint64_t seed = 1;
  // Stop once every query's relative standard error (of its spectral mean) is at or below this, checked
  // after each round of paths_per_round paths. 0 disables the test (then max_paths or the time budget
  // stops the run).
  double target_rel_error = 0.01;
  double time_budget_s = 0;      // per incidence direction; 0: none (not deterministic when it stops a run)
  uint64_t min_paths = 1 << 16;  // per incidence direction and wavelength group
  uint64_t max_paths = 1ull << 24;  // idem
  uint64_t paths_per_batch = 2048;  // one flake realisation per batch (explicit flakes)
  int batches_per_round = 16;
  int threads = 0;         // 0: all hardware threads
  bool progress = false;   // a progress line on stderr
  bool next_event = true;  // false: only light leaving within the cone is counted (slower)
  // Side of the periodic cell for explicit flakes; 0: automatic, max(16 diameters, 8 paint thicknesses,
  // 100 um).
  double cell_um = 0;
  // Wavelengths whose binder indices differ by less than this in every layer share their paths (the
  // index of the group's middle wavelength is used for all of them).
  double dispersion_tolerance = 1e-3;
  // Walks longer than this many events are cut (their weight is counted as truncated).
  int max_events = 100000;
};

// What a run did, per incidence direction.
struct MonteCarloStats {
  Vector3 wi;
  uint64_t paths = 0;  // summed over wavelength groups
  int wavelength_groups = 0;
  double seconds = 0;
  double max_rel_error = 0;  // largest relative standard error of a query's spectral mean
  bool reached_target = false;
  double truncated_weight = 0;  // fraction of the incident power in walks cut at max_events
  // Explicit flakes: realisations drawn, the thread time spent placing them (summed over threads), and
  // those redrawn because a hard-core placement gave up.
  uint64_t realisations = 0;
  double placement_seconds = 0;
  uint64_t placement_retries = 0;
};

struct MonteCarloResult {
  // f[q * nw + l] and its standard error u, as SpectralBrdf::EvalBatch.
  std::vector<double> f, u;
  // Per incidence direction (in order of first appearance among the queries), directional–hemispherical
  // reflectance excluding the top's mirror reflection, the power transmitted into a transparent substrate,
  // and their standard errors, [i * nw + l].
  std::vector<double> reflected, u_reflected, transmitted;
  std::vector<MonteCarloStats> stats;
};

class MonteCarloBrdf : public SpectralBrdf {
 public:
  static StatusOr<std::unique_ptr<MonteCarloBrdf>> Create(const Paint& paint,
                                                          const MonteCarloOptions& options);
  ~MonteCarloBrdf() override;

  const std::vector<double>& wavelengths_nm() const override { return wavelengths_; }
  // One query: a whole run (use EvalBatch for many queries).
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                 std::span<double> u_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override;
  std::string Name() const override;

  // The run behind EvalBatch, with its statistics and energy balance.
  MonteCarloResult Run(std::span<const Query> queries) const;
  const MonteCarloOptions& options() const { return options_; }

  struct Impl;

 private:
  MonteCarloBrdf() = default;
  MonteCarloOptions options_;
  std::vector<double> wavelengths_;
  std::unique_ptr<Impl> impl_;
};

// The full model (explicit flakes) and the implicit-flake Monte Carlo, with options.flakes overridden.
StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeFullModel(const Paint& paint, MonteCarloOptions options = {});
StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeImplicitMonteCarlo(const Paint& paint,
                                                                 MonteCarloOptions options = {});

}  // namespace nacre
