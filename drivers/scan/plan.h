// Scan plans: the geometries a scan measures, and the order in which the rig visits them.
//
// A plan is a list of (wi, wo) geometries in the frame of docs/conventions.md. Three built-in kinds match
// what paint labs measure: the ASTM E2194 multi-angle set, an in-plane sweep of the detector at fixed
// incidence, and a hemispherical grid. A plan file (JSON, schema "nacre.plan/1", docs/scan.md) names one
// of those kinds with its parameters, or lists geometries explicitly.
//
// Ordering: the rig moves its four axes (source zenith/azimuth, detector zenith/azimuth) at once, each
// with a trapezoidal velocity profile, so a move takes as long as its slowest axis. OrderForTravel()
// finds a short visiting order (nearest neighbour, then 2-opt) under those kinematics and the collision
// zone, and reports its travel time against the plan's own order.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"

namespace nacre::scan {

struct ScanPlan {
  std::string name;
  std::vector<Geometry> geometries;
};

ScanPlan AstmE2194Plan();
// Detector swept in the plane of incidence from theta_o_min to theta_o_max (signed: negative values lie
// on the light's side, phi_o = phi_i; positive on the mirror side, phi_o = phi_i + 180°) every step_deg,
// skipping positions closer than min_separation_deg to the source.
ScanPlan InPlaneSweep(double theta_i_deg, double theta_o_min_deg, double theta_o_max_deg, double step_deg,
                      double min_separation_deg);
// For each incidence zenith, detector positions on a grid of zenith (step) x azimuth (step) over the
// hemisphere up to theta_o_max_deg, skipping those closer than min_separation_deg to the source.
ScanPlan HemisphericalGrid(const std::vector<double>& theta_i_deg, double theta_o_step_deg,
                           double theta_o_max_deg, double phi_o_step_deg, double min_separation_deg);

// The most geometries a plan file may hold (a plan is refused before it is built beyond this).
inline constexpr size_t kMaxPlanGeometries = 1000000;

// Reads a "nacre.plan/1" JSON file; errors name the JSON field.
StatusOr<ScanPlan> LoadPlanFile(const std::string& path);
StatusOr<ScanPlan> ParsePlan(const std::string& json_text, const std::string& source);

// Kinematics of the rig's four axes (docs/firmware.md gives the real rig's figures).
struct AxisKinematics {
  double max_speed_deg_s = 30;
  double max_accel_deg_s2 = 60;
};
struct RigKinematics {
  AxisKinematics source_zenith{20, 40};
  AxisKinematics source_azimuth{30, 60};
  AxisKinematics detector_zenith{30, 60};
  AxisKinematics detector_azimuth{30, 60};
  // Forbidden zone: source and detector directions closer than this would collide / shadow.
  double min_separation_deg = 5;
  double settle_s = 0.2;  // after each move
};

// Joint coordinates of a geometry: {source zenith, source azimuth, detector zenith, detector azimuth},
// azimuths in (-180°, 180°] as the rig's rings take them (they do not wrap).
std::array<double, 4> JointsOf(const Geometry& g);
// Time for one axis to travel `distance_deg` from rest to rest (triangular or trapezoidal profile).
double AxisMoveTime(double distance_deg, const AxisKinematics& k);
// Time of a move between two geometries, the axes moving together along a straight joint-space segment
// as the firmware drives them. A segment through the forbidden zone is refused by the firmware, so such
// a move is priced as the scanner makes it: two legs (source first or detector first), or failing those
// a conservative longer detour.
double MoveTime(const Geometry& from, const Geometry& to, const RigKinematics& k);
// True when the geometry itself lies in the forbidden zone.
bool InForbiddenZone(const Geometry& g, const RigKinematics& k);

struct PlanOrder {
  std::vector<size_t> order;  // indices into the plan's geometries, in visiting order
  double travel_s = 0;        // total travel time of `order`, from the home position
  double naive_travel_s = 0;  // total travel time of the plan's own order
  double Ratio() const { return naive_travel_s > 0 ? travel_s / naive_travel_s : 1.0; }
};
// Starts from `start` (the rig's position after homing and references). Deterministic. Plans of up to
// kExactOrderMax geometries are ordered as a whole (nearest neighbour, then 2-opt, on the full travel-time
// matrix); larger ones are swept by source position and detector zenith band first, then ordered so window
// by window (memory and time linear in the plan's size).
inline constexpr size_t kExactOrderMax = 500;
PlanOrder OrderForTravel(const ScanPlan& plan, const RigKinematics& k, const Geometry& start);

}  // namespace nacre::scan
