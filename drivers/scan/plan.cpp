#include "drivers/scan/plan.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <tuple>

#include "base/csv.h"
#include "base/text_file.h"

namespace nacre::scan {
namespace {

// Azimuth as the rig's rings take it: (-180°, 180°] (docs/firmware.md: the rings do not wrap).
double Wrap180(double deg) {
  double d = std::fmod(deg, 360.0);
  if (d <= -180) d += 360.0;
  if (d > 180) d -= 360.0;
  return d;
}

double Separation(const std::array<double, 4>& j) {
  const Vector3 s = DirectionFromAngles(Radians(j[0]), Radians(j[1]));
  const Vector3 d = DirectionFromAngles(Radians(j[2]), Radians(j[3]));
  return Degrees(std::acos(std::clamp(s.dot(d), -1.0, 1.0)));
}

const AxisKinematics& Axis(const RigKinematics& k, int i) {
  switch (i) {
    case 0:
      return k.source_zenith;
    case 1:
      return k.source_azimuth;
    case 2:
      return k.detector_zenith;
    default:
      return k.detector_azimuth;
  }
}

// A coordinated move of the axes selected by `mask` (others stay) along the straight joint-space segment,
// as the firmware drives it: every axis starts and arrives together, so the move takes as long as its
// slowest axis. Returns infinity when the segment passes through the forbidden zone (checked at 64 points;
// the firmware checks exactly and refuses such a move).
double LegTime(const std::array<double, 4>& from, const std::array<double, 4>& to, unsigned mask,
               const RigKinematics& k, std::array<double, 4>* end) {
  std::array<double, 4> delta{};
  double t_max = 0;
  for (int i = 0; i < 4; ++i) {
    if (!(mask & (1u << i))) continue;
    delta[i] = to[i] - from[i];
    t_max = std::max(t_max, AxisMoveTime(std::abs(delta[i]), Axis(k, i)));
  }
  constexpr int kChecks = 64;
  for (int s = 0; s <= kChecks; ++s) {
    std::array<double, 4> p = from;
    for (int i = 0; i < 4; ++i) p[i] = from[i] + delta[i] * s / kChecks;
    if (Separation(p) < k.min_separation_deg) return INFINITY;
  }
  *end = from;
  for (int i = 0; i < 4; ++i)
    if (mask & (1u << i)) (*end)[i] = to[i];
  return t_max;
}

StatusOr<double> NumberAt(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) return Status::Error(where + "." + key + ": missing; expected a number");
  if (!j[key].is_number()) return Status::Error(where + "." + key + ": expected a number");
  return j[key].get<double>();
}

}  // namespace

ScanPlan AstmE2194Plan() {
  ScanPlan p{"astm-e2194", {}};
  for (const auto& g : AstmE2194Geometries()) p.geometries.push_back(g.geometry);
  return p;
}

// Generated plans keep this margin over the rig's collision zone: a geometry exactly at the zone's edge
// (in-plane 50° against 45° incidence is 5.000°) can end a move inside it once the joints are quantised
// to encoder steps, and is then refused by the firmware.
constexpr double kPlanMarginDeg = 0.5;

ScanPlan InPlaneSweep(double theta_i_deg, double theta_o_min_deg, double theta_o_max_deg, double step_deg,
                      double min_separation_deg) {
  NACRE_CHECK_GT(step_deg, 0);
  ScanPlan p{"in-plane", {}};
  const Vector3 wi = DirectionFromDeg({theta_i_deg, 0});
  const int n = static_cast<int>(std::floor((theta_o_max_deg - theta_o_min_deg) / step_deg + 1e-9));
  for (int s = 0; s <= n; ++s) {
    const double t = theta_o_min_deg + s * step_deg;
    const Geometry g{{theta_i_deg, 0}, {std::abs(t), t < 0 ? 0.0 : 180.0}};
    const Vector3 wo = DirectionFromDeg(g.out);
    if (Degrees(std::acos(std::clamp(wi.dot(wo), -1.0, 1.0))) < min_separation_deg + kPlanMarginDeg) continue;
    p.geometries.push_back(g);
  }
  return p;
}

