// The one check behind the "is outside [lo, hi]" messages of files, options and rig requests: a value is
// accepted when it is a finite number in the closed interval [lo, hi]; nan and inf never are.
#pragma once

#include <cmath>
#include <string>

#include "base/csv.h"
#include "base/status.h"

namespace nacre {

// OK, or "<what> = <v> is outside [lo, hi]<unit>" (unit e.g. " degrees"; "is not a finite number" for nan
// and inf).
inline Status CheckInRange(double v, double lo, double hi, const std::string& what,
                           const std::string& unit = "") {
  if (!std::isfinite(v)) return Status::Error(what + " = " + FormatDouble(v) + " is not a finite number");
  if (v < lo || v > hi) {
    return Status::Error(what + " = " + FormatDouble(v) + " is outside [" + FormatDouble(lo) + ", " +
                         FormatDouble(hi) + "]" + unit);
  }
  return Status::Ok();
}

}  // namespace nacre
