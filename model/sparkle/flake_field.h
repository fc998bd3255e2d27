// The paint's flakes as discrete objects on the surface: where each one lies, how it is tilted, how big it
// is, and the light its mirror sends to a viewer (docs/sparkle.md). This is the discrete counterpart of
// the flake medium of the radiative transfer (docs/model.md §1): the same area concentration c = pvc / t,
// orientation distribution D(h) and optics R(|p.h|, λ), but as a Poisson field of discs instead of a
// density. Summed over many flakes, their light is the part of the fast model's BRDF that the flakes
// scatter once on the direct way in and out (ExpectedBrdf); a glint is one term of that sum.
//
// The method follows the discrete stochastic microfacet model of Jakob, Hašan, Yan, Lawrence, Ramamoorthi
// and Marschner (2014, ACM TOG 33(4) 115): a finite number of mirror facets per surface element, the
// count Poisson with the mean the continuous distribution gives, each facet a mirror. Here the facets are
// the paint's flakes with their own depth, size and thin-film or metal reflectance, and they are placed
// explicitly (surface cells seeded by position, as Atanasov & Koylazov 2016, "A practical stochastic
// algorithm for rendering mirror-like flakes", SIGGRAPH Talks, seed their flakes by position), so a flake
// stays where it is when the camera, the light or a non-flake parameter of the paint changes.
//
// What a glint carries: the view ray refracts into the paint (Snell, Fresnel transmission at every
// interface), loses light to every layer above and to the flake's own layer down to the flake
// (exp(-tau sigma_t(mu) / mu), the fast model's extinction, pigments and flakes), reflects off the flake's
// mirror with R(|p.m|, λ), and leaves the same way out. Light that reaches a flake only after a total
// internal reflection or a substrate reflection, and light scattered more than once, stays in the smooth
// part (the fast model minus ExpectedBrdf). Directions use the binder index at kGeometryNm (the glint's
// position and direction do not split by wavelength); transmissions and reflectances are per wavelength.
// Flakes are drawn down to the depth where the light of the least attenuated wavelength, straight down
// and up, has fallen to FieldOptions::min_weight; deeper ones stay in the smooth part too (ExpectedBrdf
// uses the same cut, so the split is exact in expectation).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/paint/flake_optics.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"

namespace nacre::sparkle {

// The wavelength whose binder index sets every glint direction.
inline constexpr double kGeometryNm = 550;

struct FieldOptions {
  uint64_t seed = 1;
  // Side of the square surface cells that seed the flakes (µm). A flake belongs to the cell of its centre.
  double cell_um = 250;
  // Flakes whose light (straight down and up, least attenuated wavelength) is below this fraction are left
  // to the smooth part.
  double min_weight = 1e-3;
};

struct FlakeInstance {
  double x_um = 0, y_um = 0;  // centre, on the surface plane (the paint's frame, docs/conventions.md)
  double depth_um = 0;        // below the top of the paint
  Vector3 normal;             // unit, z > 0
  double diameter_um = 0;
  uint32_t layer = 0;  // index into Paint::layers
  uint32_t kind = 0;   // index into FlakeField::kinds()
};

class FlakeField {
 public:
  // Every layer's flakes; a paint without flakes gives an empty field (no error). Errors: a flake's
  // optics that cannot be made (unknown material).
  static StatusOr<FlakeField> Create(const Paint& paint, const WavelengthGrid& grid,
                                     const FieldOptions& options);

  bool empty() const { return kinds_.empty(); }
  const WavelengthGrid& grid() const { return grid_; }
  const FieldOptions& options() const { return options_; }
  // Mean number of drawn flakes (above the cut depth) per mm² of surface.
  double FlakesPerMm2() const;
  // The largest diameter drawn (diameters are normal, truncated to [0.02 mean, mean + 6 sigma]).
  double MaxDiameterUm() const;

  // Calls visit for every flake whose centre lies in [x0, x1) x [y0, y1) (µm), cell by cell in a fixed
  // order. The same flakes for the same seed and flake parameters, whatever the region asked.
  void ForEachFlake(double x0_um, double y0_um, double x1_um, double y1_um,
                    const std::function<void(const FlakeInstance&)>& visit) const;

  // The flakes of a large region that may mirror a view ray along wo into a disc of light (centre wl,
  // angular radius `radius`, air): only those whose normals lie near the disc's mirror normal, drawn for
  // bins of normals of side `bin` (in the normal's x and y) in cells of side cell_um, each its own Poisson
  // stream. The same population in distribution as ForEachFlake's (the same density, depths, sizes and D,
  // which is taken as constant over a bin), though not the same flakes; a caller that needs the few flakes
  // that glint in a footprint of millions asks this one (render/glints.h). Deterministic for the seed,
  // cell size and bin size.
  void ForEachFlakeFacing(double x0_um, double y0_um, double x1_um, double y1_um, double cell_um, double bin,
                          const Vector3& wl, double radius, const Vector3& wo,
                          const std::function<void(const FlakeInstance&)>& visit) const;

