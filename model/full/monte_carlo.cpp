#include "model/full/monte_carlo.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <thread>

#include "base/threads.h"
#include "model/full/flake_field.h"
#include "model/full/flake_tables.h"
#include "model/full/rng.h"
#include "model/optics/fresnel.h"
#include "model/optics/materials.h"
#include "model/optics/scattering.h"

namespace nacre {

const char* ToString(FlakeTreatment t) {
  switch (t) {
    case FlakeTreatment::kExplicit:
      return "explicit";
    case FlakeTreatment::kImplicit:
      return "implicit";
  }
  return "?";
}

StatusOr<FlakeTreatment> FlakeTreatmentFromString(const std::string& s) {
  if (s == "explicit") return FlakeTreatment::kExplicit;
  if (s == "implicit") return FlakeTreatment::kImplicit;
  return Status::Error("'" + s + "' is not a flake treatment (expected explicit or implicit)");
}

const char* ToString(FlakePlacementMode m) {
  switch (m) {
    case FlakePlacementMode::kIndependent:
      return "independent";
    case FlakePlacementMode::kNonOverlapping:
      return "non-overlapping";
  }
  return "?";
}

StatusOr<FlakePlacementMode> FlakePlacementModeFromString(const std::string& s) {
  if (s == "independent") return FlakePlacementMode::kIndependent;
  if (s == "non-overlapping") return FlakePlacementMode::kNonOverlapping;
  return Status::Error("'" + s + "' is not a flake placement (expected independent or non-overlapping)");
}

using full::FlakeField;
using full::FlakeTables;
using full::HashWords;
using full::Rng;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kDiameterNodes = 1024;  // table of the truncated-normal diameter law

// An orthonormal basis around a unit vector (Duff et al., "Building an orthonormal basis, revisited", 2017).
void Basis(const Vector3& n, Vector3* b1, Vector3* b2) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  *b1 = Vector3(1 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  *b2 = Vector3(b, sign + n.y() * n.y() * a, -n.y());
}

Vector3 SampleHg(double g, const Vector3& w, Rng& rng) {
  double cos_t;
  const double u = rng.Uniform();
  if (std::abs(g) < 1e-4) {
    cos_t = 1 - 2 * u;
  } else {
    const double s = (1 - g * g) / (1 - g + 2 * g * u);
    cos_t = std::clamp((1 + g * g - s * s) / (2 * g), -1.0, 1.0);
  }
  const double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
  const double phi = 2 * kPi * rng.Uniform();
  Vector3 b1, b2;
  Basis(w, &b1, &b2);
  return (cos_t * w + sin_t * (std::cos(phi) * b1 + std::sin(phi) * b2)).normalized();
}

Vector3 Reflect(const Vector3& w, const Vector3& n) { return w - 2 * w.dot(n) * n; }

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// The paint, resolved onto the wavelength grid.

struct MonteCarloBrdf::Impl {
  struct PigmentData {
    double g = 0;
    std::vector<double> sigma_s;  // per wavelength, at depth-profile scale 1
  };
  struct LayerData {
    double d_um = 0;
    DepthProfile profile;
    double scale_max = 1;
    std::vector<double> n;  // binder index per wavelength
    std::vector<PigmentData> pigments;
    std::vector<double> sigma_t_pig;  // per wavelength, scale 1
    std::vector<FlakeTables> flakes;
    std::vector<full::FlakePlacement> placements;
  };
  // Wavelengths traced together: one binder index per layer.
  struct Group {
    std::vector<int> l;                  // wavelength indices
    std::vector<double> n;               // per layer
    std::vector<double> mu_pig;          // majorant of pigment extinction, per layer
    std::vector<double> mu_flake_total;  // implicit: sum of c * scale_max, per layer
  };

