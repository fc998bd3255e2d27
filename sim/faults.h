// Fault injection for the simulated rig: what can go wrong on the link (corrupted bytes, dropped and
// duplicated frames, latency, a disconnect) and in the hardware (a motor stall at an angle, lamp failure,
// over-temperature), parsed from one `--faults SPEC` string and applied by the simulator.
//
// SPEC is a comma-separated list of key=value tokens (docs/rig.md, "Fault injection"):
//   corrupt=P            each byte, in either direction, has one random bit flipped with probability P
//   drop=P               each frame, in either direction, is dropped with probability P
//   dup=P                each frame, in either direction, is sent twice with probability P
//   latency_ms=MS        every frame is delivered MS milliseconds (simulated) after it was sent
//   disconnect_at_s=T    the device drops the connection at simulated time T (once); the host may reconnect
//   disconnect_every_s=T the device drops the connection at T, 2T, 3T, ... (simulated; a soak's reconnects)
//   stall=AXIS:DEG       the axis stalls when its arm reaches DEG degrees; may repeat. AXIS: 0-3, theta_i,
//                        phi_i, theta_o, phi_o, or the protocol's names (source_zenith, ...,
//                        detector_azimuth)
//   lamp_fail_at_s=T     the lamp's filament fails at simulated time T
//   overtemp_at_s=T      the housing fan fails at T, so the housing overheats soon after
// An empty SPEC or "none" means no faults.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "sim/devices.h"

namespace nacre::sim {

struct StallFault {
  int axis = 0;
  double deg = 0;
};

struct FaultSpec {
  double corrupt = 0;
  double drop = 0;
  double dup = 0;
  double latency_ms = 0;
  double disconnect_at_s = kNever;
  double disconnect_every_s = kNever;
  std::vector<StallFault> stalls;
  double lamp_fail_at_s = kNever;
  double overtemp_at_s = kNever;

  bool AffectsLink() const { return corrupt > 0 || drop > 0 || dup > 0 || latency_ms > 0; }
  // The canonical SPEC string (round-trips through ParseFaultSpec).
  std::string ToString() const;
};

// Axis names accepted by stall= besides indices and the protocol's names: the four axes in wire order
// (proto::Axis: source zenith, source azimuth, detector zenith, detector azimuth).
const std::vector<std::string>& AxisNames();

// Parses SPEC. Errors name the offending token and what was expected, e.g.
// "--faults: token 'drop=2': drop must be a probability in [0, 1]".
StatusOr<FaultSpec> ParseFaultSpec(const std::string& spec);

}  // namespace nacre::sim
