// Units of the rig protocol's wire values: the one place where a wire integer's scale and unit is defined
// and converted (docs/protocol.md, "Units", repeats this table). Everything on the wire is an integer:
//
//   quantity               wire type  unit            helper
//   angle                  int32      millidegree     MdegFromDeg / DegFromMdeg
//   angular speed          int32      millidegree/s   MdegFromDeg (same scale per second)
//   angular acceleration   int32      millidegree/s²  MdegFromDeg (same scale per second²)
//   duration               uint32     microsecond     UsFromSeconds / SecondsFromUs
//   timeout, lamp warm-up  uint32     millisecond     (integers, no conversion)
//   timestamp, uptime      uint64     microsecond since controller start
//   temperature            int32      millidegree Celsius  MilliCelsiusFromCelsius / CelsiusFromMilliCelsius
//   wavelength             uint32     picometre       PmFromNm / NmFromPm
//   spectrometer counts    uint32     ADC counts, summed over the averages of a measurement
//
// The conversions round to nearest and saturate at the wire type's range, so no overflow is undefined. NaN
// becomes the type's minimum (INT32_MIN millidegrees, 0 µs), which no request accepts: a NaN a host lets
// through reaches the firmware as a value it refuses with an error frame, not as 0 (a valid angle).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace nacre::proto {

namespace units_internal {
template <typename I>
constexpr I RoundSaturate(double x) {
  constexpr double lo = static_cast<double>(std::numeric_limits<I>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<I>::max());
  if (!(x == x)) return std::numeric_limits<I>::min();  // NaN: outside every accepted range (see above)
  if (x <= lo) return std::numeric_limits<I>::min();
  if (x >= hi) return std::numeric_limits<I>::max();
  return static_cast<I>(x < 0 ? x - 0.5 : x + 0.5);
}
}  // namespace units_internal

inline constexpr int32_t kMdegPerDeg = 1000;
inline constexpr int32_t kMilliCelsiusPerCelsius = 1000;
inline constexpr uint32_t kPmPerNm = 1000;
inline constexpr uint32_t kUsPerSecond = 1000000;

constexpr int32_t MdegFromDeg(double deg) {
  return units_internal::RoundSaturate<int32_t>(deg * kMdegPerDeg);
}
constexpr double DegFromMdeg(int32_t mdeg) { return static_cast<double>(mdeg) / kMdegPerDeg; }
constexpr int32_t MilliCelsiusFromCelsius(double c) {
  return units_internal::RoundSaturate<int32_t>(c * kMilliCelsiusPerCelsius);
}
constexpr double CelsiusFromMilliCelsius(int32_t mc) {
  return static_cast<double>(mc) / kMilliCelsiusPerCelsius;
}
constexpr uint32_t PmFromNm(double nm) { return units_internal::RoundSaturate<uint32_t>(nm * kPmPerNm); }
constexpr double NmFromPm(uint32_t pm) { return static_cast<double>(pm) / kPmPerNm; }
constexpr uint32_t UsFromSeconds(double s) {
  return units_internal::RoundSaturate<uint32_t>(s * kUsPerSecond);
}
constexpr double SecondsFromUs(uint64_t us) { return static_cast<double>(us) / kUsPerSecond; }

}  // namespace nacre::proto
