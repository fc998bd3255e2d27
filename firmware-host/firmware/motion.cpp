#include "firmware-host/firmware/motion.h"

#include <algorithm>
#include <cmath>

namespace nacre::fw {
namespace {

constexpr double kRadPerMdeg = 3.14159265358979323846 / 180000.0;

struct Vec3 {
  double x, y, z;
};
Vec3 Direction(double theta, double phi) {
  const double s = std::sin(theta);
  return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}
// Pose along the straight joint-space segment, in radians.
struct Joints {
  double v[proto::kAxisCount];
};
double SeparationOf(const Joints& j) {
  const Vec3 a = Direction(j.v[0], j.v[1]);
  const Vec3 b = Direction(j.v[2], j.v[3]);
  const double cx = a.y * b.z - a.z * b.y, cy = a.z * b.x - a.x * b.z, cz = a.x * b.y - a.y * b.x;
  const double dot = a.x * b.x + a.y * b.y + a.z * b.z;
  return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot);
}

}  // namespace

double SeparationRad(const Pose& pose) {
  Joints j;
  for (int k = 0; k < proto::kAxisCount; ++k) j.v[k] = pose.mdeg[static_cast<size_t>(k)] * kRadPerMdeg;
  return SeparationOf(j);
}

int FirstAxisOutsideLimits(const std::array<AxisConfig, proto::kAxisCount>& axes, const Pose& pose) {
  for (int k = 0; k < proto::kAxisCount; ++k) {
    const int32_t v = pose.mdeg[static_cast<size_t>(k)];
    if (v < axes[static_cast<size_t>(k)].min_mdeg || v > axes[static_cast<size_t>(k)].max_mdeg) return k;
  }
  return -1;
}

bool PathClear(const Pose& from, const Pose& to, int32_t min_separation_mdeg, double* first_bad_fraction) {
  // Setpoints are rounded to whole mdeg on each axis, which moves each direction by at most 1 mdeg
  // (0.5 mdeg on each of its two joints): the driven path is checked with that much extra margin.
  const double min_sep = (min_separation_mdeg + 2) * kRadPerMdeg;
  double a0[proto::kAxisCount], d[proto::kAxisCount];
  double lipschitz = 0;  // bound on |d separation / ds|
  for (int k = 0; k < proto::kAxisCount; ++k) {
    a0[k] = from.mdeg[static_cast<size_t>(k)] * kRadPerMdeg;
    d[k] = (to.mdeg[static_cast<size_t>(k)] - static_cast<double>(from.mdeg[static_cast<size_t>(k)])) *
           kRadPerMdeg;
    lipschitz += std::fabs(d[k]);
  }
  auto sep_at = [&](double s) {
    Joints j;
    for (int k = 0; k < proto::kAxisCount; ++k) j.v[k] = a0[k] + s * d[k];
    return SeparationOf(j);
  };
  struct Interval {
    double a, b, sa, sb;
  };
  // Depth-first, leftmost first, so the first failure found is where the path enters the zone. Each split
  // pushes two intervals; depth is capped by the minimum width, so 2 * 64 entries suffice.
  constexpr int kMaxStack = 128;
  constexpr double kMinWidth = 1e-9;
  Interval stack[kMaxStack];
  int top = 0;
  stack[top++] = {0.0, 1.0, sep_at(0.0), sep_at(1.0)};
  while (top > 0) {
    const Interval iv = stack[--top];
    if (iv.sa < min_sep) {
      if (first_bad_fraction) *first_bad_fraction = iv.a;
      return false;
    }
    if (iv.sb < min_sep) {
      // Keep looking left of b for an earlier entry point.
      if (iv.b - iv.a < kMinWidth) {
        if (first_bad_fraction) *first_bad_fraction = iv.b;
        return false;
      }
    } else if (0.5 * (iv.sa + iv.sb - lipschitz * (iv.b - iv.a)) >= min_sep) {
      continue;  // the bound clears this interval
    } else if (iv.b - iv.a < kMinWidth) {
      if (first_bad_fraction) *first_bad_fraction = iv.a;
      return false;  // cannot be cleared at this resolution: refuse (conservative)
    }
    if (top + 2 > kMaxStack) {
      if (first_bad_fraction) *first_bad_fraction = iv.a;
      return false;
    }
    const double m = 0.5 * (iv.a + iv.b);
    const double sm = sep_at(m);
    stack[top++] = {m, iv.b, sm, iv.sb};  // right half processed after the left
    stack[top++] = {iv.a, m, iv.sa, sm};
  }
  return true;
}

