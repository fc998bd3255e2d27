#include "model/full/flake_field.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "model/core/check.h"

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
      d.type = t.type;
      const double theta = t.sample_theta(rng.Uniform());
      const double phi = 2 * kPi * rng.Uniform();
      d.normal = DirectionFromAngles(theta, phi);
      const double radius = t.sample_radius ? t.sample_radius(rng.Uniform()) : t.radius_um;
      const double h = radius * std::sin(theta);
      // Depth s = -z / d of the centre, kept h away from both faces.
      double s;
      if (2 * h < depth_um) {
        const double s_lo = h / depth_um, s_hi = 1 - h / depth_um;
        s = SampleLinear(scale_top, scale_bottom - scale_top, s_lo, s_hi, rng.Uniform());
      } else {
        s = 0.5;
      }
      d.center = Vector3(cell_um * rng.Uniform(), cell_um * rng.Uniform(), -s * depth_um);
      field.discs_.push_back(d);
      field.radius_.push_back(radius);
      radius_max = std::max(radius_max, radius);
    }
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
  const Vector3 c(d.center.x() + e.ox * cell_ + shift_x, d.center.y() + e.oy * cell_ + shift_y,
                  d.center.z());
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
      if (IntersectDisc(e, sx, sy, p, w, &t) && t >= t_enter * (1 - 1e-12) && t <= t_exit &&
          t < best.t) {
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
