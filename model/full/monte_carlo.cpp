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
    case FlakeTreatment::kExplicit: return "explicit";
    case FlakeTreatment::kImplicit: return "implicit";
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
    case FlakePlacementMode::kIndependent: return "independent";
    case FlakePlacementMode::kNonOverlapping: return "non-overlapping";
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
    std::vector<double> n;             // binder index per wavelength
    std::vector<PigmentData> pigments;
    std::vector<double> sigma_t_pig;   // per wavelength, scale 1
    std::vector<FlakeTables> flakes;
    std::vector<full::FlakePlacement> placements;
  };
  // Wavelengths traced together: one binder index per layer.
  struct Group {
    std::vector<int> l;                   // wavelength indices
    std::vector<double> n;                // per layer
    std::vector<double> mu_pig;           // majorant of pigment extinction, per layer
    std::vector<double> mu_flake_total;   // implicit: sum of c * scale_max, per layer
  };

  FlakeTreatment mode = FlakeTreatment::kExplicit;
  std::vector<double> wl;
  std::vector<LayerData> layers;
  Substrate substrate;
  std::vector<double> albedo;               // lambertian
  std::vector<ComplexIndex> conductor_n;    // conductor
  std::vector<Group> groups;
  double cell_um = 100;
  full::PlacementRule placement;
};

MonteCarloBrdf::~MonteCarloBrdf() = default;