ScanPlan HemisphericalGrid(const std::vector<double>& theta_i_deg, double theta_o_step_deg,
                           double theta_o_max_deg, double phi_o_step_deg, double min_separation_deg) {
  NACRE_CHECK_GT(theta_o_step_deg, 0);
  NACRE_CHECK_GT(phi_o_step_deg, 0);
  ScanPlan p{"hemisphere", {}};
  for (double ti : theta_i_deg) {
    const Vector3 wi = DirectionFromDeg({ti, 0});
    p.geometries.push_back({{ti, 0}, {0, 0}});
    if (Degrees(std::acos(std::clamp(wi.z(), -1.0, 1.0))) < min_separation_deg + kPlanMarginDeg)
      p.geometries.pop_back();
    for (double to = theta_o_step_deg; to <= theta_o_max_deg + 1e-9; to += theta_o_step_deg) {
      for (double po = 0; po < 360 - 1e-9; po += phi_o_step_deg) {
        const Geometry g{{ti, 0}, {to, po}};
        const Vector3 wo = DirectionFromDeg(g.out);
        if (Degrees(std::acos(std::clamp(wi.dot(wo), -1.0, 1.0))) < min_separation_deg + kPlanMarginDeg)
          continue;
        p.geometries.push_back(g);
      }
    }
  }
  return p;
}

StatusOr<ScanPlan> ParsePlan(const std::string& json_text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    return Status::Error(source + ": " + JsonSyntaxError(json_text, e.byte, e.what()));
  } catch (const nlohmann::json::out_of_range& e) {  // a number literal beyond a double, found by plan_fuzzer
    return Status::Error(source + ": " + JsonNumberOutOfRange(json_text, e.what()));
  } catch (const nlohmann::json::exception& e) {
    return Status::Error(source + ": JSON error: " + e.what());
  }
  if (!j.is_object()) return Status::Error(source + ": expected a JSON object");
  if (!j.contains("schema") || !j["schema"].is_string() || j["schema"] != "nacre.plan/1")
    return Status::Error(source + ": schema: expected \"nacre.plan/1\"");
  if (!j.contains("kind") || !j["kind"].is_string())
    return Status::Error(source + ": kind: expected one of astm-e2194, in-plane, hemisphere, list");
  const std::string kind = j["kind"];
  const std::string where = source + ": ";
  double min_sep = 5.0;
  if (j.contains("min_separation_deg")) {
    const auto& v = j["min_separation_deg"];
    if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() < 90))
      return Status::Error(where + "plan.min_separation_deg: expected a number in [0, 90)");
    min_sep = v.get<double>();
  }
  // A plan is refused before it is built when it would hold more geometries than any scan measures
  // (a step of 1e-300 would otherwise overflow the count or never end).
  auto too_many = [&](double count) -> std::optional<Status> {
    if (count <= static_cast<double>(kMaxPlanGeometries)) return std::nullopt;
    return Status::Error(where + "plan: " + FormatDouble(std::floor(count)) + " geometries; at most " +
                         std::to_string(kMaxPlanGeometries) + " (make the steps larger)");
  };
  auto num = [&](const std::string& key) { return NumberAt(j, key, "plan"); };
  ScanPlan plan;
  if (kind == "astm-e2194") {
    plan = AstmE2194Plan();
  } else if (kind == "in-plane") {
    auto ti = num("theta_i_deg"), lo = num("theta_o_min_deg"), hi = num("theta_o_max_deg"),
         st = num("step_deg");
    for (auto* v : {&ti, &lo, &hi, &st})
      if (!v->ok()) return v->status().WithContext(source);
    if (!(*st > 0)) return Status::Error(where + "plan.step_deg: expected a number > 0");
    if (!(*hi >= *lo)) return Status::Error(where + "plan.theta_o_max_deg: expected >= theta_o_min_deg");
    if (std::abs(*lo) >= 90 || std::abs(*hi) >= 90 || *ti < 0 || *ti >= 90)
      return Status::Error(where + "plan: angles must lie in (-90°, 90°)");
    if (auto e = too_many((*hi - *lo) / *st + 1)) return *e;
    plan = InPlaneSweep(*ti, *lo, *hi, *st, min_sep);
  } else if (kind == "hemisphere") {
    if (!j.contains("theta_i_deg") || !j["theta_i_deg"].is_array())
      return Status::Error(where + "plan.theta_i_deg: expected an array of numbers");
    std::vector<double> tis;
    for (const auto& v : j["theta_i_deg"]) {
      if (!v.is_number() || v.get<double>() < 0 || v.get<double>() >= 90)
        return Status::Error(where + "plan.theta_i_deg: expected numbers in [0, 90)");
      tis.push_back(v.get<double>());
    }
    auto st = num("theta_o_step_deg"), mx = num("theta_o_max_deg"), ps = num("phi_o_step_deg");
    for (auto* v : {&st, &mx, &ps})
      if (!v->ok()) return v->status().WithContext(source);
    if (!(*st > 0) || !(*ps > 0)) return Status::Error(where + "plan: steps must be > 0");
    if (!(*mx > 0 && *mx < 90)) return Status::Error(where + "plan.theta_o_max_deg: expected (0, 90)");
    if (auto e = too_many(static_cast<double>(tis.size()) * (*mx / *st + 1) * (360 / *ps + 1))) return *e;
    plan = HemisphericalGrid(tis, *st, *mx, *ps, min_sep);
  } else if (kind == "list") {
    if (!j.contains("geometries") || !j["geometries"].is_array())
      return Status::Error(where + "plan.geometries: expected an array of [theta_i, phi_i, theta_o, phi_o]");
    plan.name = "list";
    if (auto e = too_many(static_cast<double>(j["geometries"].size()))) return *e;
    for (size_t i = 0; i < j["geometries"].size(); ++i) {
      const auto& g = j["geometries"][i];
      const std::string at = where + "plan.geometries[" + std::to_string(i) + "]";
      if (!g.is_array() || g.size() != 4)
        return Status::Error(at + ": expected [theta_i, phi_i, theta_o, phi_o]");
      for (const auto& v : g)
        if (!v.is_number()) return Status::Error(at + ": expected 4 numbers (degrees)");
      const Geometry geo{{g[0].get<double>(), g[1].get<double>()}, {g[2].get<double>(), g[3].get<double>()}};
      if (geo.in.theta_deg < 0 || geo.in.theta_deg >= 90 || geo.out.theta_deg < 0 || geo.out.theta_deg >= 90)
        return Status::Error(at + ": zenith angles must lie in [0, 90)");
      plan.geometries.push_back(geo);
    }
  } else {
    return Status::Error(where + "kind: '" + kind +
                         "'; expected one of astm-e2194, in-plane, hemisphere, list");
  }
  if (j.contains("name") && j["name"].is_string()) plan.name = j["name"];
  if (plan.geometries.empty()) return Status::Error(where + "the plan has no geometries");
  return plan;
}