  FlakeTreatment mode = FlakeTreatment::kExplicit;
  std::vector<double> wl;
  std::vector<LayerData> layers;
  Substrate substrate;
  std::vector<double> albedo;             // lambertian
  std::vector<ComplexIndex> conductor_n;  // conductor
  std::vector<Group> groups;
  double cell_um = 100;
  full::PlacementRule placement;
};

MonteCarloBrdf::~MonteCarloBrdf() = default;

namespace {

using Impl = MonteCarloBrdf::Impl;

Status CheckOptions(const MonteCarloOptions& options) {
  if (!(options.cone_half_angle_deg > 0 && options.cone_half_angle_deg <= 20)) {
    return Status::Error("cone half-angle: " + std::to_string(options.cone_half_angle_deg) +
                         " deg is outside (0, 20]");
  }
  if (!(options.source_half_angle_deg >= 0 && options.source_half_angle_deg <= 20)) {
    return Status::Error("source half-angle: " + std::to_string(options.source_half_angle_deg) +
                         " deg is outside [0, 20]");
  }
  if (!(options.target_rel_error >= 0)) return Status::Error("target relative error must be >= 0");
  if (!(options.time_budget_s >= 0)) return Status::Error("time budget must be >= 0 s");
  if (options.paths_per_batch < 1 || options.batches_per_round < 1) {
    return Status::Error("paths per batch and batches per round must be >= 1");
  }
  if (options.threads < 0) return Status::Error("threads must be >= 0");
  if (options.min_paths > options.max_paths) return Status::Error("min_paths exceeds max_paths");
  if (!(options.cell_um >= 0)) return Status::Error("cell size must be >= 0 um");
  return Status::Ok();
}

Status ResolveBinderIndex(const Layer& layer, const std::string& where, const std::vector<double>& wl,
                          Impl::LayerData* ld) {
  ld->n.resize(wl.size());
  for (size_t l = 0; l < wl.size(); ++l) {
    ld->n[l] = layer.binder.n(wl[l]);
    if (!(ld->n[l] >= 1 && ld->n[l] < 5)) {
      return Status::Error(where + ".binder: index " + std::to_string(ld->n[l]) + " at " +
                           std::to_string(wl[l]) + " nm is outside [1, 5)");
    }
  }
  return Status::Ok();
}

Status ResolvePigments(const Layer& layer, const std::string& where, const std::vector<double>& wl,
                       Impl::LayerData* ld) {
  const size_t nw = wl.size();
  ld->sigma_t_pig.assign(nw, 0);
  for (const Pigment& p : layer.pigments) {
    Impl::PigmentData pd;
    pd.g = p.g;
    if (!(p.g > -1 && p.g < 1)) return Status::Error(where + ".pigments." + p.name + ".g: outside (-1, 1)");
    pd.sigma_s.resize(nw);
    for (size_t l = 0; l < nw; ++l) {
      const double s = p.pvc * std::max(0.0, p.scattering_per_um(wl[l]));
      const double a = p.pvc * std::max(0.0, p.absorption_per_um(wl[l]));
      pd.sigma_s[l] = s;
      ld->sigma_t_pig[l] += s + a;
    }
    ld->pigments.push_back(std::move(pd));
  }
  return Status::Ok();
}

// Diameters normal with the document's sigma, truncated to [max(0.1 D, D - 3 sigma), D + 3 sigma]: the
// placement's radius sampler (the inverse CDF on a table), the law's E[D^2] and its largest diameter.
void UseTruncatedNormalDiameters(const Flake& f, full::FlakePlacement* pl, double* mean_d2, double* d_max) {
  const double mu_d = f.diameter_um, s_d = f.diameter_sigma_um;
  const double lo = std::max(0.1 * mu_d, mu_d - 3 * s_d), hi = mu_d + 3 * s_d;
  constexpr int n = kDiameterNodes;
  auto cdf = std::make_shared<std::vector<double>>(n + 1);
  double acc = 0, acc2 = 0, prev = 0;
  for (int i = 0; i <= n; ++i) {
    const double x = lo + (hi - lo) * i / n;
    const double pdf = std::exp(-0.5 * (x - mu_d) * (x - mu_d) / (s_d * s_d));
    if (i > 0) {
      const double xm = x - 0.5 * (hi - lo) / n;
      const double pm = 0.5 * (pdf + prev) * (hi - lo) / n;
      acc += pm;
      acc2 += pm * xm * xm;
    }
    prev = pdf;
    (*cdf)[static_cast<size_t>(i)] = acc;
  }
  for (double& v : *cdf) v /= acc;
  *mean_d2 = acc2 / acc;
  *d_max = hi;
  pl->sample_radius = [cdf, lo, hi](double u) {
    const auto it = std::upper_bound(cdf->begin(), cdf->end(), u);
    size_t i = static_cast<size_t>(std::clamp<long>(it - cdf->begin(), 1, kDiameterNodes));
    const double c0 = (*cdf)[i - 1], c1 = (*cdf)[i];
    const double fr = c1 > c0 ? (u - c0) / (c1 - c0) : 0;
    return 0.5 * (lo + (hi - lo) * (static_cast<double>(i - 1) + fr) / kDiameterNodes);
  };
}

// Flake j of the layer: its tables, and its placement, whose number density keeps pvc = n pi t E[D^2] / 4.
Status AddFlake(const Layer& layer, size_t j, const std::string& where, const std::vector<double>& wl,
                FlakeTreatment mode, Impl::LayerData* ld, double* max_diameter) {
  const Flake& f = layer.flakes[j];
  auto tables = FlakeTables::Create(f, layer.binder, wl);
  if (!tables.ok()) return tables.status().WithContext(where + ".flakes[" + std::to_string(j) + "]");
  FlakeTables t = std::move(tables).value();
  if (mode == FlakeTreatment::kImplicit) t.BuildImplicitExtinction(static_cast<int>(wl.size()));
  full::FlakePlacement pl;
  pl.type = static_cast<int>(ld->flakes.size());
  double mean_d2 = f.diameter_um * f.diameter_um;
  double d_max = f.diameter_um;
  if (f.diameter_sigma_um > 0) UseTruncatedNormalDiameters(f, &pl, &mean_d2, &d_max);
  *max_diameter = std::max(*max_diameter, d_max);
  pl.radius_um = 0.5 * d_max;
  pl.number_density_per_um3 = f.pvc / (0.25 * kPi * mean_d2 * f.thickness_um);
  pl.thickness_um = f.thickness_um;
  pl.pvc = f.pvc;
  ld->flakes.push_back(std::move(t));
  ld->placements.push_back(pl);
  return Status::Ok();
}

// A layer on the wavelength grid: thickness and depth profile, binder index, pigments and flakes.
Status ResolveLayer(const Layer& layer, const std::string& where, const std::vector<double>& wl,
                    FlakeTreatment mode, Impl::LayerData* ld, double* max_diameter) {
  if (!(layer.thickness_um > 0)) return Status::Error(where + ".thickness_um: must be > 0");
  ld->d_um = layer.thickness_um;
  ld->profile = layer.depth_profile;
  if (!(ld->profile.pvc_scale_top >= 0 && ld->profile.pvc_scale_bottom >= 0)) {
    return Status::Error(where + ".depth_profile: scales must be >= 0");
  }
  ld->scale_max = std::max(ld->profile.pvc_scale_top, ld->profile.pvc_scale_bottom);
  if (Status st = ResolveBinderIndex(layer, where, wl, ld); !st.ok()) return st;
  if (Status st = ResolvePigments(layer, where, wl, ld); !st.ok()) return st;
  for (size_t j = 0; j < layer.flakes.size(); ++j) {
    if (!(layer.flakes[j].pvc > 0)) continue;
    if (Status st = AddFlake(layer, j, where, wl, mode, ld, max_diameter); !st.ok()) return st;
  }
  return Status::Ok();
}

// Placement samplers point into the tables, which no longer move.
void BindOrientationSamplers(std::vector<Impl::LayerData>* layers) {
  for (auto& ld : *layers) {
    for (auto& pl : ld.placements) {
      const FlakeTables* t = &ld.flakes[static_cast<size_t>(pl.type)];
      pl.sample_theta = [t](double u) { return t->SampleTheta(u); };
    }
  }
}

// Trial realisations per layer, so that a concentration the hard core cannot reach is refused here
// rather than in the middle of a run. All kTrials must succeed: a concentration where a realisation
// fails with probability p passes with (1 - p)^4, and a run then redraws a failed realisation up to
// 64 times, so a run ends on one only with p^64 per batch (below 1e-38 for p < 1/4).
Status TryHardCorePlacements(const Impl& impl, const Paint& paint, uint64_t seed) {
  constexpr uint64_t kTrials = 4;
  for (size_t k = 0; k < impl.layers.size(); ++k) {
    const auto& ld = impl.layers[k];
    if (ld.placements.empty()) continue;
    for (uint64_t t = 0; t < kTrials; ++t) {
      Rng trial(HashWords(seed, k, 0x7121A1, t));
      auto field = FlakeField::Generate(ld.placements, impl.cell_um, ld.d_um, ld.profile.pvc_scale_top,
                                        ld.profile.pvc_scale_bottom, impl.placement, trial);
      if (!field.ok()) {
        return field.status().WithContext("layers[" + std::to_string(k) + "] ('" + paint.layers[k].name +
                                          "'), flake placement");
      }
    }
  }
  return Status::Ok();
}

Status ResolveSubstrate(const Substrate& substrate, Impl* impl) {
  const std::vector<double>& wl = impl->wl;
  const size_t nw = wl.size();
  impl->substrate = substrate;
  switch (substrate.kind) {
    case SubstrateKind::kLambertian:
      impl->albedo.resize(nw);
      for (size_t l = 0; l < nw; ++l) impl->albedo[l] = std::clamp(substrate.albedo(wl[l]), 0.0, 1.0);
      break;
    case SubstrateKind::kConductor: {
      const Material* m = FindMaterial(substrate.material);
      if (m == nullptr) {
        return Status::Error("substrate.material: unknown material '" + substrate.material + "'");
      }
      impl->conductor_n.resize(nw);
      for (size_t l = 0; l < nw; ++l) impl->conductor_n[l] = m->Index(wl[l]);
      break;
    }
    case SubstrateKind::kTransparent:
      if (!(substrate.n >= 1)) return Status::Error("substrate.n: must be >= 1");
      break;
    case SubstrateKind::kBlack:
      break;
  }
  return Status::Ok();
}

// Wavelength groups: consecutive wavelengths whose binder indices stay within the tolerance of the
// group's first one in every layer; the group's index is that of its middle wavelength.
std::vector<Impl::Group> GroupWavelengths(const std::vector<Impl::LayerData>& layers, size_t nw,
                                          const MonteCarloOptions& options) {
  std::vector<Impl::Group> groups;
  size_t start = 0;
  while (start < nw) {
    size_t end = start + 1;
    while (end < nw) {
      bool ok = true;
      for (const auto& ld : layers) {
        if (std::abs(ld.n[end] - ld.n[start]) > options.dispersion_tolerance) ok = false;
      }
      if (!ok) break;
      ++end;
    }
    Impl::Group g;
    for (size_t l = start; l < end; ++l) g.l.push_back(static_cast<int>(l));
    const size_t mid = (start + end - 1) / 2;
    for (const auto& ld : layers) {
      g.n.push_back(ld.n[mid]);
      double maj = 0;
      for (int l : g.l) maj = std::max(maj, ld.sigma_t_pig[static_cast<size_t>(l)]);
      g.mu_pig.push_back(maj * ld.scale_max);
      double muf = 0;
      if (options.flakes == FlakeTreatment::kImplicit) {
        for (const auto& f : ld.flakes) muf += f.c_per_um() * ld.scale_max;
      }
      g.mu_flake_total.push_back(muf);
    }
    groups.push_back(std::move(g));
    start = end;
  }
  return groups;
}

}  // namespace

StatusOr<std::unique_ptr<MonteCarloBrdf>> MonteCarloBrdf::Create(const Paint& paint,
                                                                 const MonteCarloOptions& options) {
  if (Status st = CheckOptions(options); !st.ok()) return st;
  if (paint.layers.empty()) return Status::Error("layers: the paint has no layer");

  std::unique_ptr<MonteCarloBrdf> brdf(new MonteCarloBrdf());
  brdf->options_ = options;
  if (options.wavelengths_nm.empty()) {
    brdf->wavelengths_ = WavelengthGrid::Default().nm();
  } else {
    auto grid = WavelengthGrid::FromValues(options.wavelengths_nm);
    if (!grid.ok()) return grid.status().WithContext("wavelengths");
    brdf->wavelengths_ = grid->nm();
  }
  auto impl = std::make_unique<Impl>();
  impl->mode = options.flakes;
  impl->wl = brdf->wavelengths_;

  double total_thickness = 0, max_diameter = 0;
  for (size_t k = 0; k < paint.layers.size(); ++k) {
    Impl::LayerData ld;
    const std::string where = "layers[" + std::to_string(k) + "]";
    if (Status st = ResolveLayer(paint.layers[k], where, impl->wl, options.flakes, &ld, &max_diameter);
        !st.ok())
      return st;
    total_thickness += ld.d_um;
    impl->layers.push_back(std::move(ld));
  }
  BindOrientationSamplers(&impl->layers);
  impl->cell_um =
      options.cell_um > 0 ? options.cell_um : std::max({16 * max_diameter, 8 * total_thickness, 100.0});
  if (impl->cell_um < 2.5 * max_diameter) {
    return Status::Error("cell size: " + std::to_string(impl->cell_um) + " um is below 2.5 flake diameters");
  }
  impl->placement.non_overlapping = options.placement == FlakePlacementMode::kNonOverlapping;
  if (impl->placement.non_overlapping && impl->mode == FlakeTreatment::kExplicit) {
    if (Status st = TryHardCorePlacements(*impl, paint, options.seed); !st.ok()) return st;
  }
  if (Status st = ResolveSubstrate(paint.substrate, impl.get()); !st.ok()) return st;
  impl->groups = GroupWavelengths(impl->layers, impl->wl.size(), options);
  brdf->impl_ = std::move(impl);
  return brdf;
}

std::string MonteCarloBrdf::Name() const {
  return options_.flakes == FlakeTreatment::kExplicit ? "full" : "mc-implicit";
}

void MonteCarloBrdf::SurfaceReflectance(double cos_theta, std::span<double> r_out) const {
  for (size_t l = 0; l < wavelengths_.size(); ++l) {
    r_out[l] = FresnelDielectric(cos_theta, impl_->layers[0].n[l]);
  }
}

void MonteCarloBrdf::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  const Query q{wi, wo};
  EvalBatch(std::span<const Query>(&q, 1), f_out, {});
}