void Trajectory::Plan(const Pose& from, const Pose& to, const std::array<AxisConfig, proto::kAxisCount>& axes,
                      uint64_t start_us) {
  from_ = from;
  to_ = to;
  double v_max = 0, a = 0;
  bool any = false;
  for (int k = 0; k < proto::kAxisCount; ++k) {
    const double dist =
        std::fabs(static_cast<double>(to.mdeg[static_cast<size_t>(k)]) - from.mdeg[static_cast<size_t>(k)]);
    if (dist <= 0) continue;
    const double vk = axes[static_cast<size_t>(k)].max_speed_mdeg_s / dist;
    const double ak = axes[static_cast<size_t>(k)].accel_mdeg_s2 / dist;
    v_max = any ? std::min(v_max, vk) : vk;
    a = any ? std::min(a, ak) : ak;
    any = true;
  }
  if (!any) {
    v_max_ = a_ = 1;
    Shape(1.0, 0.0, 1.0, start_us);
    return;
  }
  v_max_ = v_max;
  a_ = a;
  Shape(0.0, 0.0, 1.0, start_us);
}

void Trajectory::Shape(double s0, double v0, double s_end, uint64_t start_us) {
  s0_ = s0;
  v0_ = v0;
  s_end_ = s_end;
  start_us_ = start_us;
  const double dist = std::max(0.0, s_end - s0);
  double vp = v_max_;
  const double need = (vp * vp - v0 * v0) / (2 * a_) + vp * vp / (2 * a_);
  if (need > dist) vp = std::sqrt((2 * a_ * dist + v0 * v0) / 2);
  vp = std::max(vp, v0);
  v_peak_ = vp;
  t_accel_ = (vp - v0) / a_;
  t_decel_ = vp / a_;
  const double d_accel = (vp * vp - v0 * v0) / (2 * a_);
  const double d_decel = vp * vp / (2 * a_);
  t_cruise_ = vp > 0 ? std::max(0.0, (dist - d_accel - d_decel) / vp) : 0.0;
  const double total_s = t_accel_ + t_cruise_ + t_decel_;
  end_us_ = start_us + static_cast<uint64_t>(std::ceil(total_s * 1e6));
}

void Trajectory::Stop(uint64_t now_us) {
  if (now_us >= end_us_) return;
  const double t = (now_us > start_us_ ? static_cast<double>(now_us - start_us_) : 0.0) * 1e-6;
  double s, v;
  if (t < t_accel_) {
    v = v0_ + a_ * t;
    s = s0_ + v0_ * t + 0.5 * a_ * t * t;
  } else if (t < t_accel_ + t_cruise_) {
    v = v_peak_;
    s = s0_ + (v_peak_ * v_peak_ - v0_ * v0_) / (2 * a_) + v_peak_ * (t - t_accel_);
  } else {
    return;  // already decelerating at the planned rate
  }
  const double s_end = std::min(s_end_, s + v * v / (2 * a_));
  v_max_ = v;
  Shape(s, v, s_end, now_us);
}

double Trajectory::PathParameterAt(uint64_t t_us) const {
  if (t_us >= end_us_) return s_end_;
  const double t = (t_us > start_us_ ? static_cast<double>(t_us - start_us_) : 0.0) * 1e-6;
  double s;
  if (t < t_accel_) {
    s = s0_ + v0_ * t + 0.5 * a_ * t * t;
  } else if (t < t_accel_ + t_cruise_) {
    s = s0_ + (v_peak_ * v_peak_ - v0_ * v0_) / (2 * a_) + v_peak_ * (t - t_accel_);
  } else {
    const double td = std::min(t_decel_, t - t_accel_ - t_cruise_);
    const double s_decel_start = s_end_ - v_peak_ * v_peak_ / (2 * a_);
    s = s_decel_start + v_peak_ * td - 0.5 * a_ * td * td;
  }
  return std::clamp(s, std::min(s0_, s_end_), s_end_);
}

Pose Trajectory::At(uint64_t t_us) const {
  const double s = PathParameterAt(t_us);
  Pose p;
  for (size_t k = 0; k < p.mdeg.size(); ++k) {
    const double v = from_.mdeg[k] + s * (static_cast<double>(to_.mdeg[k]) - from_.mdeg[k]);
    p.mdeg[k] = static_cast<int32_t>(std::llround(v));
  }
  return p;
}

}  // namespace nacre::fw
