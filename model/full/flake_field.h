// One random realisation of the flakes of a paint layer, for the full Monte Carlo model: discs of zero
// thickness (the thickness enters only through the number density pvc / (pi r^2 t)) placed in a laterally
// periodic cell of side L and depth d, with a uniform 3-D grid so that a ray meets only the discs of the
// grid cells it crosses.
//
// Frame: layer-local, x, y in [0, L) (periodic), z in [-d, 0] (0 = top of the layer). By default discs may
// interpenetrate (positions are independent, a Poisson-like process); PlacementRule::non_overlapping
// places them by random sequential addition instead (a hard core); see docs/model-full.md. A disc's
// centre depth is kept at least r sin(theta_n) from both faces of the layer so that it lies wholly inside
// (when the layer is thinner than the tilted disc, the centre sits at mid-depth and the parts outside are
// cut off: they can never be reached by a ray inside the layer).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/full/rng.h"

namespace nacre::full {

struct Disc {
  Vector3 center;
  Vector3 normal;  // unit, normal.z() >= 0
  int type = 0;    // index of the flake type in the layer
};

// What a layer's flakes look like, for placement.
struct FlakePlacement {
  int type = 0;
  double number_density_per_um3 = 0;  // at depth-profile scale 1
  double radius_um = 0;               // the largest radius
  // Samples a radius (um) from a uniform u in [0, 1); empty: every disc has radius_um.
  std::function<double(double)> sample_radius;
  // Samples the polar angle of a normal (radians) from a uniform u in [0, 1).
  std::function<double(double)> sample_theta;
  // The flake's thickness (the hard core's slab, PlacementRule::include_thickness) and its volume
  // fraction (only for the message of a failed hard-core placement).
  double thickness_um = 0;
  double pvc = 0;
};

// How the discs of a realisation are placed.
struct PlacementRule {
  // false: independent uniform positions (discs may interpenetrate). true: random sequential addition,
  // each disc keeps its drawn normal and radius and its position is redrawn until it intersects no disc
  // already placed (periodic images included).
  bool non_overlapping = false;
  // Hard core with the flakes' thickness: two discs also collide when one comes within (t1 + t2) / 2 of
  // the other's plane inside its rim (DiscsIntersect's gap). false: zero-thickness discs.
  bool include_thickness = true;
  int max_attempts = 1000;  // positions tried per disc before the placement gives up
};

// Whether disc 1 (centre c1, unit normal n1, radius r1, zero thickness) meets disc 2 displaced by any
// delta in [-gap, gap] along n2, or disc 2 meets disc 1 displaced so along n1 (gap 0: the two
// zero-thickness discs intersect, i.e. their planes cut each other along a line that passes through
// both). For thin cylinders of thicknesses t1, t2, gap = (t1 + t2) / 2: exact for parallel discs, a
// slight under-estimate of the overlap of tilted ones. Parallel discs (|n1 x n2| < 1e-9) meet only when
// their planes are within gap (for gap 0: coincide) and their rims overlap. Symmetric; exact up to a
// search tolerance of 1e-9 (r1 + r2) on the cutting line's position when gap > 0.
bool DiscsIntersect(const Vector3& c1, const Vector3& n1, double r1, const Vector3& c2, const Vector3& n2,
                    double r2, double gap);

class FlakeField {
 public:
  // Places the discs of every type in a cell of side cell_um and depth depth_um. scale_top and
  // scale_bottom are the depth profile's concentration scales.
  static FlakeField Generate(const std::vector<FlakePlacement>& types, double cell_um, double depth_um,
                             double scale_top, double scale_bottom, Rng& rng);
  // The same with a placement rule; rule.non_overlapping = false gives exactly the field above (same
  // random numbers). A hard-core placement that finds no room for a disc after rule.max_attempts
  // positions returns an error with the volume fraction reached.
  static StatusOr<FlakeField> Generate(const std::vector<FlakePlacement>& types, double cell_um,
                                       double depth_um, double scale_top, double scale_bottom,
                                       const PlacementRule& rule, Rng& rng);

  const std::vector<Disc>& discs() const { return discs_; }
  double radius(size_t disc) const { return radius_[disc]; }
  double cell_um() const { return cell_; }
  double depth_um() const { return depth_; }

  struct Hit {
    double t = 0;
    int disc = -1;  // -1: none
  };
  // The nearest disc (other than `exclude`) hit by the ray p + t w, 0 < t <= t_max. p in layer frame
  // (x, y in [0, L)); the result's t is along the unwrapped ray.
  Hit Nearest(const Vector3& p, const Vector3& w, double t_max, int exclude) const;
  // Calls visit(disc, t) for every disc hit with 0 < t <= t_max (other than `exclude`), in no particular
  // order; stops early when visit returns false.
  void ForEachHit(const Vector3& p, const Vector3& w, double t_max, int exclude,
                  const std::function<bool(int, double)>& visit) const;

  // Wraps x, y into [0, L).
  Vector3 Wrap(const Vector3& p) const;

 private:
  struct Entry {
    int disc;
    int8_t ox, oy;  // periodic image offset, in cells of L
  };
  void BuildGrid(double radius_max);
  // Traverses the grid cells the ray crosses; cell_visit(entries, t_enter, t_exit, shift_x, shift_y)
  // returns false to stop.
  template <typename F>
  void Traverse(const Vector3& p, const Vector3& w, double t_max, F&& cell_visit) const;
  bool IntersectDisc(const Entry& e, double shift_x, double shift_y, const Vector3& p, const Vector3& w,
                     double* t) const;

  std::vector<Disc> discs_;
  std::vector<double> radius_;  // per disc
  double cell_ = 0, depth_ = 0;
  int nx_ = 1, nz_ = 1;
  double gx_ = 0, gz_ = 0;
  std::vector<uint32_t> cell_start_;  // CSR: entries of cell c are [cell_start_[c], cell_start_[c+1])
  std::vector<Entry> entries_;
};

}  // namespace nacre::full