void MonteCarloBrdf::EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                               std::span<double> u_out) const {
  const MonteCarloResult r = Run(queries);
  std::copy(r.f.begin(), r.f.end(), f_out.begin());
  if (!u_out.empty()) std::copy(r.u.begin(), r.u.end(), u_out.begin());
}

// ---------------------------------------------------------------------------------------------------------
// The random walk.

namespace {

struct Cone {
  Vector3 axis, b1, b2;
  double cos_alpha = 1;
  double omega_full = 0;  // solid angle of the whole cone
  double omega_eff = 0;   // of its part above the horizon
};

Cone MakeCone(const Vector3& axis, double alpha) {
  Cone c;
  c.axis = axis.normalized();
  Basis(c.axis, &c.b1, &c.b2);
  c.cos_alpha = std::cos(alpha);
  c.omega_full = 2 * kPi * (1 - c.cos_alpha);
  // Fraction above the horizon, by a fixed product rule (exactly 1 when the cone clears the horizon).
  const double theta = std::acos(std::clamp(c.axis.z(), -1.0, 1.0));
  if (theta + alpha <= kPi / 2) {
    c.omega_eff = c.omega_full;
  } else {
    const int nr = 200, np = 400;
    double above = 0, total = 0;
    for (int i = 0; i < nr; ++i) {
      const double ct = 1 - (i + 0.5) / nr * (1 - c.cos_alpha);
      const double st = std::sqrt(std::max(0.0, 1 - ct * ct));
      for (int j = 0; j < np; ++j) {
        const double ph = 2 * kPi * (j + 0.5) / np;
        const Vector3 w = ct * c.axis + st * (std::cos(ph) * c.b1 + std::sin(ph) * c.b2);
        total += 1;
        if (w.z() > 0) above += 1;
      }
    }
    c.omega_eff = c.omega_full * above / total;
  }
  return c;
}

// Tallies of one batch (or of a whole run, once summed).
struct Tally {
  std::vector<double> sum, sumsq;            // [q * nwg + k], per path
  std::vector<double> mean_sum, mean_sumsq;  // [q], per path, the spectral mean
  std::vector<double> refl, refl_sq, trans;  // [k]
  double truncated = 0;
  uint64_t paths = 0;
  double placement_seconds = 0;
  uint64_t placement_retries = 0;
  void Init(size_t nq, size_t nwg) {
    sum.assign(nq * nwg, 0);
    sumsq.assign(nq * nwg, 0);
    mean_sum.assign(nq, 0);
    mean_sumsq.assign(nq, 0);
    refl.assign(nwg, 0);
    refl_sq.assign(nwg, 0);
    trans.assign(nwg, 0);
    truncated = 0;
    paths = 0;
    placement_seconds = 0;
    placement_retries = 0;
  }
};

// Adds one batch's sums and sums of squares to the run's, and the batch mean (sum / paths) and its square
// to the sums over batches (the batch-means error estimate).
void AccumulateBatch(const std::vector<double>& sum, const std::vector<double>& sumsq, uint64_t paths,
                     std::vector<double>* total_sum, std::vector<double>* total_sumsq,
                     std::vector<double>* batch_mean_sum, std::vector<double>* batch_mean_sumsq) {
  for (size_t i = 0; i < sum.size(); ++i) {
    (*total_sum)[i] += sum[i];
    (*total_sumsq)[i] += sumsq[i];
    const double mb = sum[i] / static_cast<double>(paths);
    (*batch_mean_sum)[i] += mb;
    (*batch_mean_sumsq)[i] += mb * mb;
  }
}

class Walker {
 public:
  using Impl = MonteCarloBrdf::Impl;
  Walker(const Impl& m, const MonteCarloOptions& o, const Impl::Group& g, const std::vector<Cone>& cones,
         const Vector3& wi)
      : m_(m),
        o_(o),
        g_(g),
        cones_(cones),
        wi_(wi),
        source_(MakeCone(wi, Radians(o.source_half_angle_deg))),
        nwg_(g.l.size()),
        nq_(cones.size()) {
    w_.resize(nwg_);
    x_.resize(nq_ * nwg_);
    touched_.resize(nq_);
    tau_.resize(nwg_);
    kern_.resize(nwg_);
    tflake_.resize(nwg_);
    r_.resize(nwg_);
    t_.resize(nwg_);
    fields_.resize(m.layers.size());
  }

