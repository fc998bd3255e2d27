#include "drivers/scan/plan.h"

#include <gtest/gtest.h>

#include <random>

namespace nacre::scan {
namespace {

TEST(PlanTest, AstmPlanHasSixGeometries) {
  const ScanPlan p = AstmE2194Plan();
  ASSERT_EQ(p.geometries.size(), 6u);
  EXPECT_EQ(p.geometries[0].out.theta_deg, 60);
}

TEST(PlanTest, InPlaneSweepSkipsTheForbiddenZone) {
  const ScanPlan p = InPlaneSweep(45, -80, 80, 5, 10);
  for (const Geometry& g : p.geometries) {
    const double sep = Degrees(std::acos(DirectionFromDeg(g.in).dot(DirectionFromDeg(g.out))));
    EXPECT_GE(sep, 10.5 - 1e-9);  // the zone plus the plans' 0.5° margin
  }
  // -80..80 every 5 is 33 positions; -40, -45 and -50 lie within 10° of the source at 45°, and -35 and
  // -55 on the zone's edge (exactly 10°), which the margin leaves out: the demo's sweep had its edge
  // geometry refused by the firmware once the joints were quantised.
  EXPECT_EQ(p.geometries.size(), 28u);
}

TEST(PlanTest, AxisMoveTimeProfiles) {
  const AxisKinematics k{30, 60};
  // Triangular: d <= v^2/a = 15°: t = 2 sqrt(d/a).
  EXPECT_NEAR(AxisMoveTime(15, k), 2 * std::sqrt(15.0 / 60), 1e-12);
  // Trapezoidal: t = 2v/a + (d - v^2/a)/v.
  EXPECT_NEAR(AxisMoveTime(90, k), 1.0 + 75.0 / 30, 1e-12);
  EXPECT_EQ(AxisMoveTime(0, k), 0);
}

TEST(PlanTest, MoveThroughTheSourceIsDetoured) {
  RigKinematics k;
  k.settle_s = 0;
  // Detector swings in the plane of incidence across the source at (30°, 0°): from (60°, 0°) to (0°, 0°)
  // passes through it, so the planner must not price it as a direct move.
  const Geometry from{{30, 0}, {60, 0}}, to{{30, 0}, {0, 0}};
  const double direct = AxisMoveTime(60, k.detector_zenith);
  EXPECT_GT(MoveTime(from, to, k), direct + 1e-6);
  // A move that stays clear is priced as its slowest axis.
  const Geometry a{{30, 0}, {30, 180}}, b{{30, 0}, {60, 180}};
  EXPECT_NEAR(MoveTime(a, b, k), AxisMoveTime(30, k.detector_zenith), 1e-12);
}

TEST(PlanTest, OrderingNeverWorseAndVisitsEachOnce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> th(0, 80), ph(0, 360);
  ScanPlan p{"random", {}};
  RigKinematics k;
  while (p.geometries.size() < 60) {
    Geometry g{{th(rng), ph(rng)}, {th(rng), ph(rng)}};
    if (!InForbiddenZone(g, k)) p.geometries.push_back(g);
  }
  const PlanOrder o = OrderForTravel(p, k, {{0, 0}, {30, 180}});
  ASSERT_EQ(o.order.size(), p.geometries.size());
  std::vector<int> seen(p.geometries.size(), 0);
  for (size_t i : o.order) seen[i]++;
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_LE(o.travel_s, o.naive_travel_s);
  EXPECT_LT(o.Ratio(), 0.8) << "random order should be much improved";
  // The reported time is the time of the reported order.
  double t = MoveTime({{0, 0}, {30, 180}}, p.geometries[o.order[0]], k);
  for (size_t i = 1; i < o.order.size(); ++i)
    t += MoveTime(p.geometries[o.order[i - 1]], p.geometries[o.order[i]], k);
  EXPECT_NEAR(t, o.travel_s, 1e-9);
}

TEST(PlanTest, PlanFileKindsAndErrors) {
  auto inplane = ParsePlan(R"({"schema":"nacre.plan/1","kind":"in-plane","theta_i_deg":45,
      "theta_o_min_deg":-60,"theta_o_max_deg":60,"step_deg":10})",
                           "p.json");
  ASSERT_TRUE(inplane.ok()) << inplane.status().message();
  EXPECT_GT(inplane->geometries.size(), 10u);
  auto list = ParsePlan(R"({"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,30,180]]})", "p.json");
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->geometries.size(), 1u);
  auto hemi = ParsePlan(R"({"schema":"nacre.plan/1","kind":"hemisphere","theta_i_deg":[15,45],
      "theta_o_step_deg":15,"theta_o_max_deg":75,"phi_o_step_deg":30})",
                        "p.json");
  ASSERT_TRUE(hemi.ok());

  const std::pair<const char*, const char*> bad[] = {
      {"{", "p.json: line 1, column 2: JSON syntax error"},
      {R"({"schema":"x","kind":"list"})", "schema"},
      {R"({"schema":"nacre.plan/1","kind":"spiral"})", "kind: 'spiral'"},
      {R"({"schema":"nacre.plan/1","kind":"in-plane","theta_i_deg":45})", "plan.theta_o_min_deg: missing"},
      {R"({"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,30]]})", "plan.geometries[0]"},
      {R"({"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,95,0]]})", "zenith angles"},
      {R"({"schema":"nacre.plan/1","kind":"in-plane","theta_i_deg":45,"theta_o_min_deg":-60,
           "theta_o_max_deg":60,"step_deg":0})",
       "step_deg"},
      // Found by reading for the fuzzer: a non-string schema and a non-number separation threw from
      // nlohmann, and a tiny step overflowed the geometry count.
      {R"({"schema":7,"kind":"list"})", "schema: expected"},
      {R"({"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,1e999,0]]})",
       "JSON number '1e999' is out of range"},
      {R"({"schema":"nacre.plan/1","kind":"astm-e2194","min_separation_deg":"5"})",
       "plan.min_separation_deg"},
      {R"({"schema":"nacre.plan/1","kind":"in-plane","theta_i_deg":45,"theta_o_min_deg":-60,
           "theta_o_max_deg":60,"step_deg":1e-300})",
       "at most 1000000 (make the steps larger)"},
      {R"({"schema":"nacre.plan/1","kind":"hemisphere","theta_i_deg":[15],"theta_o_step_deg":0.001,
           "theta_o_max_deg":80,"phi_o_step_deg":0.01})",
       "at most 1000000"},
  };
  for (const auto& [text, expected] : bad) {
    auto r = ParsePlan(text, "p.json");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.status().message().find(expected), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace nacre::scan