StatusOr<ScanPlan> LoadPlanFile(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return ParsePlan(text, path);
}

std::array<double, 4> JointsOf(const Geometry& g) {
  return {g.in.theta_deg, Wrap180(g.in.phi_deg), g.out.theta_deg, Wrap180(g.out.phi_deg)};
}

double AxisMoveTime(double distance_deg, const AxisKinematics& k) {
  const double d = std::abs(distance_deg);
  if (d == 0) return 0;
  const double a = k.max_accel_deg_s2, v = k.max_speed_deg_s;
  const double d_ramp = v * v / a;  // accelerate to v and back to rest
  if (d <= d_ramp) return 2 * std::sqrt(d / a);
  return 2 * v / a + (d - d_ramp) / v;
}

bool InForbiddenZone(const Geometry& g, const RigKinematics& k) {
  return Separation(JointsOf(g)) < k.min_separation_deg;
}

double MoveTime(const Geometry& from, const Geometry& to, const RigKinematics& k) {
  const auto a = JointsOf(from), b = JointsOf(to);
  std::array<double, 4> end;
  const double direct = LegTime(a, b, 0xF, k, &end);
  if (std::isfinite(direct)) return direct + k.settle_s;
  // Two legs: the source's axes then the detector's, or the other way round.
  double best = INFINITY;
  for (unsigned first : {0x3u, 0xCu}) {
    std::array<double, 4> mid, fin;
    const double t1 = LegTime(a, b, first, k, &mid);
    if (!std::isfinite(t1)) continue;
    const double t2 = LegTime(mid, b, 0xFu & ~first, k, &fin);
    best = std::min(best, t1 + t2 + 2 * k.settle_s);
  }
  if (std::isfinite(best)) return best;
  // Otherwise the scanner detours further (docs/scan.md); priced conservatively as every axis moved in
  // turn, the detector zenith twice as far as it has to go plus twice the separation.
  double sequential = 0;
  for (int i = 0; i < 4; ++i) {
    const double d = std::abs(b[i] - a[i]) * (i == 2 ? 2 : 1) + (i == 2 ? 2 * k.min_separation_deg : 0);
    sequential += AxisMoveTime(d, Axis(k, i));
  }
  return sequential + 4 * k.settle_s;
}