  void RunBatch(uint64_t stream, uint64_t batch, Tally* tally) {
    tally->Init(nq_, nwg_);
    if (m_.mode == FlakeTreatment::kExplicit) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!m_.placement.non_overlapping) {
        Rng frng(HashWords(stream, batch, 0xF1A4E));
        for (size_t k = 0; k < m_.layers.size(); ++k) {
          const auto& ld = m_.layers[k];
          fields_[k] = FlakeField::Generate(ld.placements, m_.cell_um, ld.d_um, ld.profile.pvc_scale_top,
                                            ld.profile.pvc_scale_bottom, frng);
        }
      } else {
        // A hard-core placement that gives up (Create's trials passed, so only near the jamming limit) is
        // redrawn from another stream; kMaxRetries failures in a row (see Create: below 1e-38 per batch)
        // end the program with the message.
        constexpr uint64_t kMaxRetries = 64;
        for (size_t k = 0; k < m_.layers.size(); ++k) {
          const auto& ld = m_.layers[k];
          for (uint64_t retry = 0;; ++retry) {
            Rng frng(HashWords(stream, batch, 0xF1A4E + 0x100 * k, retry));
            auto field = FlakeField::Generate(ld.placements, m_.cell_um, ld.d_um, ld.profile.pvc_scale_top,
                                              ld.profile.pvc_scale_bottom, m_.placement, frng);
            if (field.ok()) {
              fields_[k] = std::move(field).value();
              break;
            }
            NACRE_CHECK(retry + 1 < kMaxRetries) << "layers[" << k << "], flake placement, " << kMaxRetries
                                                 << " realisations in a row: " << field.status().message();
            ++tally->placement_retries;
          }
        }
      }
      tally->placement_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    const uint64_t n = o_.paths_per_batch;
    for (uint64_t i = 0; i < n; ++i) {
      Rng rng(HashWords(stream, batch * n + i, 0xBA7));
      TracePath(rng, tally);
      ++tally->paths;
    }
  }

 private:
  double Scale(const Impl::LayerData& ld, double z) const {
    return ld.profile.ScaleAt(std::clamp(-z / ld.d_um, 0.0, 1.0));
  }

  // Next-event estimate toward every cone from a vertex at depth z of `layer` (explicit-flake shadow
  // rays start at p), with kernel(k, w_inside) the density per steradian (inside the layer) of the
  // weight scattered into w_inside, times the current weights.
  template <typename Kernel>
  void NextEvent(int layer, const Vector3& p, int exclude, Rng& rng, Kernel&& kernel) {
    for (size_t q = 0; q < nq_; ++q) {
      const Cone& c = cones_[q];
      const double ct = 1 - rng.Uniform() * (1 - c.cos_alpha);
      const double st = std::sqrt(std::max(0.0, 1 - ct * ct));
      const double ph = 2 * kPi * rng.Uniform();
      const Vector3 wa = ct * c.axis + st * (std::cos(ph) * c.b1 + std::sin(ph) * c.b2);
      if (wa.z() <= 0) continue;
      const double sx = wa.x(), sy = wa.y();
      const double s2 = sx * sx + sy * sy;
      // Direction inside the vertex's layer.
      const double nk = g_.n[static_cast<size_t>(layer)];
      const double mu_k2 = 1 - s2 / (nk * nk);
      if (mu_k2 <= 0) continue;
      const double mu_k = std::sqrt(mu_k2);
      const Vector3 wk(sx / nk, sy / nk, mu_k);
      bool any = false;
      for (size_t k = 0; k < nwg_; ++k) {
        kern_[k] = kernel(k, wk);
        if (kern_[k] * w_[k] != 0) any = true;
      }
      if (!any) continue;
      // Transmission to the air above.
      std::fill(tau_.begin(), tau_.end(), 0.0);
      std::fill(tflake_.begin(), tflake_.end(), 1.0);
      double tf = 1;
      Vector3 pos = p;
      bool blocked = false;
      for (int m = layer; m >= 0 && !blocked; --m) {
        const auto& ld = m_.layers[static_cast<size_t>(m)];
        const double nm = g_.n[static_cast<size_t>(m)];
        const double mu_m = std::sqrt(std::max(1e-300, 1 - s2 / (nm * nm)));
        const Vector3 wm(sx / nm, sy / nm, mu_m);
        const double z0 = m == layer ? pos.z() : -ld.d_um;
        const double len = -z0 / mu_m;
        const double scale = ld.profile.ScaleAt(0.5 * (-z0 / ld.d_um));
        for (size_t k = 0; k < nwg_; ++k) {
          tau_[k] += len * scale * ld.sigma_t_pig[static_cast<size_t>(g_.l[k])];
        }
        if (m_.mode == FlakeTreatment::kImplicit) {
          for (const auto& f : ld.flakes) {
            const double cs = f.c_per_um() * scale * len;
            for (size_t k = 0; k < nwg_; ++k) tau_[k] += cs * f.ExtinctionPerC(g_.l[k], mu_m);
          }
        } else if (!ld.flakes.empty()) {
          const FlakeField& field = fields_[static_cast<size_t>(m)];
          const Vector3 start = m == layer ? pos : field.Wrap(Vector3(pos.x(), pos.y(), -ld.d_um));
          field.ForEachHit(start, wm, len, m == layer ? exclude : -1, [&](int disc, double) {
            const auto& d = field.discs()[static_cast<size_t>(disc)];
            const FlakeTables& ft = ld.flakes[static_cast<size_t>(d.type)];
            const double cs = std::abs(wm.dot(d.normal));
            bool alive = false;
            for (size_t k = 0; k < nwg_; ++k) {
              tflake_[k] *= ft.T(g_.l[k], cs);
              if (tflake_[k] > 0) alive = true;
            }
            if (!alive) blocked = true;
            return alive;
          });
          pos = start + len * wm;
        }
        if (m_.mode == FlakeTreatment::kImplicit || ld.flakes.empty()) pos = pos + len * wm;
        // Interface above layer m.
        const double eta = m == 0 ? 1 / nm : g_.n[static_cast<size_t>(m - 1)] / nm;
        tf *= 1 - FresnelDielectric(mu_m, eta);
      }
      if (blocked || tf <= 0) continue;
      const double geom = tf * c.omega_full / (nk * nk * mu_k);
      for (size_t k = 0; k < nwg_; ++k) {
        x_[q * nwg_ + k] += w_[k] * kern_[k] * std::exp(-tau_[k]) * tflake_[k] * geom;
      }
      touched_[q] = 1;
    }
  }

  void Flush(Tally* tally) {
    for (size_t q = 0; q < nq_; ++q) {
      if (!touched_[q]) continue;
      double mean = 0;
      for (size_t k = 0; k < nwg_; ++k) {
        const double v = x_[q * nwg_ + k];
        tally->sum[q * nwg_ + k] += v;
        tally->sumsq[q * nwg_ + k] += v * v;
        mean += v;
        x_[q * nwg_ + k] = 0;
      }
      mean /= static_cast<double>(nwg_);
      tally->mean_sum[q] += mean;
      tally->mean_sumsq[q] += mean * mean;
      touched_[q] = 0;
    }
  }