StatusOr<std::unique_ptr<MonteCarloBrdf>> MonteCarloBrdf::Create(const Paint& paint,
                                                                 const MonteCarloOptions& options) {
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
  const std::vector<double>& wl = impl->wl;
  const size_t nw = wl.size();

  double total_thickness = 0, max_diameter = 0;
  for (size_t k = 0; k < paint.layers.size(); ++k) {
    const Layer& layer = paint.layers[k];
    const std::string where = "layers[" + std::to_string(k) + "]";
    Impl::LayerData ld;
    if (!(layer.thickness_um > 0)) return Status::Error(where + ".thickness_um: must be > 0");
    ld.d_um = layer.thickness_um;
    ld.profile = layer.depth_profile;
    if (!(ld.profile.pvc_scale_top >= 0 && ld.profile.pvc_scale_bottom >= 0)) {
      return Status::Error(where + ".depth_profile: scales must be >= 0");
    }
    ld.scale_max = std::max(ld.profile.pvc_scale_top, ld.profile.pvc_scale_bottom);
    total_thickness += ld.d_um;
    ld.n.resize(nw);
    for (size_t l = 0; l < nw; ++l) {
      ld.n[l] = layer.binder.n(wl[l]);
      if (!(ld.n[l] >= 1 && ld.n[l] < 5)) {
        return Status::Error(where + ".binder: index " + std::to_string(ld.n[l]) + " at " +
                             std::to_string(wl[l]) + " nm is outside [1, 5)");
      }
    }
    ld.sigma_t_pig.assign(nw, 0);
    for (const Pigment& p : layer.pigments) {
      Impl::PigmentData pd;
      pd.g = p.g;
      if (!(p.g > -1 && p.g < 1)) return Status::Error(where + ".pigments." + p.name + ".g: outside (-1, 1)");
      pd.sigma_s.resize(nw);
      for (size_t l = 0; l < nw; ++l) {
        const double s = p.pvc * std::max(0.0, p.scattering_per_um(wl[l]));
        const double a = p.pvc * std::max(0.0, p.absorption_per_um(wl[l]));
        pd.sigma_s[l] = s;
        ld.sigma_t_pig[l] += s + a;
      }
      ld.pigments.push_back(std::move(pd));
    }
    for (size_t j = 0; j < layer.flakes.size(); ++j) {
      const Flake& f = layer.flakes[j];
      if (!(f.pvc > 0)) continue;
      auto tables = FlakeTables::Create(f, layer.binder, wl);
      if (!tables.ok()) return tables.status().WithContext(where + ".flakes[" + std::to_string(j) + "]");
      FlakeTables t = std::move(tables).value();
      if (options.flakes == FlakeTreatment::kImplicit) t.BuildImplicitExtinction(static_cast<int>(nw));
      full::FlakePlacement pl;
      pl.type = static_cast<int>(ld.flakes.size());
      // Diameters: normal with the document's sigma, truncated to [max(0.1 D, D - 3 sigma), D + 3 sigma];
      // the number density keeps pvc = n pi t E[D^2] / 4.
      double mean_d2 = f.diameter_um * f.diameter_um;
      double d_max = f.diameter_um;
      if (f.diameter_sigma_um > 0) {
        const double mu_d = f.diameter_um, s_d = f.diameter_sigma_um;
        const double lo = std::max(0.1 * mu_d, mu_d - 3 * s_d), hi = mu_d + 3 * s_d;
        // Inverse CDF of the truncated normal on a table.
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
        mean_d2 = acc2 / acc;
        d_max = hi;
        pl.sample_radius = [cdf, lo, hi](double u) {
          const auto it = std::upper_bound(cdf->begin(), cdf->end(), u);
          size_t i = static_cast<size_t>(std::clamp<long>(it - cdf->begin(), 1, kDiameterNodes));
          const double c0 = (*cdf)[i - 1], c1 = (*cdf)[i];
          const double fr = c1 > c0 ? (u - c0) / (c1 - c0) : 0;
          return 0.5 * (lo + (hi - lo) * (static_cast<double>(i - 1) + fr) / kDiameterNodes);
        };
      }
      max_diameter = std::max(max_diameter, d_max);
      pl.radius_um = 0.5 * d_max;
      pl.number_density_per_um3 = f.pvc / (0.25 * kPi * mean_d2 * f.thickness_um);
      pl.thickness_um = f.thickness_um;
      pl.pvc = f.pvc;
      ld.flakes.push_back(std::move(t));
      ld.placements.push_back(pl);
    }
    impl->layers.push_back(std::move(ld));
  }
  // Placement samplers point into the tables, which no longer move.
  for (auto& ld : impl->layers) {
    for (auto& pl : ld.placements) {
      const FlakeTables* t = &ld.flakes[static_cast<size_t>(pl.type)];
      pl.sample_theta = [t](double u) { return t->SampleTheta(u); };
    }
  }
  impl->cell_um = options.cell_um > 0 ? options.cell_um
                                      : std::max({16 * max_diameter, 8 * total_thickness, 100.0});
  if (impl->cell_um < 2.5 * max_diameter) {
    return Status::Error("cell size: " + std::to_string(impl->cell_um) + " um is below 2.5 flake diameters");
  }
  impl->placement.non_overlapping = options.placement == FlakePlacementMode::kNonOverlapping;
  if (impl->placement.non_overlapping && impl->mode == FlakeTreatment::kExplicit) {
    // Trial realisations per layer, so that a concentration the hard core cannot reach is refused here
    // rather than in the middle of a run. All kTrials must succeed: a concentration where a realisation
    // fails with probability p passes with (1 - p)^4, and a run then redraws a failed realisation up to
    // 64 times, so a run ends on one only with p^64 per batch (below 1e-38 for p < 1/4).
    constexpr uint64_t kTrials = 4;
    for (size_t k = 0; k < impl->layers.size(); ++k) {
      const auto& ld = impl->layers[k];
      if (ld.placements.empty()) continue;
      for (uint64_t t = 0; t < kTrials; ++t) {
        Rng trial(HashWords(options.seed, k, 0x7121A1, t));
        auto field = FlakeField::Generate(ld.placements, impl->cell_um, ld.d_um, ld.profile.pvc_scale_top,
                                          ld.profile.pvc_scale_bottom, impl->placement, trial);
        if (!field.ok()) {
          return field.status().WithContext("layers[" + std::to_string(k) + "] ('" + paint.layers[k].name +
                                            "'), flake placement");
        }
      }
    }
  }

  impl->substrate = paint.substrate;
  switch (paint.substrate.kind) {
    case SubstrateKind::kLambertian:
      impl->albedo.resize(nw);
      for (size_t l = 0; l < nw; ++l) impl->albedo[l] = std::clamp(paint.substrate.albedo(wl[l]), 0.0, 1.0);
      break;
    case SubstrateKind::kConductor: {
      const Material* m = FindMaterial(paint.substrate.material);
      if (m == nullptr) {
        return Status::Error("substrate.material: unknown material '" + paint.substrate.material + "'");
      }
      impl->conductor_n.resize(nw);
      for (size_t l = 0; l < nw; ++l) impl->conductor_n[l] = m->Index(wl[l]);
      break;
    }
    case SubstrateKind::kTransparent:
      if (!(paint.substrate.n >= 1)) return Status::Error("substrate.n: must be >= 1");
      break;
    case SubstrateKind::kBlack: break;
  }

  // Wavelength groups: consecutive wavelengths whose binder indices stay within the tolerance of the
  // group's first one in every layer; the group's index is that of its middle wavelength.
  size_t start = 0;
  while (start < nw) {
    size_t end = start + 1;
    while (end < nw) {
      bool ok = true;
      for (const auto& ld : impl->layers) {
        if (std::abs(ld.n[end] - ld.n[start]) > options.dispersion_tolerance) ok = false;
      }
      if (!ok) break;
      ++end;
    }
    Impl::Group g;
    for (size_t l = start; l < end; ++l) g.l.push_back(static_cast<int>(l));
    const size_t mid = (start + end - 1) / 2;
    for (const auto& ld : impl->layers) {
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
    impl->groups.push_back(std::move(g));
    start = end;
  }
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
      : m_(m), o_(o), g_(g), cones_(cones), wi_(wi), source_(MakeCone(wi, Radians(o.source_half_angle_deg))),
        nwg_(g.l.size()), nq_(cones.size()) {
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
            NACRE_CHECK(retry + 1 < kMaxRetries)
                << "layers[" << k << "], flake placement, " << kMaxRetries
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

  void TracePath(Rng& rng, Tally* tally) {
    const auto& layers = m_.layers;
    const int n_layers = static_cast<int>(layers.size());
    const bool explicit_flakes = m_.mode == FlakeTreatment::kExplicit;
    const bool nee = o_.next_event;
    // Enter through the top (the mirror reflection there is not part of the BRDF).
    const double n0 = g_.n[0];
    const Vector3 wi = source_.cos_alpha < 1 ? DrawIncidence(rng) : wi_;
    const double t0 = 1 - FresnelDielectric(wi.z(), n0);
    std::fill(w_.begin(), w_.end(), t0);
    Vector3 dir(-wi.x() / n0, -wi.y() / n0, 0);
    dir.z() = -std::sqrt(std::max(0.0, 1 - dir.x() * dir.x() - dir.y() * dir.y()));
    int layer = 0;
    Vector3 p(m_.cell_um * rng.Uniform(), m_.cell_um * rng.Uniform(), 0);
    bool covered = false;  // true when a direct exit along dir is already counted by a next-event estimate
    int exclude = -1;
    bool alive = true;
    int events = 0;
    while (alive) {
      if (++events > o_.max_events) {
        double s = 0;
        for (double v : w_) s += v;
        tally->truncated += s / static_cast<double>(nwg_);
        break;
      }
      const auto& ld = layers[static_cast<size_t>(layer)];
      const size_t li = static_cast<size_t>(layer);
      const double tb = dir.z() > 0 ? -p.z() / dir.z() : (-ld.d_um - p.z()) / dir.z();
      FlakeField::Hit hit;
      hit.t = kInf;
      if (explicit_flakes && !ld.flakes.empty()) hit = fields_[li].Nearest(p, dir, tb, exclude);
      const double t_end = std::min(tb, hit.t);
      const double mu_pig = g_.mu_pig[li];
      const double mu_fl = explicit_flakes ? 0 : g_.mu_flake_total[li];
      const double mu = mu_pig + mu_fl;
      double t = 0;
      bool scattered = false;
      Vector3 pos;
      while (mu > 0) {
        t += -std::log(rng.UniformOpen0()) / mu;
        if (t >= t_end) break;
        pos = p + t * dir;
        const double scale = Scale(ld, pos.z());
        double r = rng.Uniform() * mu;
        if (r < mu_pig) {
          // Pigments: scatter by pigment i or a null event (absorption is carried by the weights), chosen
          // in proportion to the weight-averaged coefficients (SelectOutcome).
          const auto& pigs = ld.pigments;
          const size_t np = pigs.size();
          coef_.resize((np + 1) * nwg_);
          for (size_t k = 0; k < nwg_; ++k) {
            const size_t lk = static_cast<size_t>(g_.l[k]);
            for (size_t i = 0; i < np; ++i) coef_[i * nwg_ + k] = scale * pigs[i].sigma_s[lk];
            coef_[np * nwg_ + k] = std::max(0.0, mu_pig - scale * ld.sigma_t_pig[lk]);
          }
          const int chosen = SelectOutcome(np + 1, mu_pig, rng);
          if (chosen < 0) {
            alive = false;
            break;
          }
          if (chosen == static_cast<int>(np)) continue;  // null event
          const auto& pig = pigs[static_cast<size_t>(chosen)];
          if (nee) {
            const double g = pig.g;
            const Vector3 d0 = dir;
            NextEvent(layer, pos, -1, rng, [&](size_t, const Vector3& wk) { return HenyeyGreenstein(g, d0.dot(wk)); });
          }
          dir = SampleHg(pig.g, dir, rng);
          covered = nee;
          scattered = true;
          break;
        }
        // Implicit flakes: pick a type in proportion to its majorant c * scale_max.
        r -= mu_pig;
        size_t j = 0;
        for (; j + 1 < ld.flakes.size(); ++j) {
          const double mj = ld.flakes[j].c_per_um() * ld.scale_max;
          if (r < mj) break;
          r -= mj;
        }
        const FlakeTables& ft = ld.flakes[j];
        const double accept = ld.scale_max > 0 ? scale / ld.scale_max : 0;
        const bool smooth = nee && !ft.delta_orientation();
        if (smooth) {
          // Expected reflected weight per steradian of this tentative collision: accept * D(h) R / 4,
          // h the half vector of the travel direction and the outgoing one.
          const Vector3 d0 = dir;
          NextEvent(layer, pos, -1, rng, [&](size_t k, const Vector3& wk) {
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
        if (rng.Uniform() >= accept) continue;
        const Vector3 h = DirectionFromAngles(ft.SampleTheta(rng.Uniform()), 2 * kPi * rng.Uniform());
        const double ci = std::abs(dir.dot(h));
        if (rng.Uniform() >= ci) continue;
        double rb = 0, tbar = 0;  // weight-averaged R and T (SelectOutcome)
        for (size_t k = 0; k < nwg_; ++k) {
          const FlakeRT rt = ft.RT(g_.l[k], ci);
          r_[k] = rt.R;
          t_[k] = rt.T;
          rb += w_[k] * r_[k];
          tbar += w_[k] * t_[k];
        }
        if (rb + tbar <= 0) {
          alive = false;
          break;
        }
        if (rng.Uniform() * (rb + tbar) < rb) {
          for (size_t k = 0; k < nwg_; ++k) w_[k] *= r_[k] * (rb + tbar) / rb;
          dir = Reflect(dir, h).normalized();
          covered = smooth;
          scattered = true;
          break;
        }
        for (size_t k = 0; k < nwg_; ++k) w_[k] *= t_[k] * (rb + tbar) / tbar;
      }
      if (!alive) break;
      if (scattered) {
        p = pos;
        if (explicit_flakes) p = fields_[li].Wrap(p);
        exclude = -1;
        if (!Roulette(rng)) break;
        continue;
      }
      if (hit.disc >= 0 && hit.t < tb) {
        // An explicit flake.
        p = p + hit.t * dir;
        const FlakeField& field = fields_[li];
        const auto& d = field.discs()[static_cast<size_t>(hit.disc)];
        const FlakeTables& ft = ld.flakes[static_cast<size_t>(d.type)];
        const double ci = std::abs(dir.dot(d.normal));
        double rb = 0, tbar = 0;  // weight-averaged R and T (SelectOutcome)
        for (size_t k = 0; k < nwg_; ++k) {
          const FlakeRT rt = ft.RT(g_.l[k], ci);
          r_[k] = rt.R;
          t_[k] = rt.T;
          rb += w_[k] * r_[k];
          tbar += w_[k] * t_[k];
        }
        if (rb + tbar <= 0) break;
        if (rng.Uniform() * (rb + tbar) < rb) {
          for (size_t k = 0; k < nwg_; ++k) w_[k] *= r_[k] * (rb + tbar) / rb;
          dir = Reflect(dir, d.normal).normalized();
          covered = false;
        } else {
          for (size_t k = 0; k < nwg_; ++k) w_[k] *= t_[k] * (rb + tbar) / tbar;
        }
        exclude = hit.disc;
        p = field.Wrap(p);
        if (!Roulette(rng)) break;
        continue;
      }
      // A face of the layer.
      p = p + tb * dir;
      if (explicit_flakes) p = Vector3(p.x() - m_.cell_um * std::floor(p.x() / m_.cell_um),
                                       p.y() - m_.cell_um * std::floor(p.y() / m_.cell_um), p.z());
      exclude = -1;
      const double nk = g_.n[li];
      const double mu_abs = std::abs(dir.z());
      if (dir.z() > 0) {
        p.z() = 0;
        const double n_above = layer == 0 ? 1.0 : g_.n[li - 1];
        const double R = FresnelDielectric(mu_abs, n_above / nk);
        if (rng.Uniform() < R) {
          dir.z() = -dir.z();
          covered = false;
          continue;
        }
        const double ratio = nk / n_above;
        Vector3 nd(dir.x() * ratio, dir.y() * ratio, 0);
        nd.z() = std::sqrt(std::max(0.0, 1 - nd.x() * nd.x() - nd.y() * nd.y()));
        dir = nd;
        if (layer == 0) {
          // Leaves into air.
          for (size_t k = 0; k < nwg_; ++k) tally->refl[k] += w_[k];
          for (size_t k = 0; k < nwg_; ++k) tally->refl_sq[k] += w_[k] * w_[k];
          if (!covered) {
            for (size_t q = 0; q < nq_; ++q) {
              if (dir.dot(cones_[q].axis) >= cones_[q].cos_alpha) {
                for (size_t k = 0; k < nwg_; ++k) x_[q * nwg_ + k] += w_[k] / dir.z();
                touched_[q] = 1;
              }
            }
          }
          break;
        }
        --layer;
        p.z() = -layers[static_cast<size_t>(layer)].d_um;
        continue;
      }
      // Bottom face.
      p.z() = -ld.d_um;
      if (layer + 1 < n_layers) {
        const double n_below = g_.n[li + 1];
        const double R = FresnelDielectric(mu_abs, n_below / nk);
        if (rng.Uniform() < R) {
          dir.z() = -dir.z();
          covered = false;
          continue;
        }
        const double ratio = nk / n_below;
        Vector3 nd(dir.x() * ratio, dir.y() * ratio, 0);
        nd.z() = -std::sqrt(std::max(0.0, 1 - nd.x() * nd.x() - nd.y() * nd.y()));
        dir = nd;
        ++layer;
        p.z() = 0;
        continue;
      }
      switch (m_.substrate.kind) {
        case SubstrateKind::kBlack: alive = false; break;
        case SubstrateKind::kLambertian: {
          for (size_t k = 0; k < nwg_; ++k) w_[k] *= m_.albedo[static_cast<size_t>(g_.l[k])];
          if (nee) {
            NextEvent(layer, p, -1, rng, [](size_t, const Vector3& wk) { return wk.z() * kInvPi; });
          }
          const double u1 = rng.Uniform(), u2 = rng.Uniform();
          const double rr = std::sqrt(u1), ph = 2 * kPi * u2;
          dir = Vector3(rr * std::cos(ph), rr * std::sin(ph), std::sqrt(std::max(0.0, 1 - u1)));
          covered = nee;
          break;
        }
        case SubstrateKind::kConductor: {
          for (size_t k = 0; k < nwg_; ++k) {
            w_[k] *= FresnelConductor(mu_abs, m_.conductor_n[static_cast<size_t>(g_.l[k])] / nk);
          }
          dir.z() = -dir.z();
          covered = false;
          break;
        }
        case SubstrateKind::kTransparent: {
          const double R = FresnelDielectric(mu_abs, m_.substrate.n / nk);
          if (rng.Uniform() < R) {
            dir.z() = -dir.z();
            covered = false;
          } else {
            for (size_t k = 0; k < nwg_; ++k) tally->trans[k] += w_[k];
            alive = false;
          }
          break;
        }
      }
      if (!alive) break;
      if (!Roulette(rng)) break;
    }
    Flush(tally);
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

MonteCarloResult MonteCarloBrdf::Run(std::span<const Query> queries) const {
  const Impl& m = *impl_;
  const size_t nw = wavelengths_.size();
  const size_t nq_all = queries.size();
  MonteCarloResult result;
  result.f.assign(nq_all * nw, 0);
  result.u.assign(nq_all * nw, 0);
  const double alpha = Radians(options_.cone_half_angle_deg);
  const bool explicit_flakes = m.mode == FlakeTreatment::kExplicit;

  // Incidence directions in order of first appearance.
  std::vector<Vector3> incidences;
  std::vector<int> inc_of(nq_all, -1);
  for (size_t q = 0; q < nq_all; ++q) {
    const Vector3& wi = queries[q].wi;
    if (!(wi.z() > 0) || !(queries[q].wo.z() > 0)) continue;  // outside the BRDF's domain: f = 0
    for (size_t i = 0; i < incidences.size(); ++i) {
      if ((incidences[i] - wi).norm() < 1e-12) inc_of[q] = static_cast<int>(i);
    }
    if (inc_of[q] < 0) {
      inc_of[q] = static_cast<int>(incidences.size());
      incidences.push_back(wi);
    }
  }
  result.reflected.assign(incidences.size() * nw, 0);
  result.u_reflected.assign(incidences.size() * nw, 0);
  result.transmitted.assign(incidences.size() * nw, 0);
  const int n_threads = std::min(ThreadCount(options_.threads), options_.batches_per_round);
  const bool progress = options_.progress;

  for (size_t inc = 0; inc < incidences.size(); ++inc) {
    const Vector3 wi = incidences[inc].normalized();
    std::vector<size_t> qs;
    std::vector<Cone> cones;
    for (size_t q = 0; q < nq_all; ++q) {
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
    uint64_t wi_hash = 0;
    {
      const double c[3] = {wi.x(), wi.y(), wi.z()};
      uint64_t bits[3];
      std::memcpy(bits, c, sizeof(bits));
      wi_hash = HashWords(bits[0], bits[1], bits[2]);
    }
    for (size_t gi = 0; gi < m.groups.size(); ++gi) {
      const Impl::Group& g = m.groups[gi];
      const size_t nwg = g.l.size(), nq = cones.size();
      const uint64_t stream = HashWords(options_.seed, wi_hash, gi, 0x5EED);
      Tally total;
      total.Init(nq, nwg);
      // Batch means (for the explicit-flake error, which must include the realisation spread).
      std::vector<double> bm_sum(nq * nwg, 0), bm_sumsq(nq * nwg, 0), bmean_sum(nq, 0), bmean_sumsq(nq, 0);
      uint64_t n_batches = 0;
      std::vector<Tally> round(static_cast<size_t>(options_.batches_per_round));
      double rel = kInf;
      bool reached = false;
      for (;;) {
        std::atomic<int> next{0};
        auto work = [&] {
          Walker walker(m, options_, g, cones, wi);
          for (int b; (b = next.fetch_add(1)) < options_.batches_per_round;) {
            walker.RunBatch(stream, n_batches + static_cast<uint64_t>(b), &round[static_cast<size_t>(b)]);
          }
        };
        if (n_threads <= 1) {
          work();
        } else {
          std::vector<std::thread> pool;
          for (int t = 0; t < n_threads; ++t) pool.emplace_back(work);
          for (auto& th : pool) th.join();
        }
        for (const Tally& b : round) {
          AccumulateBatch(b.sum, b.sumsq, b.paths, &total.sum, &total.sumsq, &bm_sum, &bm_sumsq);
          AccumulateBatch(b.mean_sum, b.mean_sumsq, b.paths, &total.mean_sum, &total.mean_sumsq, &bmean_sum,
                          &bmean_sumsq);
          for (size_t k = 0; k < nwg; ++k) {
            total.refl[k] += b.refl[k];
            total.refl_sq[k] += b.refl_sq[k];
            total.trans[k] += b.trans[k];
          }
          total.truncated += b.truncated;
          total.paths += b.paths;
          ++n_batches;
          if (explicit_flakes) {
            ++stats.realisations;
            stats.placement_seconds += b.placement_seconds;
            stats.placement_retries += b.placement_retries;
          }
        }
        // Relative error of each query's spectral mean.
        const double n = static_cast<double>(total.paths);
        const double nb = static_cast<double>(n_batches);
        rel = 0;
        for (size_t q = 0; q < nq; ++q) {
          double mean, se;
          if (explicit_flakes) {
            mean = bmean_sum[q] / nb;
            se = std::sqrt(std::max(0.0, bmean_sumsq[q] / nb - mean * mean) / std::max(1.0, nb - 1));
          } else {
            mean = total.mean_sum[q] / n;
            se = std::sqrt(std::max(0.0, total.mean_sumsq[q] / n - mean * mean) / std::max(1.0, n - 1));
          }
          // A floor of 1e-4 sr^-1 (in f) so that a black query does not run forever.
          const double floor = 1e-4 * cones[q].omega_eff;
          rel = std::max(rel, se / std::max(mean, floor));
        }
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        if (progress) {
          std::fprintf(stderr, "\r%s: incidence %zu/%zu, wavelengths %zu/%zu: %llu paths, rel. error %.4f   ",
                       Name().c_str(), inc + 1, incidences.size(), gi + 1, m.groups.size(),
                       static_cast<unsigned long long>(total.paths), rel);
          std::fflush(stderr);
        }
        const bool enough = total.paths >= options_.min_paths && (!explicit_flakes || n_batches >= 32);
        if (enough && options_.target_rel_error > 0 && rel <= options_.target_rel_error) {
          reached = true;
          break;
        }
        if (total.paths >= options_.max_paths) break;
        if (enough && options_.time_budget_s > 0 && elapsed >= options_.time_budget_s) break;
      }
      if (!reached) stats.reached_target = false;
      stats.max_rel_error = std::max(stats.max_rel_error, rel);
      stats.paths += total.paths;
      stats.truncated_weight += total.truncated / static_cast<double>(total.paths) / m.groups.size();
      const double n = static_cast<double>(total.paths);
      const double nb = static_cast<double>(n_batches);
      for (size_t qi = 0; qi < nq; ++qi) {
        const double norm = 1 / cones[qi].omega_eff;
        for (size_t k = 0; k < nwg; ++k) {
          const size_t i = qi * nwg + k;
          const double mean = total.sum[i] / n;
          double se;
          if (explicit_flakes) {
            const double bmean = bm_sum[i] / nb;
            se = std::sqrt(std::max(0.0, bm_sumsq[i] / nb - bmean * bmean) / std::max(1.0, nb - 1));
          } else {
            se = std::sqrt(std::max(0.0, total.sumsq[i] / n - mean * mean) / std::max(1.0, n - 1));
          }
          const size_t out = qs[qi] * nw + static_cast<size_t>(g.l[k]);
          result.f[out] = mean * norm;
          result.u[out] = se * norm;
        }
      }
      for (size_t k = 0; k < nwg; ++k) {
        const size_t out = inc * nw + static_cast<size_t>(g.l[k]);
        const double mean = total.refl[k] / n;
        result.reflected[out] = mean;
        result.u_reflected[out] =
            std::sqrt(std::max(0.0, total.refl_sq[k] / n - mean * mean) / std::max(1.0, n - 1));
        result.transmitted[out] = total.trans[k] / n;
      }
    }
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    result.stats.push_back(stats);
  }
  if (progress) std::fprintf(stderr, "\n");
  return result;
}

StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeFullModel(const Paint& paint, MonteCarloOptions options) {
  options.flakes = FlakeTreatment::kExplicit;
  return MonteCarloBrdf::Create(paint, options);
}

StatusOr<std::unique_ptr<MonteCarloBrdf>> MakeImplicitMonteCarlo(const Paint& paint, MonteCarloOptions options) {
  options.flakes = FlakeTreatment::kImplicit;
  return MonteCarloBrdf::Create(paint, options);
}

}  // namespace nacre
