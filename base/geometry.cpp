#include "base/geometry.h"

#include <algorithm>

namespace nacre {

AnglesDeg AnglesFromDirection(const Vector3& w) {
  const double z = std::clamp(w.z(), -1.0, 1.0);
  AnglesDeg a;
  a.theta_deg = Degrees(std::acos(z));
  a.phi_deg = (w.x() == 0 && w.y() == 0) ? 0.0 : Degrees(std::atan2(w.y(), w.x()));
  return a;
}

const std::array<AspecularGeometry, 6>& AstmE2194Geometries() {
  // Light at (45°, 0°); its mirror direction is (45°, 180°). An aspecular angle a measured from the mirror
  // direction toward the light lies in the plane of incidence at theta_o = 45° - a on the phi = 180° side,
  // and at |45° - a| on the phi = 0° side once it crosses the normal.
  static const std::array<AspecularGeometry, 6> kGeometries = {{
      {-15, {{45, 0}, {60, 180}}},
      {15, {{45, 0}, {30, 180}}},
      {25, {{45, 0}, {20, 180}}},
      {45, {{45, 0}, {0, 0}}},
      {75, {{45, 0}, {30, 0}}},
      {110, {{45, 0}, {65, 0}}},
  }};
  return kGeometries;
}

}  // namespace nacre