  // Chooses one of n outcomes of an event whose per-wavelength coefficients are coef_[c * nwg_ + k]
  // (their sum over c at most `norm`, the rest being absorption), with probability proportional to
  // V(c) = sum_k w_k coef_k(c), and applies w_k <- w_k coef_k(c) / (norm pi(c)); -1 when every V is 0.
  // Weighting the choice by the current weights (the "history-aware" spectral tracking of Kutz et al.,
  // ACM TOG 36(4), 2017) keeps every weight within nwg times their mean; choosing by the plain mean of the
  // coefficients over wavelengths lets the ratios multiply without bound along a long walk, and the
  // heavy-tailed weights then make dense coloured media read low at their spectral minima.
  int SelectOutcome(size_t n, double norm, Rng& rng) {
    v_.assign(n, 0.0);
    double total = 0;
    for (size_t c = 0; c < n; ++c) {
      double v = 0;
      for (size_t k = 0; k < nwg_; ++k) v += w_[k] * coef_[c * nwg_ + k];
      v_[c] = v;
      total += v;
    }
    if (!(total > 0)) return -1;
    double u = rng.Uniform() * total;
    size_t c = 0;
    for (; c + 1 < n; ++c) {
      if (v_[c] > 0 && u < v_[c]) break;
      u -= v_[c];
    }
    while (v_[c] <= 0) --c;  // rounding pushed u past the last positive outcome
    const double f = total / (norm * v_[c]);
    for (size_t k = 0; k < nwg_; ++k) w_[k] *= coef_[c * nwg_ + k] * f;
    return static_cast<int>(c);
  }

  // Russian roulette on the largest weight; false when the path dies.
  bool Roulette(Rng& rng) {
    double mx = 0;
    for (double v : w_) mx = std::max(mx, v);
    if (mx <= 0) return false;
    constexpr double kThreshold = 0.05;
    if (mx < kThreshold) {
      const double p = mx / kThreshold;
      if (rng.Uniform() >= p) return false;
      for (double& v : w_) v /= p;
    }
    return true;
  }

  // A path between events: where it is, where it goes, and what the next-event estimates already count.
  struct PathState {
    Vector3 p, dir;
    int layer = 0;
    bool covered = false;  // true when a direct exit along dir is already counted by a next-event estimate
    int exclude = -1;      // the explicit flake the path leaves, not to be hit again at once
  };

  // What a collision in a layer's volume did to the path.
  enum class Collision { kNone, kScattered, kAbsorbed };
  enum class FlakeOutcome { kAbsorbed, kReflected, kTransmitted };

  void TracePath(Rng& rng, Tally* tally) {
    PathState s = EnterThroughTop(rng);
    for (int events = 1;; ++events) {
      if (events > o_.max_events) {
        TallyTruncated(tally);
        break;
      }
      if (!Step(rng, s, tally)) break;
    }
    Flush(tally);
  }

  // Enters through the top (the mirror reflection there is not part of the BRDF), at a uniform point of
  // the cell, with the weights at the Fresnel transmittance.
  PathState EnterThroughTop(Rng& rng) {
    const double n0 = g_.n[0];
    const Vector3 wi = source_.cos_alpha < 1 ? DrawIncidence(rng) : wi_;
    const double t0 = 1 - FresnelDielectric(wi.z(), n0);
    std::fill(w_.begin(), w_.end(), t0);
    PathState s;
    s.dir = Vector3(-wi.x() / n0, -wi.y() / n0, 0);
    s.dir.z() = -std::sqrt(std::max(0.0, 1 - s.dir.x() * s.dir.x() - s.dir.y() * s.dir.y()));
    s.p = Vector3(m_.cell_um * rng.Uniform(), m_.cell_um * rng.Uniform(), 0);
    return s;
  }

  // The weight of a path cut at o_.max_events, for the stats.
  void TallyTruncated(Tally* tally) const {
    double s = 0;
    for (double v : w_) s += v;
    tally->truncated += s / static_cast<double>(nwg_);
  }

  // One leg of the walk through the current layer, ended by a scattering in its volume, an explicit flake
  // or one of its faces; false when the path ends.
  bool Step(Rng& rng, PathState& s, Tally* tally) {
    const bool explicit_flakes = m_.mode == FlakeTreatment::kExplicit;
    const auto& ld = m_.layers[static_cast<size_t>(s.layer)];
    const size_t li = static_cast<size_t>(s.layer);
    const double tb = s.dir.z() > 0 ? -s.p.z() / s.dir.z() : (-ld.d_um - s.p.z()) / s.dir.z();
    FlakeField::Hit hit;
    hit.t = kInf;
    if (explicit_flakes && !ld.flakes.empty()) hit = fields_[li].Nearest(s.p, s.dir, tb, s.exclude);
    Vector3 pos;
    switch (FlyThroughVolume(rng, s, std::min(tb, hit.t), &pos)) {
      case Collision::kAbsorbed:
        return false;
      case Collision::kScattered:
        s.p = pos;
        if (explicit_flakes) s.p = fields_[li].Wrap(s.p);
        s.exclude = -1;
        return Roulette(rng);
      case Collision::kNone:
        break;
    }
    if (hit.disc >= 0 && hit.t < tb) return HitExplicitFlake(rng, s, hit) && Roulette(rng);
    return ReachFace(rng, s, tb, tally);
  }

  // Delta tracking through the layer's volume against its majorant, up to t_end: pigments, and implicit
  // flakes; kScattered with the vertex in *pos.
  Collision FlyThroughVolume(Rng& rng, PathState& s, double t_end, Vector3* pos) {
    const auto& ld = m_.layers[static_cast<size_t>(s.layer)];
    const size_t li = static_cast<size_t>(s.layer);
    const double mu_pig = g_.mu_pig[li];
    const double mu_fl = m_.mode == FlakeTreatment::kExplicit ? 0 : g_.mu_flake_total[li];
    const double mu = mu_pig + mu_fl;
    double t = 0;
    while (mu > 0) {
      t += -std::log(rng.UniformOpen0()) / mu;
      if (t >= t_end) break;
      *pos = s.p + t * s.dir;
      const double scale = Scale(ld, pos->z());
      const double r = rng.Uniform() * mu;
      const Collision c = r < mu_pig ? CollideWithPigment(rng, s, *pos, scale, mu_pig)
                                     : CollideWithImplicitFlake(rng, s, *pos, scale, r - mu_pig);
      if (c != Collision::kNone) return c;
    }
    return Collision::kNone;
  }

  // Pigments: scatter by pigment i or a null event (absorption is carried by the weights), chosen in
  // proportion to the weight-averaged coefficients (SelectOutcome).
  Collision CollideWithPigment(Rng& rng, PathState& s, const Vector3& pos, double scale, double mu_pig) {
    const auto& ld = m_.layers[static_cast<size_t>(s.layer)];
    const auto& pigs = ld.pigments;
    const size_t np = pigs.size();
    coef_.resize((np + 1) * nwg_);
    for (size_t k = 0; k < nwg_; ++k) {
      const size_t lk = static_cast<size_t>(g_.l[k]);
      for (size_t i = 0; i < np; ++i) coef_[i * nwg_ + k] = scale * pigs[i].sigma_s[lk];
      coef_[np * nwg_ + k] = std::max(0.0, mu_pig - scale * ld.sigma_t_pig[lk]);
    }
    const int chosen = SelectOutcome(np + 1, mu_pig, rng);
    if (chosen < 0) return Collision::kAbsorbed;
    if (chosen == static_cast<int>(np)) return Collision::kNone;  // null event
    const auto& pig = pigs[static_cast<size_t>(chosen)];
    if (o_.next_event) NextEventAfterPigment(s.layer, pos, pig.g, s.dir, rng);
    s.dir = SampleHg(pig.g, s.dir, rng);
    s.covered = o_.next_event;
    return Collision::kScattered;
  }

