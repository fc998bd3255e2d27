#include "firmware-host/firmware/config.h"

#include "firmware-host/protocol/units.h"

namespace nacre::fw {

RigConfig DefaultRigConfig() {
  using proto::Axis;
  using proto::MdegFromDeg;
  RigConfig c;
  // Zenith arms: 0..85° (a detector at grazing 85° still clears the sample edge); 30°/s, 60°/s².
  // The source zenith homes toward the horizon (switch at 87°), the detector zenith toward the pole
  // (switch at -1°, i.e. 1° past the pole), so homing from the park pose never brings the arms together.
  // Azimuth rings: -180..180° (cable wrap), 45°/s, 90°/s², switches at -182°.
  auto axis = [](double min_deg, double max_deg, double speed, double accel, double home_deg, int8_t dir) {
    proto::AxisConfig a;
    a.min_mdeg = MdegFromDeg(min_deg);
    a.max_mdeg = MdegFromDeg(max_deg);
    a.max_speed_mdeg_s = MdegFromDeg(speed);
    a.accel_mdeg_s2 = MdegFromDeg(accel);
    a.home_switch_mdeg = MdegFromDeg(home_deg);
    a.home_direction = dir;
    return a;
  };
  c.axes[static_cast<size_t>(Axis::kSourceZenith)] = axis(0, 85, 30, 60, 87, +1);
  c.axes[static_cast<size_t>(Axis::kSourceAzimuth)] = axis(-180, 180, 45, 90, -182, -1);
  c.axes[static_cast<size_t>(Axis::kDetectorZenith)] = axis(0, 85, 30, 60, -1, -1);
  c.axes[static_cast<size_t>(Axis::kDetectorAzimuth)] = axis(-180, 180, 45, 90, -182, -1);
  c.min_separation_mdeg = MdegFromDeg(5);
  c.park = proto::Pose::FromDeg(80, 0, 0, 0);
  return c;
}

}  // namespace nacre::fw
