// Motion planning of the rig controller: the geometry of the collision zone, soft-limit checks, the check of
// a whole straight-line path against the zone, and the coordinated trapezoidal profile that moves all four
// axes along that straight line (so the path that was checked is the path that is driven, Stop included).
#pragma once

#include <array>
#include <cstdint>

#include "firmware-host/protocol/messages.h"

namespace nacre::fw {

using proto::AxisConfig;
using proto::Pose;

// Angle in radians between the source direction (θi, φi) and the detector direction (θo, φo).
double SeparationRad(const Pose& pose);

// Index of the first axis outside [min_mdeg, max_mdeg], or -1 when all are inside.
int FirstAxisOutsideLimits(const std::array<AxisConfig, proto::kAxisCount>& axes, const Pose& pose);

// Whether the straight joint-space segment from `from` to `to` keeps the separation >= min_separation_mdeg
// everywhere (not only at samples): the direction of an arm moves by at most |Δθ| + |Δφ| when its joints move
// by Δθ, Δφ, which bounds the separation between two samples; intervals the bound cannot clear are bisected.
// Returns true when clear; otherwise false with *first_bad_fraction (0..1) where the zone is entered.
bool PathClear(const Pose& from, const Pose& to, int32_t min_separation_mdeg, double* first_bad_fraction);

// One-dimensional trapezoidal profile of the path parameter s in [0, 1] (s = 0 at `from`, 1 at `to`).
class Trajectory {
 public:
  // Plans from rest at `from` to rest at `to`, starting at `start_us`, with each axis's speed and
  // acceleration limits respected. A zero-length move is done at once.
  void Plan(const Pose& from, const Pose& to, const std::array<AxisConfig, proto::kAxisCount>& axes,
            uint64_t start_us);
  // Replans to decelerate at the planned rate from the state at `now_us` to rest, on the same line.
  void Stop(uint64_t now_us);
  // Setpoint at `t_us` (clamped to the plan's ends), rounded to whole mdeg.
  Pose At(uint64_t t_us) const;
  double PathParameterAt(uint64_t t_us) const;
  bool Done(uint64_t t_us) const { return t_us >= end_us_; }
  uint64_t end_us() const { return end_us_; }
  uint64_t duration_us() const { return end_us_ - start_us_; }
  const Pose& from() const { return from_; }
  const Pose& to() const { return to_; }

 private:
  // s(t) from state (s0_, v0_) at start_us_: accelerate at a_ to v_peak_, cruise, decelerate at a_ to rest
  // at s_end_.
  void Shape(double s0, double v0, double s_end, uint64_t start_us);
  Pose from_{}, to_{};
  double a_ = 1, v_max_ = 1;  // limits in s-units per second (squared)
  double s0_ = 0, v0_ = 0, s_end_ = 0, v_peak_ = 0;
  double t_accel_ = 0, t_cruise_ = 0, t_decel_ = 0;  // seconds
  uint64_t start_us_ = 0, end_us_ = 0;
};

}  // namespace nacre::fw