  // The next-event estimate of a pigment's scattering (Henyey-Greenstein g) of a path travelling along d0.
  // Out of line, as the next-event estimate was before TracePath was split: inlined into the free flight,
  // its rounding moved in the last bit, and the split was to change no output.
  [[gnu::noinline]] void NextEventAfterPigment(int layer, const Vector3& pos, double g, const Vector3& d0,
                                               Rng& rng) {
    NextEvent(layer, pos, -1, rng,
              [&](size_t, const Vector3& wk) { return HenyeyGreenstein(g, d0.dot(wk)); });
  }

  // Implicit flakes: a type in proportion to its majorant c * scale_max (r, below the flakes' total, picks
  // it), a tentative collision accepted with the depth profile and the projected area, then reflection or
  // transmission (kNone: the path goes on along dir).
  Collision CollideWithImplicitFlake(Rng& rng, PathState& s, const Vector3& pos, double scale, double r) {
    const auto& ld = m_.layers[static_cast<size_t>(s.layer)];
    size_t j = 0;
    for (; j + 1 < ld.flakes.size(); ++j) {
      const double mj = ld.flakes[j].c_per_um() * ld.scale_max;
      if (r < mj) break;
      r -= mj;
    }
    const FlakeTables& ft = ld.flakes[j];
    const double accept = ld.scale_max > 0 ? scale / ld.scale_max : 0;
    const bool smooth = o_.next_event && !ft.delta_orientation();
    if (smooth) {
      // Expected reflected weight per steradian of this tentative collision: accept * D(h) R / 4,
      // h the half vector of the travel direction and the outgoing one.
      const Vector3 d0 = s.dir;
      NextEvent(s.layer, pos, -1, rng, [&](size_t k, const Vector3& wk) {
        Vector3 h = wk - d0;
        const double hn = h.norm();
        if (hn < 1e-12) return 0.0;
        h /= hn;
        if (h.z() < 0) h = -h;
        const double th = std::acos(std::clamp(h.z(), -1.0, 1.0));
        const double ci = std::abs(d0.dot(h));
        return accept * ft.D(th) * ft.R(g_.l[k], ci) / 4;
      });
    }
    if (rng.Uniform() >= accept) return Collision::kNone;
    const Vector3 h = DirectionFromAngles(ft.SampleTheta(rng.Uniform()), 2 * kPi * rng.Uniform());
    const double ci = std::abs(s.dir.dot(h));
    if (rng.Uniform() >= ci) return Collision::kNone;
    switch (ReflectOrTransmit(ft, ci, rng)) {
      case FlakeOutcome::kAbsorbed:
        return Collision::kAbsorbed;
      case FlakeOutcome::kReflected:
        s.dir = Reflect(s.dir, h).normalized();
        s.covered = smooth;
        return Collision::kScattered;
      case FlakeOutcome::kTransmitted:
        break;
    }
    return Collision::kNone;
  }

  // Reflection or transmission by a flake met at incidence cosine ci, chosen in proportion to the
  // weight-averaged R and T (SelectOutcome), the weights updated; kAbsorbed when both are 0.
  FlakeOutcome ReflectOrTransmit(const FlakeTables& ft, double ci, Rng& rng) {
    double rb = 0, tbar = 0;
    for (size_t k = 0; k < nwg_; ++k) {
      const FlakeRT rt = ft.RT(g_.l[k], ci);
      r_[k] = rt.R;
      t_[k] = rt.T;
      rb += w_[k] * r_[k];
      tbar += w_[k] * t_[k];
    }
    if (rb + tbar <= 0) return FlakeOutcome::kAbsorbed;
    if (rng.Uniform() * (rb + tbar) < rb) {
      for (size_t k = 0; k < nwg_; ++k) w_[k] *= r_[k] * (rb + tbar) / rb;
      return FlakeOutcome::kReflected;
    }
    for (size_t k = 0; k < nwg_; ++k) w_[k] *= t_[k] * (rb + tbar) / tbar;
    return FlakeOutcome::kTransmitted;
  }

  // A flake of the layer's realisation, hit at hit.t along dir; false when it absorbs the path.
  bool HitExplicitFlake(Rng& rng, PathState& s, const FlakeField::Hit& hit) {
    const size_t li = static_cast<size_t>(s.layer);
    s.p = s.p + hit.t * s.dir;
    const FlakeField& field = fields_[li];
    const auto& d = field.discs()[static_cast<size_t>(hit.disc)];
    const FlakeTables& ft = m_.layers[li].flakes[static_cast<size_t>(d.type)];
    const FlakeOutcome outcome = ReflectOrTransmit(ft, std::abs(s.dir.dot(d.normal)), rng);
    if (outcome == FlakeOutcome::kAbsorbed) return false;
    if (outcome == FlakeOutcome::kReflected) {
      s.dir = Reflect(s.dir, d.normal).normalized();
      s.covered = false;
    }
    s.exclude = hit.disc;
    s.p = field.Wrap(s.p);
    return true;
  }

  // The path reaches a face of its layer, tb along dir: into the layer above or below, out into the air
  // (tallied), or onto the substrate; false when the path ends.
  bool ReachFace(Rng& rng, PathState& s, double tb, Tally* tally) {
    s.p = s.p + tb * s.dir;
    // Every layer's field has the model's cell, so the current layer's wraps for all of them.
    if (m_.mode == FlakeTreatment::kExplicit) s.p = fields_[static_cast<size_t>(s.layer)].Wrap(s.p);
    s.exclude = -1;
    const size_t li = static_cast<size_t>(s.layer);
    const double nk = g_.n[li];
    if (s.dir.z() > 0) {
      s.p.z() = 0;
      if (!CrossInterface(rng, nk, s.layer == 0 ? 1.0 : g_.n[li - 1], s)) return true;
      if (s.layer == 0) {
        TallyEscape(s, tally);
        return false;
      }
      --s.layer;
      s.p.z() = -m_.layers[static_cast<size_t>(s.layer)].d_um;
      return true;
    }
    s.p.z() = -m_.layers[li].d_um;
    if (s.layer + 1 < static_cast<int>(m_.layers.size())) {
      if (CrossInterface(rng, nk, g_.n[li + 1], s)) {
        ++s.layer;
        s.p.z() = 0;
      }
      return true;
    }
    return MeetSubstrate(rng, s, tally) && Roulette(rng);
  }

  // Fresnel at the face between the layer (index nk) and the medium beyond (n_beyond): true when the path
  // crosses it, refracted; false when it is reflected back.
  bool CrossInterface(Rng& rng, double nk, double n_beyond, PathState& s) {
    const double R = FresnelDielectric(std::abs(s.dir.z()), n_beyond / nk);
    if (rng.Uniform() < R) {
      s.dir.z() = -s.dir.z();
      s.covered = false;
      return false;
    }
    const double ratio = nk / n_beyond;
    Vector3 nd(s.dir.x() * ratio, s.dir.y() * ratio, 0);
    const double mu = std::sqrt(std::max(0.0, 1 - nd.x() * nd.x() - nd.y() * nd.y()));
    nd.z() = s.dir.z() > 0 ? mu : -mu;
    s.dir = nd;
    return true;
  }

