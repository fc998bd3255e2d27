#include "base/geometry.h"

#include <gtest/gtest.h>

namespace nacre {
namespace {

TEST(GeometryTest, AnglesRoundTrip) {
  for (double theta : {0.0, 10.0, 45.0, 89.0}) {
    for (double phi : {-170.0, -90.0, 0.0, 30.0, 180.0}) {
      const Vector3 w = DirectionFromDeg({theta, phi});
      EXPECT_NEAR(w.norm(), 1.0, 1e-15);
      const AnglesDeg a = AnglesFromDirection(w);
      EXPECT_NEAR(a.theta_deg, theta, 1e-9);
      if (theta > 0) {
        const Vector3 back = DirectionFromDeg(a);
        EXPECT_NEAR((back - w).norm(), 0.0, 1e-12) << "theta " << theta << " phi " << phi;
      }
    }
  }
}

TEST(GeometryTest, MirrorIsPhiPlus180) {
  const Vector3 w = DirectionFromDeg({45, 0});
  const Vector3 m = MirrorAboutZ(w);
  const Vector3 expected = DirectionFromDeg({45, 180});
  EXPECT_NEAR((m - expected).norm(), 0.0, 1e-12);
}

// ASTM E2194: the aspecular angle is the angle between the viewing direction and the mirror direction,
// measured toward the light (positive) in the plane of incidence.
TEST(GeometryTest, AstmE2194AspecularAngles) {
  for (const auto& g : AstmE2194Geometries()) {
    const Vector3 wi = DirectionFromDeg(g.geometry.in);
    const Vector3 wo = DirectionFromDeg(g.geometry.out);
    const Vector3 mirror = MirrorAboutZ(wi);
    const double angle = Degrees(std::acos(std::clamp(wo.dot(mirror), -1.0, 1.0)));
    EXPECT_NEAR(angle, std::abs(g.aspecular_deg), 1e-9) << g.aspecular_deg;
    // Positive aspecular angles lie between the mirror direction and the light.
    const double toward_light = wo.dot(wi) - mirror.dot(wi);
    EXPECT_EQ(toward_light > 0, g.aspecular_deg > 0) << g.aspecular_deg;
  }
}

}  // namespace
}  // namespace nacre