namespace {

// Nearest neighbour from `start`, then 2-opt on the open path, over a full travel-time matrix: O(n^2)
// memory and about O(n^2) time a pass. Returns indices into `points` in visiting order.
std::vector<size_t> OrderExactly(const std::vector<Geometry>& points, const RigKinematics& k,
                                 const Geometry& start) {
  const size_t n = points.size();
  // Travel-time matrix; row n is the start position.
  std::vector<double> t((n + 1) * n);
  auto T = [&](size_t from, size_t to) -> double& { return t[from * n + to]; };
  for (size_t i = 0; i <= n; ++i) {
    const Geometry& gi = i == n ? start : points[i];
    for (size_t j = 0; j < n; ++j) T(i, j) = MoveTime(gi, points[j], k);
  }
  std::vector<size_t> order;
  std::vector<bool> used(n, false);
  size_t at = n;
  for (size_t step = 0; step < n; ++step) {
    size_t best = n;
    for (size_t j = 0; j < n; ++j)
      if (!used[j] && (best == n || T(at, j) < T(at, best))) best = j;
    used[best] = true;
    order.push_back(best);
    at = best;
  }
  // 2-opt on the open path. Moves are nearly but not exactly symmetric (axes differ), so the reversed
  // segment's cost is taken from prefix sums of the forward and the backward edge costs: O(1) a candidate.
  std::vector<double> fwd(n, 0.0), bwd(n, 0.0);  // fwd[k] = sum of T(o[m], o[m+1]) for m < k
  auto prefix = [&] {
    for (size_t m = 1; m < n; ++m) {
      fwd[m] = fwd[m - 1] + T(order[m - 1], order[m]);
      bwd[m] = bwd[m - 1] + T(order[m], order[m - 1]);
    }
  };
  prefix();
  bool improved = true;
  for (int pass = 0; improved && pass < 100; ++pass) {
    improved = false;
    for (size_t i = 0; i + 1 < n; ++i) {
      for (size_t j = i + 1; j < n; ++j) {
        const size_t before = i == 0 ? n : order[i - 1];  // n: the start position
        const double old_in = T(before, order[i]);
        const double new_in = T(before, order[j]);
        const double old_out = j + 1 < n ? T(order[j], order[j + 1]) : 0.0;
        const double new_out = j + 1 < n ? T(order[i], order[j + 1]) : 0.0;
        const double delta = (new_in - old_in) + (new_out - old_out) + (bwd[j] - bwd[i]) - (fwd[j] - fwd[i]);
        if (delta < -1e-9) {
          std::reverse(order.begin() + static_cast<long>(i), order.begin() + static_cast<long>(j) + 1);
          prefix();
          improved = true;
        }
      }
    }
  }
  return order;
}

// Travel time of visiting `order` from `start`.
double PathTime(const ScanPlan& plan, const std::vector<size_t>& order, const RigKinematics& k,
                const Geometry& start) {
  double c = 0;
  const Geometry* at = &start;
  for (size_t i : order) {
    c += MoveTime(*at, plan.geometries[i], k);
    at = &plan.geometries[i];
  }
  return c;
}

}  // namespace

PlanOrder OrderForTravel(const ScanPlan& plan, const RigKinematics& k, const Geometry& start) {
  const size_t n = plan.geometries.size();
  PlanOrder result;
  if (n == 0) return result;
  std::vector<size_t> naive(n);
  for (size_t i = 0; i < n; ++i) naive[i] = i;
  result.naive_travel_s = PathTime(plan, naive, k, start);

  std::vector<size_t> order;
  if (n <= kExactOrderMax) {
    order = OrderExactly(plan.geometries, k, start);
  } else {
    // A matrix of a large plan does not fit (10,000 geometries: 800 MB, and minutes of 2-opt). Sweep
    // first, as one would by hand: by source position (1° steps), within it by detector zenith in 10°
    // bands, the detector azimuth running up and down in turn; then order each window of kExactOrderMax
    // consecutive geometries exactly, starting where the last one ended. O(n w) time and O(w^2) memory.
    std::vector<size_t> sweep = naive;
    auto key = [&](size_t i) {
      const auto j = JointsOf(plan.geometries[i]);
      const long src_zen = std::lround(j[0]), src_az = std::lround(j[1]);
      const long band = static_cast<long>(std::floor(j[2] / 10));
      const double az = (band % 2 == 0) ? j[3] : -j[3];
      return std::make_tuple(src_zen, src_az, band, az, i);
    };
    std::sort(sweep.begin(), sweep.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
    Geometry at = start;
    for (size_t first = 0; first < n; first += kExactOrderMax) {
      const size_t last = std::min(n, first + kExactOrderMax);
      std::vector<Geometry> window;
      for (size_t m = first; m < last; ++m) window.push_back(plan.geometries[sweep[m]]);
      for (size_t w : OrderExactly(window, k, at)) order.push_back(sweep[first + w]);
      at = plan.geometries[order.back()];
    }
  }
  double current = PathTime(plan, order, k, start);
  if (current > result.naive_travel_s) {  // never worse than the plan's own order
    order = naive;
    current = result.naive_travel_s;
  }
  result.order = std::move(order);
  result.travel_s = current;
  return result;
}

}  // namespace nacre::scan