  // Leaves into the air: the reflectance, and the cones the exit direction falls in (unless a next-event
  // estimate already counted this exit).
  void TallyEscape(const PathState& s, Tally* tally) {
    for (size_t k = 0; k < nwg_; ++k) tally->refl[k] += w_[k];
    for (size_t k = 0; k < nwg_; ++k) tally->refl_sq[k] += w_[k] * w_[k];
    if (s.covered) return;
    for (size_t q = 0; q < nq_; ++q) {
      if (s.dir.dot(cones_[q].axis) >= cones_[q].cos_alpha) {
        for (size_t k = 0; k < nwg_; ++k) x_[q * nwg_ + k] += w_[k] / s.dir.z();
        touched_[q] = 1;
      }
    }
  }

  // The substrate under the last layer; false when the path ends there (absorbed, or transmitted and
  // tallied).
  bool MeetSubstrate(Rng& rng, PathState& s, Tally* tally) {
    const double nk = g_.n[static_cast<size_t>(s.layer)];
    const double mu_abs = std::abs(s.dir.z());
    switch (m_.substrate.kind) {
      case SubstrateKind::kBlack:
        return false;
      case SubstrateKind::kLambertian: {
        for (size_t k = 0; k < nwg_; ++k) w_[k] *= m_.albedo[static_cast<size_t>(g_.l[k])];
        if (o_.next_event) {
          NextEvent(s.layer, s.p, -1, rng, [](size_t, const Vector3& wk) { return wk.z() * kInvPi; });
        }
        const double u1 = rng.Uniform(), u2 = rng.Uniform();
        const double rr = std::sqrt(u1), ph = 2 * kPi * u2;
        s.dir = Vector3(rr * std::cos(ph), rr * std::sin(ph), std::sqrt(std::max(0.0, 1 - u1)));
        s.covered = o_.next_event;
        return true;
      }
      case SubstrateKind::kConductor: {
        for (size_t k = 0; k < nwg_; ++k) {
          w_[k] *= FresnelConductor(mu_abs, m_.conductor_n[static_cast<size_t>(g_.l[k])] / nk);
        }
        s.dir.z() = -s.dir.z();
        s.covered = false;
        return true;
      }
      case SubstrateKind::kTransparent: {
        const double R = FresnelDielectric(mu_abs, m_.substrate.n / nk);
        if (rng.Uniform() < R) {
          s.dir.z() = -s.dir.z();
          s.covered = false;
          return true;
        }
        for (size_t k = 0; k < nwg_; ++k) tally->trans[k] += w_[k];
        return false;
      }
    }
    return true;
  }

  const Impl& m_;
  const MonteCarloOptions& o_;
  const Impl::Group& g_;
  const std::vector<Cone>& cones_;
  // A direction uniform over the source cone's solid angle, above the horizon.
  Vector3 DrawIncidence(Rng& rng) const {
    for (;;) {
      const double ct = 1 - rng.Uniform() * (1 - source_.cos_alpha);
      const double st = std::sqrt(std::max(0.0, 1 - ct * ct));
      const double ph = 2 * kPi * rng.Uniform();
      const Vector3 w = ct * source_.axis + st * (std::cos(ph) * source_.b1 + std::sin(ph) * source_.b2);
      if (w.z() > 1e-9) return w.normalized();
    }
  }

