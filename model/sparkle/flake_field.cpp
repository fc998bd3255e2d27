#include "model/sparkle/flake_field.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "model/optics/fresnel.h"
#include "model/optics/scattering.h"

namespace nacre::sparkle {
namespace {

// SplitMix64 (Steele, Lea & Flood 2014): a counter-based generator whose streams are fixed by their seed
// on every platform, so a cell's flakes do not depend on the standard library.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Normal() {                                                           // Box-Muller, one of the pair
    const double u1 = 1 - Uniform(), u2 = Uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
  double Exponential() { return -std::log(1 - Uniform()); }

 private:
  uint64_t state_;
};

uint64_t Mix(uint64_t h, uint64_t v) {
  Rng r(h ^ (v * 0xd6e8feb86659fd93ull));
  return r.Next();
}

uint64_t CellSeed(uint64_t seed, uint32_t kind, int64_t ix, int64_t iy) {
  uint64_t h = Mix(0x6e616372652d666cull, seed);
  h = Mix(h, kind);
  h = Mix(h, static_cast<uint64_t>(ix));
  return Mix(h, static_cast<uint64_t>(iy));
}

// The stream of one cell and one bin of normals (ForEachFlakeFacing): another population than CellSeed's.
uint64_t BinSeed(uint64_t seed, uint32_t kind, double cell_um, double bin, int64_t ix, int64_t iy, int64_t bx,
                 int64_t by) {
  uint64_t h = Mix(0x6e616372652d6269ull, seed);
  for (const uint64_t v : {uint64_t(kind), std::bit_cast<uint64_t>(cell_um), std::bit_cast<uint64_t>(bin),
                           uint64_t(ix), uint64_t(iy), uint64_t(bx), uint64_t(by)})
    h = Mix(h, v);
  return h;
}

// A diameter: normal, truncated to (diameter_min_um, diameter_max_um].
template <typename Kind>
double DrawDiameter(const Kind& k, Rng& rng) {
  if (!(k.diameter_sigma_um > 0)) return k.diameter_um;
  double d;
  do {
    d = k.diameter_um + k.diameter_sigma_um * rng.Normal();
  } while (d <= k.diameter_min_um || d > k.diameter_max_um);
  return d;
}

// A normal of the kind's orientation distribution: theta with density exp(-theta^2 / 2 sigma^2) sin(theta),
// drawn from the Rayleigh density theta exp(-theta^2 / 2 sigma^2) and kept with probability
// sin(theta) / theta; phi uniform.
Vector3 DrawNormal(const FlakeField::Kind& k, Rng& rng) {
  double th;
  for (;;) {
    th = k.sigma_rad * std::sqrt(2 * rng.Exponential());
    if (th > k.theta_max) continue;
    if (th > 1e-12 && rng.Uniform() * th > std::sin(th)) continue;
    break;
  }
  const double ph = 2 * kPi * rng.Uniform();
  return {std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
}

int64_t FloorIndex(double v, double step) { return static_cast<int64_t>(std::floor(v / step)); }

// The region [x0, x1) x [y0, y1) asked of ForEachFlake(Facing) (µm), and the cells of side `cell` that
// hold the centres of its flakes: [ix0, ix1] x [iy0, iy1].
struct CellRegion {
  CellRegion(double x0_um, double y0_um, double x1_um, double y1_um, double cell_um)
      : x0(x0_um),
        y0(y0_um),
        x1(x1_um),
        y1(y1_um),
        cell(cell_um),
        ix0(FloorIndex(x0, cell)),
        iy0(FloorIndex(y0, cell)),
        ix1(FloorIndex(std::nextafter(x1, x0), cell)),
        iy1(FloorIndex(std::nextafter(y1, y0), cell)) {}
  bool Holds(const FlakeInstance& f) const {
    return f.x_um >= x0 && f.x_um < x1 && f.y_um >= y0 && f.y_um < y1;
  }
  double x0, y0, x1, y1, cell;
  int64_t ix0, iy0, ix1, iy1;
};

// The flakes of one kind in every cell of the region, cell by cell (rows of iy, then ix), each cell its
// own stream Rng(seed_of(ix, iy)): a Poisson process in optical depth (`rate` flakes per unit of it in a
// cell) down to the kind's cut, and for each flake, in this order, its depth, its position in the cell,
// its normal (draw_normal(rng, &normal); false: the flake is drawn but left out) and its diameter. That
// order is the streams' contract: changing it changes every flake of a seed. visit gets the flakes kept
// whose centre lies in the region.
template <typename SeedOf, typename DrawNormalOf>
void DrawCells(const CellRegion& region, const FlakeField::Kind& k, uint32_t kind,
               const FlakeField::LayerData& ld, double rate, const SeedOf& seed_of,
               const DrawNormalOf& draw_normal, const std::function<void(const FlakeInstance&)>& visit) {
  for (int64_t iy = region.iy0; iy <= region.iy1; ++iy) {
    for (int64_t ix = region.ix0; ix <= region.ix1; ++ix) {
      Rng rng(seed_of(ix, iy));
      for (double tau = rng.Exponential() / rate; tau <= k.tau_cut; tau += rng.Exponential() / rate) {
        FlakeInstance f;
        f.layer = k.layer;
        f.kind = kind;
        f.depth_um = ld.top_um + ld.DepthAt(tau);
        f.x_um = (static_cast<double>(ix) + rng.Uniform()) * region.cell;
        f.y_um = (static_cast<double>(iy) + rng.Uniform()) * region.cell;
        const bool kept = draw_normal(rng, &f.normal);
        f.diameter_um = DrawDiameter(k, rng);
        if (kept && region.Holds(f)) visit(f);
      }
    }
  }
}

// Direction inside a medium of index n of the way that has the air direction w (both unit; z kept >= 0).
Vector3 Refracted(const Vector3& w, double n) {
  const double sx = w.x() / n, sy = w.y() / n;
  return {sx, sy, std::sqrt(std::max(0.0, 1 - sx * sx - sy * sy))};
}

}  // namespace

double FlakeField::LayerData::SigmaT(size_t l, double mu) const {
  const double x = std::clamp(mu, 0.0, 1.0) * (kMuNodes - 1);
  const int j = std::min(static_cast<int>(x), kMuNodes - 2);
  const double f = x - j;
  const double* s = &sigma_t[l * kMuNodes + static_cast<size_t>(j)];
  return s[0] * (1 - f) + s[1] * f;
}

double FlakeField::LayerData::TauAt(double z) const {
  z = std::clamp(z, 0.0, thickness_um);
  return scale_top * z + (scale_bottom - scale_top) * z * z / (2 * thickness_um);
}

double FlakeField::LayerData::DepthAt(double tau) const {
  const double a = (scale_bottom - scale_top) / (2 * thickness_um);
  if (std::abs(a) * thickness_um < 1e-12 * std::max(scale_top, 1e-300)) return tau / scale_top;
  const double disc = std::max(0.0, scale_top * scale_top + 4 * a * tau);
  return 2 * tau / (scale_top + std::sqrt(disc));  // the root in [0, thickness], without cancellation
}

double FlakeField::Kind::D(double cos_h) const {
  if (cos_h < cos_theta_max) return 0;
  const double th = std::acos(std::min(1.0, cos_h));
  return d_norm * std::exp(-th * th / (2 * sigma_rad * sigma_rad));
}

StatusOr<FlakeField> FlakeField::Create(const Paint& paint, const WavelengthGrid& grid,
                                        const FieldOptions& options) {
  if (!(options.cell_um > 0) || !(options.min_weight > 0 && options.min_weight < 1))
    return Status::Error("sparkle field: cell_um must be > 0 and min_weight in (0, 1)");
  FlakeField field;
  field.grid_ = grid;
  field.options_ = options;
  const size_t nw = grid.size();
  double top = 0;
  // Each layer's extinction at scale 1, with the flakes' part integrated over their orientations on a
  // midpoint rule (kTheta x kPhi nodes, D normalised on the same nodes).
  constexpr int kTheta = 48, kPhi = 48;
  for (size_t L = 0; L < paint.layers.size(); ++L) {
    const Layer& layer = paint.layers[L];
    LayerData ld;
    ld.top_um = top;
    ld.thickness_um = layer.thickness_um;
    top += layer.thickness_um;
    ld.n_geometry = layer.binder.n(kGeometryNm);
    ld.scale_top = layer.depth_profile.pvc_scale_top;
    ld.scale_bottom = layer.depth_profile.pvc_scale_bottom;
    ld.tau_total = layer.thickness_um * 0.5 * (ld.scale_top + ld.scale_bottom);
    ld.n.resize(nw);
    ld.sigma_t.assign(nw * kMuNodes, 0.0);
    for (size_t l = 0; l < nw; ++l) {
      ld.n[l] = layer.binder.n(grid[l]);
      double pig = 0;
      for (const Pigment& p : layer.pigments)
        pig += p.pvc * (p.absorption_per_um(grid[l]) + p.scattering_per_um(grid[l]));
      for (int j = 0; j < kMuNodes; ++j) ld.sigma_t[l * kMuNodes + static_cast<size_t>(j)] = pig;
    }
    for (const Flake& flake : layer.flakes) {
      if (!(flake.pvc > 0)) continue;
      auto optics = FlakeOptics::Create(flake, layer.binder);
      if (!optics.ok())
        return Status::Error("layers[" + std::to_string(L) + "].flakes " + flake.name + ": " +
                             optics.status().message());
      Kind k;
      k.layer = static_cast<uint32_t>(L);
      k.c = flake.AreaConcentrationPerUm();
      k.diameter_um = flake.diameter_um;
      k.diameter_sigma_um = flake.diameter_sigma_um;
      k.diameter_min_um = 0.02 * flake.diameter_um;
      k.diameter_max_um = flake.diameter_um + 6 * flake.diameter_sigma_um;
      // E[A] = pi/4 E[d^2] over the normal distribution truncated to [diameter_min_um, diameter_max_um]
      // (what is drawn).
      double mean_d2 = flake.diameter_um * flake.diameter_um;
      if (flake.diameter_sigma_um > 0) {
        const double a = k.diameter_min_um, b = k.diameter_max_um;
        constexpr int kSteps = 4000;
        double w_sum = 0, d2_sum = 0;
        for (int i = 0; i < kSteps; ++i) {
          const double d = a + (b - a) * (i + 0.5) / kSteps;
          const double z = (d - flake.diameter_um) / flake.diameter_sigma_um;
          const double w = std::exp(-0.5 * z * z);
          w_sum += w;
          d2_sum += w * d * d;
        }
        mean_d2 = d2_sum / w_sum;
      }
      k.per_um2_per_tau = k.c / (0.25 * kPi * mean_d2);
      k.sigma_rad = Radians(flake.orientation_sigma_deg);
      k.theta_max = FlakeOrientationCutoff(k.sigma_rad);
      k.cos_theta_max = std::cos(k.theta_max);
      k.table.push_back(FlakeOpticsTable::Build(*optics, grid));
      // D's normalisation and the extinction on the same nodes.
      std::vector<double> th(kTheta), wth(kTheta);
      double z_norm = 0;
      for (int i = 0; i < kTheta; ++i) {
        th[i] = k.theta_max * (i + 0.5) / kTheta;
        wth[i] = std::exp(-th[i] * th[i] / (2 * k.sigma_rad * k.sigma_rad)) * std::sin(th[i]) *
                 (k.theta_max / kTheta);
        z_norm += 2 * kPi * wth[i];
      }
      k.d_norm = 1 / z_norm;
      for (int j = 0; j < kMuNodes; ++j) {
        const double mu = static_cast<double>(j) / (kMuNodes - 1), sp = std::sqrt(std::max(0.0, 1 - mu * mu));
        std::vector<double> ext(nw, 0.0);
        for (int i = 0; i < kTheta; ++i) {
          for (int q = 0; q < kPhi; ++q) {
            const double ph = kPi * (q + 0.5) / kPhi;
            const double cp = std::abs(sp * std::sin(th[i]) * std::cos(ph) + mu * std::cos(th[i]));
            const double w = wth[i] * (2 * kPi / kPhi) * k.d_norm * cp;
            for (size_t l = 0; l < nw; ++l) ext[l] += w * (1 - k.table[0].At(l, cp).T);
          }
        }
        for (size_t l = 0; l < nw; ++l) ld.sigma_t[l * kMuNodes + static_cast<size_t>(j)] += k.c * ext[l];
      }
      field.kinds_.push_back(std::move(k));
    }
    field.layers_.push_back(std::move(ld));
  }
  // The cut depths: the light straight down to the flake and up again, least attenuated wavelength, above
  // min_weight (the layers above included).
  const double budget = -std::log(options.min_weight);
  for (Kind& k : field.kinds_) {
    double best = 0;
    for (size_t l = 0; l < nw; ++l) {
      double above = 0;
      for (uint32_t L = 0; L < k.layer; ++L)
        above += 2 * field.layers_[L].tau_total * field.layers_[L].SigmaT(l, 1);
      const double K = 2 * field.layers_[k.layer].SigmaT(l, 1);
      const double room = budget - above;
      if (room <= 0) continue;
      best = std::max(best, K > 0 ? room / K : std::numeric_limits<double>::infinity());
    }
    k.tau_cut = std::min(best, field.layers_[k.layer].tau_total);
  }
  return field;
}

double FlakeField::FlakesPerMm2() const {
  double n = 0;
  for (const Kind& k : kinds_) n += k.per_um2_per_tau * k.tau_cut;
  return n * 1e6;
}

double FlakeField::MaxDiameterUm() const {
  double d = 0;
  for (const Kind& k : kinds_) d = std::max(d, k.diameter_max_um);
  return d;
}

void FlakeField::ForEachFlake(double x0, double y0, double x1, double y1,
                              const std::function<void(const FlakeInstance&)>& visit) const {
  const CellRegion region(x0, y0, x1, y1, options_.cell_um);
  for (uint32_t ki = 0; ki < kinds_.size(); ++ki) {
    const Kind& k = kinds_[ki];
    // Flakes per unit optical depth in one cell.
    const double rate = k.per_um2_per_tau * region.cell * region.cell;
    if (!(rate > 0) || !(k.tau_cut > 0)) continue;
    DrawCells(
        region, k, ki, layers_[k.layer], rate,
        [&](int64_t ix, int64_t iy) { return CellSeed(options_.seed, ki, ix, iy); },
        [&](Rng& rng, Vector3* normal) {
          *normal = DrawNormal(k, rng);
          return true;
        },
        visit);
  }
}

void FlakeField::ForEachFlakeFacing(double x0, double y0, double x1, double y1, double cell, double bin,
                                    const Vector3& wl, double radius, const Vector3& wo,
                                    const std::function<void(const FlakeInstance&)>& visit) const {
  const CellRegion region(x0, y0, x1, y1, cell);
  for (uint32_t ki = 0; ki < kinds_.size(); ++ki) {
    const Kind& k = kinds_[ki];
    const LayerData& ld = layers_[k.layer];
    if (!(k.per_um2_per_tau > 0) || !(k.tau_cut > 0)) continue;
    // The mirror normal inside the layer, and how far from it a normal may lie and still send the view
    // ray into the disc: a tilt of the normal turns the ray inside by twice as much, and refraction out
    // into air magnifies that by n cos(theta') / cos(theta) >= sqrt(n^2 - 1); half of that, with a margin.
    const double n = ld.n_geometry;
    const Vector3 h = (Refracted(wl, n) + Refracted(wo, n)).normalized();
    const double reach = 0.75 * radius / std::min(1.0, std::sqrt(std::max(n * n - 1, 1e-2)));
    const int64_t bx0 = FloorIndex(h.x() - reach, bin), bx1 = FloorIndex(h.x() + reach, bin);
    const int64_t by0 = FloorIndex(h.y() - reach, bin), by1 = FloorIndex(h.y() + reach, bin);
    for (int64_t by = by0; by <= by1; ++by) {
      for (int64_t bx = bx0; bx <= bx1; ++bx) {
        // The bin's share of the normals: D at its centre times its solid angle (dx dy / z).
        const double cx = (static_cast<double>(bx) + 0.5) * bin, cy = (static_cast<double>(by) + 0.5) * bin;
        const double cz2 = 1 - cx * cx - cy * cy;
        if (cz2 <= 0) continue;
        const double share = k.D(std::sqrt(cz2)) * bin * bin / std::sqrt(cz2);
        const double rate = k.per_um2_per_tau * cell * cell * share;
        if (!(rate > 0)) continue;
        DrawCells(
            region, k, ki, ld, rate,
            [&](int64_t ix, int64_t iy) { return BinSeed(options_.seed, ki, cell, bin, ix, iy, bx, by); },
            // A normal uniform in the bin's (x, y); outside D's support, the flake is drawn but not kept.
            [&](Rng& rng, Vector3* normal) {
              const double nx = (static_cast<double>(bx) + rng.Uniform()) * bin,
                           ny = (static_cast<double>(by) + rng.Uniform()) * bin;
              const double nz2 = 1 - nx * nx - ny * ny;
              if (nz2 <= 0 || std::sqrt(nz2) < k.cos_theta_max) return false;
              *normal = {nx, ny, std::sqrt(nz2)};
              return true;
            },
            visit);
      }
    }
  }
}

double FlakeField::WayTransmission(const Vector3& w, uint32_t layer, double tau, std::span<double> t) const {
  const double s2 = std::max(0.0, 1 - w.z() * w.z());
  double mu_prev = std::clamp(w.z(), 0.0, 1.0);
  double mu = mu_prev;
  for (uint32_t L = 0; L <= layer; ++L) {
    const LayerData& ld = layers_[L];
    mu = std::sqrt(std::max(0.0, 1 - s2 / (ld.n_geometry * ld.n_geometry)));
    const double depth = L < layer ? ld.tau_total : tau;
    for (size_t l = 0; l < t.size(); ++l) {
      const double n_prev = L == 0 ? 1.0 : layers_[L - 1].n[l];
      const double tf = ld.n[l] == n_prev ? 1.0 : FresnelDielectricTransmittance(mu_prev, ld.n[l] / n_prev);
      t[l] *= tf * std::exp(-depth * ld.SigmaT(l, mu) / std::max(mu, 1e-12));
    }
    mu_prev = mu;
  }
  return mu;
}

bool FlakeField::Reflect(const FlakeInstance& f, const Vector3& wo, Vector3* wr) const {
  const double n = layers_[f.layer].n_geometry;
  const Vector3 d = -Refracted(wo, n);  // the view ray going down
  const Vector3 r = d - 2 * d.dot(f.normal) * f.normal;
  if (r.z() <= 0) return false;
  const double sx = r.x() * n, sy = r.y() * n, s2 = sx * sx + sy * sy;
  if (s2 >= 1) return false;  // trapped: total internal reflection at the top
  *wr = Vector3(sx, sy, std::sqrt(1 - s2));
  return true;
}

FlakeField::ViewWay::ViewWay(const FlakeField& field, const Vector3& wo) : wo_(wo), nw_(field.grid_.size()) {
  const size_t layers = field.layers_.size();
  top_.assign(layers * nw_, 1.0);
  k_.resize(layers * nw_);
  for (uint32_t L = 0; L < layers; ++L) {
    const std::span<double> top(top_.data() + L * nw_, nw_);
    const double mu = std::max(field.WayTransmission(wo, L, 0, top), 1e-12);
    for (size_t l = 0; l < nw_; ++l) k_[L * nw_ + l] = field.layers_[L].SigmaT(l, mu) / mu;
    inside_.push_back(Refracted(wo, field.layers_[L].n_geometry));
  }
}

void FlakeField::GlintWeight(const FlakeInstance& f, const Vector3& wo, const Vector3& wr,
                             std::span<double> weight) const {
  GlintWeight(ViewWay(*this, wo), f, wr, weight);
}

void FlakeField::GlintWeight(const ViewWay& view, const FlakeInstance& f, const Vector3& wr,
                             std::span<double> weight) const {
  const Kind& k = kinds_[f.kind];
  const LayerData& ld = layers_[k.layer];
  const double tau = ld.TauAt(f.depth_um - ld.top_um);
  thread_local std::vector<double> back;
  back.assign(weight.size(), 1.0);
  WayTransmission(wr, k.layer, tau, back);
  const double* top = &view.top_[k.layer * view.nw_];
  const double* kv = &view.k_[k.layer * view.nw_];
  const double cos_inc = std::abs(view.inside_[k.layer].dot(f.normal));
  for (size_t l = 0; l < weight.size(); ++l)
    weight[l] = top[l] * std::exp(-tau * kv[l]) * back[l] * k.table[0].At(l, cos_inc).R;
}

double FlakeField::ProjectedAreaUm2(const FlakeInstance& f, const Vector3& wo) const {
  const Vector3 up_o = Refracted(wo, layers_[f.layer].n_geometry);
  return 0.25 * kPi * f.diameter_um * f.diameter_um * std::abs(up_o.dot(f.normal)) /
         std::max(up_o.z(), 1e-12);
}

void FlakeField::ApparentPosition(const FlakeInstance& f, const Vector3& wo, double* x, double* y) const {
  // The view ray enters the surface at the point above the flake displaced towards the viewer by the
  // depth crossed in each layer times that layer's tan(theta).
  *x = f.x_um;
  *y = f.y_um;
  for (uint32_t L = 0; L <= f.layer; ++L) {
    const LayerData& ld = layers_[L];
    const double dz = L < f.layer ? ld.thickness_um : f.depth_um - ld.top_um;
    const Vector3 p = Refracted(wo, ld.n_geometry);
    const double z = std::max(p.z(), 1e-12);
    *x += dz * p.x() / z;
    *y += dz * p.y() / z;
  }
}

double FlakeField::MaxApparentShiftUm(const Vector3& wo) const {
  double shift = 0;
  for (const Kind& k : kinds_) {
    FlakeInstance deepest;
    deepest.layer = k.layer;
    deepest.depth_um = layers_[k.layer].top_um + layers_[k.layer].DepthAt(k.tau_cut);
    double x, y;
    ApparentPosition(deepest, wo, &x, &y);
    shift = std::max(shift, std::hypot(x, y));
  }
  return shift;
}

void FlakeField::ExpectedBrdf(const Vector3& wi, const Vector3& wo, std::span<double> f) const {
  std::fill(f.begin(), f.end(), 0.0);
  thread_local std::vector<double> t, t_o;
  for (const Kind& k : kinds_) {
    const LayerData& ld = layers_[k.layer];
    const double n = ld.n_geometry;
    const Vector3 pi = Refracted(wi, n), po = Refracted(wo, n);  // both pointing up, in the layer
    Vector3 h = pi + po;
    const double hn = h.norm();
    if (hn < 1e-12) continue;
    h /= hn;
    const double D = k.D(h.z());
    if (D <= 0) continue;
    t.assign(f.size(), 1.0);
    t_o.assign(f.size(), 1.0);
    const double mu_i = WayTransmission(wi, k.layer, 0, t);
    const double mu_o = WayTransmission(wo, k.layer, 0, t_o);
    const double cos_inc = pi.dot(h);
    for (size_t l = 0; l < f.size(); ++l) {
      const double K = ld.SigmaT(l, mu_i) / mu_i + ld.SigmaT(l, mu_o) / mu_o;
      const double depth = K * k.tau_cut > 1e-12 ? -std::expm1(-K * k.tau_cut) / K : k.tau_cut;
      f[l] += t[l] * t_o[l] * k.c * D * k.table[0].At(l, cos_inc).R * depth / (4 * n * n * mu_i * mu_o);
    }
  }
}

}  // namespace nacre::sparkle