  // Where the flake's mirror sends the view ray of wo (air, unit, z > 0): *wr in air. False when the
  // reflected ray goes down or is trapped by total internal reflection. Geometry only, cheap: a camera
  // asks it of every flake, and GlintWeight only of those whose wr meets a light.
  bool Reflect(const FlakeInstance& flake, const Vector3& wo, Vector3* wr) const;
  // The view way's share of GlintWeight, the same for every flake seen along wo (a camera asks it once a
  // pixel or an image): per layer, the transmission from air to the layer's top (inside it) and the
  // extinction per unit optical depth along the way there.
  class ViewWay {
   public:
    ViewWay(const FlakeField& field, const Vector3& wo);
    const Vector3& wo() const { return wo_; }

   private:
    friend class FlakeField;
    Vector3 wo_;
    size_t nw_ = 0;
    std::vector<double> top_, k_;  // [L * nw + l]
    std::vector<Vector3> inside_;  // the way's direction in layer L (pointing up)
  };

  // weight[l] such that the radiance reaching the viewer along wo from the flake is weight[l] x the
  // radiance arriving along wr (as Reflect gave it): the two ways' transmission and the flake's R.
  void GlintWeight(const FlakeInstance& flake, const Vector3& wo, const Vector3& wr,
                   std::span<double> weight) const;
  void GlintWeight(const ViewWay& view, const FlakeInstance& flake, const Vector3& wr,
                   std::span<double> weight) const;
  // The flake's area as the viewer along wo sees it, projected on the surface plane (µm²).
  double ProjectedAreaUm2(const FlakeInstance& flake, const Vector3& wo) const;
  // Where the viewer along wo sees the flake's centre on the surface plane (µm): shifted by refraction
  // from (x, y) by the depth.
  void ApparentPosition(const FlakeInstance& flake, const Vector3& wo, double* x_um, double* y_um) const;

  // How far from its centre the viewer along wo can see a drawn flake (µm on the surface plane): the
  // largest ApparentPosition shift, that of the deepest flakes.
  double MaxApparentShiftUm(const Vector3& wo) const;

  // The glints' expected BRDF f_S(wi, wo, λ) (sr⁻¹, air directions): every flake above the cut depth, the
  // direct way in and out, one value per wavelength of grid().
  void ExpectedBrdf(const Vector3& wi, const Vector3& wo, std::span<double> f) const;

  // One layer as the glints see it.
  struct LayerData {
    double top_um = 0, thickness_um = 0;
    double n_geometry = 1.5;                 // binder index at kGeometryNm
    std::vector<double> n;                   // binder index per wavelength
    double scale_top = 1, scale_bottom = 1;  // the depth profile
    double tau_total = 0;                    // optical depth at scale 1: thickness x mean scale (µm)
    std::vector<double>
        sigma_t;  // extinction at scale 1 (µm⁻¹): [l * kMuNodes + j], mu_j = j / (kMuNodes - 1)
    double SigmaT(size_t l, double mu) const;
    double TauAt(double z_in_layer_um) const;  // optical depth from the layer's top
    double DepthAt(double tau) const;          // its inverse
  };
  static constexpr int kMuNodes = 65;
  // One flake of one layer.
  struct Kind {
    uint32_t layer = 0;
    double c = 0;                // area concentration at scale 1 (µm⁻¹)
    double per_um2_per_tau = 0;  // flakes per µm² of surface per µm of optical depth: c / E[A]
    double diameter_um = 0, diameter_sigma_um = 0, diameter_min_um = 0, diameter_max_um = 0;
    double sigma_rad = 0, theta_max = 0, cos_theta_max = 1,
           d_norm = 0;                    // D(h) = d_norm exp(-theta^2 / 2 sigma^2)
    double tau_cut = 0;                   // flakes are drawn above this optical depth of their layer
    std::vector<FlakeOpticsTable> table;  // one
    double D(double cos_h) const;
  };

 private:
  FlakeField() = default;
  // The transmission of the way from air along w down to the depth tau (optical depth at scale 1) inside
  // layer L, per wavelength, into t (multiplied in). Returns the cosine of the way inside layer L.
  double WayTransmission(const Vector3& w, uint32_t layer, double tau, std::span<double> t) const;

  WavelengthGrid grid_ = WavelengthGrid::Default();
  FieldOptions options_;
  std::vector<LayerData> layers_;
  std::vector<Kind> kinds_;
};

}  // namespace nacre::sparkle