  Vector3 wi_;
  Cone source_;
  size_t nwg_, nq_;
  std::vector<double> w_, x_, tau_, kern_, tflake_, r_, t_, coef_, v_;
  std::vector<char> touched_;
  std::vector<FlakeField> fields_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// Orchestration: rounds of batches, summed in batch order.

namespace {

// Incidence directions in order of first appearance, and each query's index among them (-1 outside the
// BRDF's domain: f = 0).
std::vector<Vector3> IndexIncidences(std::span<const SpectralBrdf::Query> queries, std::vector<int>* inc_of) {
  std::vector<Vector3> incidences;
  inc_of->assign(queries.size(), -1);
  for (size_t q = 0; q < queries.size(); ++q) {
    const Vector3& wi = queries[q].wi;
    if (!(wi.z() > 0) || !(queries[q].wo.z() > 0)) continue;
    for (size_t i = 0; i < incidences.size(); ++i) {
      if ((incidences[i] - wi).norm() < 1e-12) (*inc_of)[q] = static_cast<int>(i);
    }
    if ((*inc_of)[q] < 0) {
      (*inc_of)[q] = static_cast<int>(incidences.size());
      incidences.push_back(wi);
    }
  }
  return incidences;
}

uint64_t HashDirection(const Vector3& wi) {
  const double c[3] = {wi.x(), wi.y(), wi.z()};
  uint64_t bits[3];
  std::memcpy(bits, c, sizeof(bits));
  return HashWords(bits[0], bits[1], bits[2]);
}

// What every incidence and wavelength group of a run shares.
struct RunSetup {
  const Impl& m;
  const MonteCarloOptions& o;
  std::string name;  // for the progress line
  int n_threads;
  size_t n_incidences;
};

// One wavelength group's sums at one incidence, over the batches so far.
struct GroupSums {
  GroupSums(size_t nq, size_t nwg)
      : bm_sum(nq * nwg, 0), bm_sumsq(nq * nwg, 0), bmean_sum(nq, 0), bmean_sumsq(nq, 0) {
    total.Init(nq, nwg);
  }
  Tally total;
  // Batch means (for the explicit-flake error, which must include the realisation spread).
  std::vector<double> bm_sum, bm_sumsq, bmean_sum, bmean_sumsq;
  uint64_t n_batches = 0;
};

// The batches first_batch, first_batch + 1, ... of a round into `round`, on the run's threads (a batch's
// numbers depend on its index alone, so not on which thread takes it).
void RunRound(const RunSetup& run, const Impl::Group& g, const std::vector<Cone>& cones, const Vector3& wi,
              uint64_t stream, uint64_t first_batch, std::vector<Tally>* round) {
  std::atomic<int> next{0};
  auto work = [&] {
    Walker walker(run.m, run.o, g, cones, wi);
    for (int b; (b = next.fetch_add(1)) < run.o.batches_per_round;) {
      walker.RunBatch(stream, first_batch + static_cast<uint64_t>(b), &(*round)[static_cast<size_t>(b)]);
    }
  };
  if (run.n_threads <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < run.n_threads; ++t) pool.emplace_back(work);
    for (auto& th : pool) th.join();
  }
}

// Adds a round's tallies to the sums, in batch order.
void AddRound(const std::vector<Tally>& round, bool explicit_flakes, GroupSums* s, MonteCarloStats* stats) {
  Tally& total = s->total;
  for (const Tally& b : round) {
    AccumulateBatch(b.sum, b.sumsq, b.paths, &total.sum, &total.sumsq, &s->bm_sum, &s->bm_sumsq);
    AccumulateBatch(b.mean_sum, b.mean_sumsq, b.paths, &total.mean_sum, &total.mean_sumsq, &s->bmean_sum,
                    &s->bmean_sumsq);
    for (size_t k = 0; k < b.refl.size(); ++k) {
      total.refl[k] += b.refl[k];
      total.refl_sq[k] += b.refl_sq[k];
      total.trans[k] += b.trans[k];
    }
    total.truncated += b.truncated;
    total.paths += b.paths;
    ++s->n_batches;
    if (explicit_flakes) {
      ++stats->realisations;
      stats->placement_seconds += b.placement_seconds;
      stats->placement_retries += b.placement_retries;
    }
  }
}

// The largest relative error of the queries' spectral means.
double WorstRelativeError(const GroupSums& s, const std::vector<Cone>& cones, bool explicit_flakes) {
  const double n = static_cast<double>(s.total.paths);
  const double nb = static_cast<double>(s.n_batches);
  double rel = 0;
  for (size_t q = 0; q < cones.size(); ++q) {
    double mean, se;
    if (explicit_flakes) {
      mean = s.bmean_sum[q] / nb;
      se = std::sqrt(std::max(0.0, s.bmean_sumsq[q] / nb - mean * mean) / std::max(1.0, nb - 1));
    } else {
      mean = s.total.mean_sum[q] / n;
      se = std::sqrt(std::max(0.0, s.total.mean_sumsq[q] / n - mean * mean) / std::max(1.0, n - 1));
    }
    // A floor of 1e-4 sr^-1 (in f) so that a black query does not run forever.
    const double floor = 1e-4 * cones[q].omega_eff;
    rel = std::max(rel, se / std::max(mean, floor));
  }
  return rel;
}

// Rounds of batches of wavelength group gi at incidence inc until the target error is reached, the path
// limit or the time budget (from t_start) is, into *s; *rel is the last error.
bool RunGroup(const RunSetup& run, size_t inc, size_t gi, const Vector3& wi, uint64_t wi_hash,
              const std::vector<Cone>& cones, std::chrono::steady_clock::time_point t_start, GroupSums* s,
              MonteCarloStats* stats, double* rel) {
  const MonteCarloOptions& o = run.o;
  const bool explicit_flakes = run.m.mode == FlakeTreatment::kExplicit;
  const uint64_t stream = HashWords(o.seed, wi_hash, gi, 0x5EED);
  std::vector<Tally> round(static_cast<size_t>(o.batches_per_round));
  for (;;) {
    RunRound(run, run.m.groups[gi], cones, wi, stream, s->n_batches, &round);
    AddRound(round, explicit_flakes, s, stats);
    *rel = WorstRelativeError(*s, cones, explicit_flakes);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    if (o.progress) {
      std::fprintf(stderr, "\r%s: incidence %zu/%zu, wavelengths %zu/%zu: %llu paths, rel. error %.4f   ",
                   run.name.c_str(), inc + 1, run.n_incidences, gi + 1, run.m.groups.size(),
                   static_cast<unsigned long long>(s->total.paths), *rel);
      std::fflush(stderr);
    }
    const bool enough = s->total.paths >= o.min_paths && (!explicit_flakes || s->n_batches >= 32);
    if (enough && o.target_rel_error > 0 && *rel <= o.target_rel_error) return true;
    if (s->total.paths >= o.max_paths) return false;
    if (enough && o.time_budget_s > 0 && elapsed >= o.time_budget_s) return false;
  }
}

// A group's means and standard errors into the result: f and u of the incidence's queries qs, and the
// incidence's reflectance and transmittance.
void StoreGroup(const GroupSums& s, const Impl::Group& g, const std::vector<Cone>& cones,
                const std::vector<size_t>& qs, size_t inc, size_t nw, bool explicit_flakes,
                MonteCarloResult* result) {
  const Tally& total = s.total;
  const size_t nwg = g.l.size();
  const double n = static_cast<double>(total.paths);
  const double nb = static_cast<double>(s.n_batches);
  for (size_t qi = 0; qi < cones.size(); ++qi) {
    const double norm = 1 / cones[qi].omega_eff;
    for (size_t k = 0; k < nwg; ++k) {
      const size_t i = qi * nwg + k;
      const double mean = total.sum[i] / n;
      double se;
      if (explicit_flakes) {
        const double bmean = s.bm_sum[i] / nb;
        se = std::sqrt(std::max(0.0, s.bm_sumsq[i] / nb - bmean * bmean) / std::max(1.0, nb - 1));
      } else {
        se = std::sqrt(std::max(0.0, total.sumsq[i] / n - mean * mean) / std::max(1.0, n - 1));
      }
      const size_t out = qs[qi] * nw + static_cast<size_t>(g.l[k]);
      result->f[out] = mean * norm;
      result->u[out] = se * norm;
    }
  }
  for (size_t k = 0; k < nwg; ++k) {
    const size_t out = inc * nw + static_cast<size_t>(g.l[k]);
    const double mean = total.refl[k] / n;
    result->reflected[out] = mean;
    result->u_reflected[out] =
        std::sqrt(std::max(0.0, total.refl_sq[k] / n - mean * mean) / std::max(1.0, n - 1));
    result->transmitted[out] = total.trans[k] / n;
  }
}

// Every wavelength group at incidence inc, for the queries whose inc_of is inc.
MonteCarloStats RunIncidence(const RunSetup& run, std::span<const SpectralBrdf::Query> queries,
                             const std::vector<int>& inc_of, size_t inc, const Vector3& wi, size_t nw,
                             MonteCarloResult* result) {
  const Impl& m = run.m;
  const double alpha = Radians(run.o.cone_half_angle_deg);
  const bool explicit_flakes = m.mode == FlakeTreatment::kExplicit;
  std::vector<size_t> qs;
  std::vector<Cone> cones;
  for (size_t q = 0; q < queries.size(); ++q) {
    if (inc_of[q] == static_cast<int>(inc)) {
      qs.push_back(q);
      cones.push_back(MakeCone(queries[q].wo, alpha));
    }
  }
  MonteCarloStats stats;
  stats.wi = wi;
  stats.wavelength_groups = static_cast<int>(m.groups.size());
  stats.reached_target = true;
  const auto t_start = std::chrono::steady_clock::now();
  const uint64_t wi_hash = HashDirection(wi);
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    GroupSums s(cones.size(), m.groups[gi].l.size());
    double rel = kInf;
    if (!RunGroup(run, inc, gi, wi, wi_hash, cones, t_start, &s, &stats, &rel)) stats.reached_target = false;
    stats.max_rel_error = std::max(stats.max_rel_error, rel);
    stats.paths += s.total.paths;
    stats.truncated_weight += s.total.truncated / static_cast<double>(s.total.paths) / m.groups.size();
    StoreGroup(s, m.groups[gi], cones, qs, inc, nw, explicit_flakes, result);
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return stats;
}

}  // namespace

MonteCarloResult MonteCarloBrdf::Run(std::span<const Query> queries) const {
  const Impl& m = *impl_;
  const size_t nw = wavelengths_.size();
  MonteCarloResult result;
  result.f.assign(queries.size() * nw, 0);
  result.u.assign(queries.size() * nw, 0);
  std::vector<int> inc_of;
  const std::vector<Vector3> incidences = IndexIncidences(queries, &inc_of);
  result.reflected.assign(incidences.size() * nw, 0);
  result.u_reflected.assign(incidences.size() * nw, 0);
  result.transmitted.assign(incidences.size() * nw, 0);
  const RunSetup run{m, options_, Name(), std::min(ThreadCount(options_.threads), options_.batches_per_round),
                     incidences.size()};
  for (size_t inc = 0; inc < incidences.size(); ++inc) {
    const Vector3 wi = incidences[inc].normalized();
    result.stats.push_back(RunIncidence(run, queries, inc_of, inc, wi, nw, &result));
  }
  if (options_.progress) std::fprintf(stderr, "\n");
  return result;
}

StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeFullModel(const Paint& paint, MonteCarloOptions options) {
  options.flakes = FlakeTreatment::kExplicit;
  return MonteCarloBrdf::Create(paint, options);
}

StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeImplicitMonteCarlo(const Paint& paint,
                                                                 MonteCarloOptions options) {
  options.flakes = FlakeTreatment::kImplicit;
  return MonteCarloBrdf::Create(paint, options);
}

}  // namespace nacre
