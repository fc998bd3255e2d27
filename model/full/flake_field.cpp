#include "model/full/flake_field.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "base/check.h"

namespace nacre::full {
namespace {

inline long FloorDiv(long a, long b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
inline long Mod(long a, long b) { return a - FloorDiv(a, b) * b; }

// Samples s in [s_lo, s_hi] from the density proportional to a + b s (non-negative on the interval).
double SampleLinear(double a, double b, double s_lo, double s_hi, double u) {
  const double total = a * (s_hi - s_lo) + 0.5 * b * (s_hi * s_hi - s_lo * s_lo);
  if (std::abs(b) * (s_hi - s_lo) < 1e-9 * std::max(std::abs(a), 1e-300) || total <= 0) {
    return s_lo + u * (s_hi - s_lo);
  }
  // (b/2) s^2 + a s - (a s_lo + b/2 s_lo^2 + u total) = 0.
  const double c = a * s_lo + 0.5 * b * s_lo * s_lo + u * total;
  const double disc = std::max(0.0, a * a + 2 * b * c);
  const double s = 2 * c / (a + std::sqrt(disc));  // stable form of (-a + sqrt(disc)) / b
  return std::clamp(s, s_lo, s_hi);
}

// Draws a disc's type, normal and radius (in this order of random numbers); returns the radius and sets
// *h = r sin(theta_n), the disc's vertical half-extent.
double DrawShape(const FlakePlacement& t, Rng& rng, Disc* d, double* h) {
  d->type = t.type;
  const double theta = t.sample_theta(rng.Uniform());
  const double phi = 2 * kPi * rng.Uniform();
  d->normal = DirectionFromAngles(theta, phi);
  const double radius = t.sample_radius ? t.sample_radius(rng.Uniform()) : t.radius_um;
  *h = radius * std::sin(theta);
  return radius;
}

// Draws a centre: depth s = -z / d kept h away from both faces (density linear with the depth profile),
// then x, y uniform in the cell.
Vector3 DrawCentre(double h, double cell_um, double depth_um, double scale_top, double scale_bottom,
                   Rng& rng) {
  double s;
  if (2 * h < depth_um) {
    const double s_lo = h / depth_um, s_hi = 1 - h / depth_um;
    s = SampleLinear(scale_top, scale_bottom - scale_top, s_lo, s_hi, rng.Uniform());
  } else {
    s = 0.5;
  }
  return Vector3(cell_um * rng.Uniform(), cell_um * rng.Uniform(), -s * depth_um);
}

std::string Short(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

}  // namespace

FlakeField FlakeField::Generate(const std::vector<FlakePlacement>& types, double cell_um, double depth_um,
                                double scale_top, double scale_bottom, Rng& rng) {
  NACRE_CHECK_GT(cell_um, 0);
  NACRE_CHECK_GT(depth_um, 0);
  FlakeField field;
  field.cell_ = cell_um;
  field.depth_ = depth_um;
  double radius_max = 0;
  for (const FlakePlacement& t : types) {
    const double mean_scale = 0.5 * (scale_top + scale_bottom);
    const double m = t.number_density_per_um3 * cell_um * cell_um * depth_um * mean_scale;
    if (!(m > 0)) continue;
    const double whole = std::floor(m);
    const long n = static_cast<long>(whole) + (rng.Uniform() < m - whole ? 1 : 0);
    for (long i = 0; i < n; ++i) {
      Disc d;
      double h;
      const double radius = DrawShape(t, rng, &d, &h);
      d.center = DrawCentre(h, cell_um, depth_um, scale_top, scale_bottom, rng);
      field.discs_.push_back(d);
      field.radius_.push_back(radius);
      radius_max = std::max(radius_max, radius);
    }
  }
  field.BuildGrid(radius_max);
  return field;
}

namespace {

// Disc 1 against disc 2 displaced by [-gap, gap] along n2 (one way round; DiscsIntersect is symmetric).
bool DiscMeetsSlab(const Vector3& c1, const Vector3& n1, double r1, const Vector3& c2, const Vector3& n2,
                   double r2, double gap) {
  const Vector3 d = c2 - c1;
  // Lines of plane 1 parallel to both planes: {c1 + e mh + s u}, e the signed distance from c1, mh the
  // unit projection of n2 onto plane 1 (|m| = sine of the angle between the planes), u = n1 x mh. Such a
  // line lies in plane 2 displaced by delta = e |m| - h2 along n2.
  const double h2 = n2.dot(d);
  const Vector3 m = n2 - n1.dot(n2) * n1;
  double sm = m.norm();
  Vector3 mh;
  if (sm > 1e-9) {
    mh = m / sm;
  } else {  // parallel: any in-plane direction will do, and delta = -h2 on every line
    sm = 0;
    mh = std::abs(n1.x()) < 0.9 ? Vector3(1, 0, 0) : Vector3(0, 1, 0);
    mh = (mh - mh.dot(n1) * n1).normalized();
  }
  double lo = -r1, hi = r1;  // the line must cut disc 1 ...
  if (sm > 0) {              // ... and |delta| <= gap
    lo = std::max(lo, (h2 - gap) / sm);
    hi = std::min(hi, (h2 + gap) / sm);
  } else if (std::abs(h2) > gap) {
    return false;
  }
  if (lo > hi) return false;
  const Vector3 u = n1.cross(mh);
  const double a2 = d.dot(u);  // centre of disc 2's chord along the line (disc 1's chord is centred at 0)
  // Offset of the displaced disc 2's centre from the line, v(e) = v0 + e w; the line cuts disc 2 where
  // |v| <= r2.
  const Vector3 v0 = d - a2 * u - h2 * n2;
  const Vector3 w = sm * n2 - mh;
  const double qa = w.squaredNorm(), qb = v0.dot(w), qc = v0.squaredNorm() - r2 * r2;
  if (qa > 1e-12) {
    const double disc = qb * qb - qa * qc;
    if (disc < 0) return false;
    const double root = std::sqrt(disc);
    lo = std::max(lo, (-qb - root) / qa);
    hi = std::min(hi, (-qb + root) / qa);
    if (lo > hi) return false;
  } else if (qc > 0) {
    return false;
  }
  // The chords overlap where g >= 0; g is concave in e (a sum of square roots of concave quadratics
  // minus a constant), so a ternary search finds its maximum.
  auto g = [&](double e) {
    return std::sqrt(std::max(0.0, r1 * r1 - e * e)) +
           std::sqrt(std::max(0.0, -(v0 + e * w).squaredNorm() + r2 * r2)) - std::abs(a2);
  };
  if (g(lo) >= 0 || g(hi) >= 0) return true;
  const double tol = 1e-9 * (r1 + r2);
  for (int it = 0; it < 100 && hi - lo > tol; ++it) {
    const double e1 = lo + (hi - lo) / 3, e2 = hi - (hi - lo) / 3;
    const double g1 = g(e1), g2 = g(e2);
    if (g1 >= 0 || g2 >= 0) return true;
    if (g1 < g2) {
      lo = e1;
    } else {
      hi = e2;
    }
  }
  return false;
}

}  // namespace

bool DiscsIntersect(const Vector3& c1, const Vector3& n1, double r1, const Vector3& c2, const Vector3& n2,
                    double r2, double gap) {
  if ((c2 - c1).squaredNorm() > (r1 + r2 + gap) * (r1 + r2 + gap)) return false;
  return DiscMeetsSlab(c1, n1, r1, c2, n2, r2, gap) ||
         (gap > 0 && DiscMeetsSlab(c2, n2, r2, c1, n1, r1, gap));
}

namespace {

// Placed discs of a hard-core realisation in lateral x vertical cells at least one interaction range
// wide, so that a candidate is tested against the discs of its cell and the neighbouring ones only.
class CellList {
 public:
  CellList(double cell_um, double depth_um, double range) : cell_(cell_um), depth_(depth_um) {
    nx_ = static_cast<int>(std::clamp(std::floor(cell_um / range), 1.0, 512.0));
    nz_ = static_cast<int>(std::clamp(std::floor(depth_um / range), 1.0, 512.0));
    cells_.resize(static_cast<size_t>(nx_) * nx_ * nz_);
  }
  void Add(int disc, const Vector3& c) { cells_[Index(c)].push_back(disc); }
  // Calls f(disc) for every disc in the cells around c (each cell once); stops when f returns true, and
  // returns whether it did.
  template <typename F>
  bool Any(const Vector3& c, F&& f) const {
    const int ix = CellX(c.x()), iy = CellX(c.y()), iz = CellZ(c.z());
    const int rx = nx_ >= 3 ? 1 : 0;  // fewer than 3 lateral cells: all of them, once (below)
    for (int z = std::max(0, iz - 1); z <= std::min(nz_ - 1, iz + 1); ++z)
      for (int dy = nx_ >= 3 ? -1 : 0; dy <= (nx_ >= 3 ? 1 : nx_ - 1); ++dy)
        for (int dx = -rx; dx <= (nx_ >= 3 ? 1 : nx_ - 1); ++dx) {
          const int cx = nx_ >= 3 ? (ix + dx + nx_) % nx_ : dx;
          const int cy = nx_ >= 3 ? (iy + dy + nx_) % nx_ : dy;
          for (int j : cells_[(static_cast<size_t>(z) * nx_ + cy) * nx_ + cx]) {
            if (f(j)) return true;
          }
        }
    return false;
  }

 private:
  int CellX(double x) const { return std::clamp(static_cast<int>(std::floor(x / cell_ * nx_)), 0, nx_ - 1); }
  int CellZ(double z) const {
    return std::clamp(static_cast<int>(std::floor((z + depth_) / depth_ * nz_)), 0, nz_ - 1);
  }
  size_t Index(const Vector3& c) const {
    return (static_cast<size_t>(CellZ(c.z())) * nx_ + CellX(c.y())) * nx_ + CellX(c.x());
  }
  double cell_, depth_;
  int nx_ = 1, nz_ = 1;
  std::vector<std::vector<int>> cells_;
};

}  // namespace

StatusOr<FlakeField> FlakeField::Generate(const std::vector<FlakePlacement>& types, double cell_um,
                                          double depth_um, double scale_top, double scale_bottom,
                                          const PlacementRule& rule, Rng& rng) {
  if (!rule.non_overlapping) return Generate(types, cell_um, depth_um, scale_top, scale_bottom, rng);
  NACRE_CHECK_GT(cell_um, 0);
  NACRE_CHECK_GT(depth_um, 0);
  NACRE_CHECK_GE(rule.max_attempts, 1);
  FlakeField field;
  field.cell_ = cell_um;
  field.depth_ = depth_um;
  const double mean_scale = 0.5 * (scale_top + scale_bottom);
  // The counts as in the independent placement, then the discs of all types in a random order (so that
  // no type is placed into a layer already crowded by the others).
  std::vector<size_t> order;
  double radius_max = 0, gap_max = 0, requested = 0;
  for (size_t k = 0; k < types.size(); ++k) {
    const FlakePlacement& t = types[k];
    const double m = t.number_density_per_um3 * cell_um * cell_um * depth_um * mean_scale;
    if (!(m > 0)) continue;
    const double whole = std::floor(m);
    const long n = static_cast<long>(whole) + (rng.Uniform() < m - whole ? 1 : 0);
    order.insert(order.end(), static_cast<size_t>(n), k);
    radius_max = std::max(radius_max, t.radius_um);
    gap_max = std::max(gap_max, rule.include_thickness ? t.thickness_um : 0.0);
    requested += t.pvc * mean_scale;
  }
  for (size_t i = order.size(); i > 1; --i) {
    const size_t j = std::min(i - 1, static_cast<size_t>(rng.Uniform() * static_cast<double>(i)));
    std::swap(order[i - 1], order[j]);
  }
  const double range = 2 * radius_max + gap_max;
  CellList cells(cell_um, depth_um, std::max(range, 1e-9));
  std::vector<double> half_thickness;  // per placed disc
  double placed_volume = 0;
  for (size_t i = 0; i < order.size(); ++i) {
    const FlakePlacement& t = types[order[i]];
    Disc d;
    double h;
    const double radius = DrawShape(t, rng, &d, &h);
    const double half_t = rule.include_thickness ? 0.5 * t.thickness_um : 0.0;
    bool placed = false;
    for (int attempt = 0; attempt < rule.max_attempts && !placed; ++attempt) {
      d.center = DrawCentre(h, cell_um, depth_um, scale_top, scale_bottom, rng);
      const bool hit = cells.Any(d.center, [&](int j) {
        const Disc& o = field.discs_[static_cast<size_t>(j)];
        Vector3 delta = o.center - d.center;  // the nearest periodic image (L >= 2.5 D)
        delta.x() -= cell_um * std::round(delta.x() / cell_um);
        delta.y() -= cell_um * std::round(delta.y() / cell_um);
        return DiscsIntersect(Vector3::Zero(), d.normal, radius, delta, o.normal,
                              field.radius_[static_cast<size_t>(j)],
                              half_t + half_thickness[static_cast<size_t>(j)]);
      });
      placed = !hit;
    }
    if (!placed) {
      const double reached = placed_volume / (cell_um * cell_um * depth_um);
      return Status::Error("non-overlapping placement found no room for disc " + std::to_string(i + 1) +
                           " of " + std::to_string(order.size()) + " after " +
                           std::to_string(rule.max_attempts) + " positions: it reached pvc " +
                           Short(reached) + " of the " + Short(requested) +
                           " requested (lower the pvc, or use the independent placement)");
    }
    cells.Add(static_cast<int>(field.discs_.size()), d.center);
    field.discs_.push_back(d);
    field.radius_.push_back(radius);
    half_thickness.push_back(half_t);
    placed_volume += kPi * radius * radius * t.thickness_um;
  }
  field.BuildGrid(radius_max);
  return field;
}

void FlakeField::BuildGrid(double radius_max) {
  // Lateral cells about one diameter wide, vertical cells about one diameter deep (at most 64 of each and
  // at least one); see flake_field.h.
  // An empty field gets a single cell.
  const double size = radius_max > 0 ? 2 * radius_max : std::max(cell_, depth_);
  nx_ = static_cast<int>(std::clamp(std::floor(cell_ / size), 1.0, 256.0));
  nz_ = static_cast<int>(std::clamp(std::ceil(depth_ / size), 1.0, 64.0));
  gx_ = cell_ / nx_;
  gz_ = depth_ / nz_;
  const size_t n_cells = static_cast<size_t>(nx_) * nx_ * nz_;
  std::vector<uint32_t> count(n_cells + 1, 0);
  auto for_each_cell = [&](size_t i, auto&& f) {
    const Disc& d = discs_[i];
    const double r = radius_[i];
    const Vector3& nv = d.normal;
    const double ex = r * std::sqrt(std::max(0.0, 1 - nv.x() * nv.x()));
    const double ey = r * std::sqrt(std::max(0.0, 1 - nv.y() * nv.y()));
    const double ez = r * std::sqrt(std::max(0.0, 1 - nv.z() * nv.z()));
    const long x0 = static_cast<long>(std::floor((d.center.x() - ex) / gx_));
    const long x1 = static_cast<long>(std::floor((d.center.x() + ex) / gx_));
    const long y0 = static_cast<long>(std::floor((d.center.y() - ey) / gx_));
    const long y1 = static_cast<long>(std::floor((d.center.y() + ey) / gx_));
    const long z0 = std::clamp(static_cast<long>(std::floor((d.center.z() - ez + depth_) / gz_)), 0L,
                               static_cast<long>(nz_ - 1));
    const long z1 = std::clamp(static_cast<long>(std::floor((d.center.z() + ez + depth_) / gz_)), 0L,
                               static_cast<long>(nz_ - 1));
    for (long iz = z0; iz <= z1; ++iz)
      for (long iy = y0; iy <= y1; ++iy)
        for (long ix = x0; ix <= x1; ++ix) {
          const long cx = Mod(ix, nx_), cy = Mod(iy, nx_);
          const int8_t ox = static_cast<int8_t>(-FloorDiv(ix, nx_));
          const int8_t oy = static_cast<int8_t>(-FloorDiv(iy, nx_));
          f((static_cast<size_t>(iz) * nx_ + cy) * nx_ + cx, ox, oy);
        }
  };
  for (size_t i = 0; i < discs_.size(); ++i) {
    for_each_cell(i, [&](size_t c, int8_t, int8_t) { ++count[c + 1]; });
  }
  for (size_t c = 0; c < n_cells; ++c) count[c + 1] += count[c];
  cell_start_ = count;
  entries_.resize(count[n_cells]);
  std::vector<uint32_t> fill(count.begin(), count.end() - 1);
  for (size_t i = 0; i < discs_.size(); ++i) {
    for_each_cell(i, [&](size_t c, int8_t ox, int8_t oy) {
      entries_[fill[c]++] = Entry{static_cast<int>(i), ox, oy};
    });
  }
}

Vector3 FlakeField::Wrap(const Vector3& p) const {
  Vector3 q = p;
  q.x() -= cell_ * std::floor(q.x() / cell_);
  q.y() -= cell_ * std::floor(q.y() / cell_);
  if (q.x() >= cell_) q.x() = 0;
  if (q.y() >= cell_) q.y() = 0;
  return q;
}

template <typename F>
void FlakeField::Traverse(const Vector3& p, const Vector3& w, double t_max, F&& cell_visit) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  long ix = static_cast<long>(std::floor(p.x() / gx_));
  long iy = static_cast<long>(std::floor(p.y() / gx_));
  long iz = std::clamp(static_cast<long>(std::floor((p.z() + depth_) / gz_)), 0L, static_cast<long>(nz_ - 1));
  auto setup = [&](double pa, double wa, long i, double g, double base, int* step, double* t_next,
                   double* t_delta) {
    if (wa > 0) {
      *step = 1;
      *t_next = ((i + 1) * g + base - pa) / wa;
      *t_delta = g / wa;
    } else if (wa < 0) {
      *step = -1;
      *t_next = (i * g + base - pa) / wa;
      *t_delta = -g / wa;
    } else {
      *step = 0;
      *t_next = kInf;
      *t_delta = kInf;
    }
  };
  int sx, sy, sz;
  double tx, ty, tz, dx, dy, dz;
  setup(p.x(), w.x(), ix, gx_, 0, &sx, &tx, &dx);
  setup(p.y(), w.y(), iy, gx_, 0, &sy, &ty, &dy);
  setup(p.z(), w.z(), iz, gz_, -depth_, &sz, &tz, &dz);
  double t_enter = 0;
  for (int guard = 0; guard < 1 << 22; ++guard) {
    const double t_exit = std::min({tx, ty, tz, t_max});
    const long cx = Mod(ix, nx_), cy = Mod(iy, nx_);
    const double shift_x = static_cast<double>(FloorDiv(ix, nx_)) * cell_;
    const double shift_y = static_cast<double>(FloorDiv(iy, nx_)) * cell_;
    const size_t c = (static_cast<size_t>(iz) * nx_ + cy) * nx_ + cx;
    if (!cell_visit(c, t_enter, t_exit, shift_x, shift_y)) return;
    if (t_exit >= t_max) return;
    if (tx <= ty && tx <= tz) {
      ix += sx;
      tx += dx;
    } else if (ty <= tz) {
      iy += sy;
      ty += dy;
    } else {
      iz += sz;
      tz += dz;
      if (iz < 0 || iz >= nz_) return;
    }
    t_enter = t_exit;
  }
}

bool FlakeField::IntersectDisc(const Entry& e, double shift_x, double shift_y, const Vector3& p,
                               const Vector3& w, double* t) const {
  const Disc& d = discs_[e.disc];
  const Vector3 c(d.center.x() + e.ox * cell_ + shift_x, d.center.y() + e.oy * cell_ + shift_y, d.center.z());
  const double denom = w.dot(d.normal);
  if (std::abs(denom) < 1e-14) return false;
  const double tt = (c - p).dot(d.normal) / denom;
  if (!(tt > 0)) return false;
  const Vector3 q = p + tt * w - c;
  const double r = radius_[e.disc];
  if (q.squaredNorm() > r * r) return false;
  *t = tt;
  return true;
}

FlakeField::Hit FlakeField::Nearest(const Vector3& p, const Vector3& w, double t_max, int exclude) const {
  Hit best;
  best.t = t_max;
  if (discs_.empty()) return best;
  Traverse(p, w, t_max, [&](size_t c, double t_enter, double t_exit, double sx, double sy) {
    for (uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const Entry& e = entries_[k];
      if (e.disc == exclude) continue;
      double t;
      if (IntersectDisc(e, sx, sy, p, w, &t) && t >= t_enter * (1 - 1e-12) && t <= t_exit && t < best.t) {
        best.t = t;
        best.disc = e.disc;
      }
    }
    return best.disc < 0;
  });
  return best;
}

void FlakeField::ForEachHit(const Vector3& p, const Vector3& w, double t_max, int exclude,
                            const std::function<bool(int, double)>& visit) const {
  if (discs_.empty()) return;
  Traverse(p, w, t_max, [&](size_t c, double t_enter, double t_exit, double sx, double sy) {
    for (uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const Entry& e = entries_[k];
      if (e.disc == exclude) continue;
      double t;
      // Half-open cell ranges [t_enter, t_exit) so that a hit on a cell boundary counts once.
      if (IntersectDisc(e, sx, sy, p, w, &t) && t >= t_enter && t < t_exit && t <= t_max) {
        if (!visit(e.disc, t)) return false;
      }
    }
    return true;
  });
}

}  // namespace nacre::full
