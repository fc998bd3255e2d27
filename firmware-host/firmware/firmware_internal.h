// Private to the firmware's .cpp files (firmware.cpp, motion_control.cpp, measurement.cpp, safety.cpp), which
// define the Firmware's members between them: the helpers they share and the member templates every handler
// uses to answer and to send events.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/firmware/firmware.h"

namespace nacre::fw {
namespace internal {

constexpr size_t Idx(Axis a) { return static_cast<size_t>(a); }
// The order Home takes the axes in (docs/firmware.md: safe from the park pose).
inline constexpr Axis kHomingOrder[kAxisCount] = {Axis::kDetectorZenith, Axis::kSourceZenith,
                                                  Axis::kSourceAzimuth, Axis::kDetectorAzimuth};

inline int32_t Abs32(int32_t v) { return v < 0 ? -v : v; }
inline uint32_t SaturatingU32(uint64_t v) { return v > 0xFFFFFFFFu ? 0xFFFFFFFFu : static_cast<uint32_t>(v); }

}  // namespace internal

// The response to `frame`, encoded into tx_.
template <typename M>
size_t Firmware::Respond(const proto::FrameView& frame, const M& m) {
  return proto::EncodeResponse(static_cast<proto::MessageType>(frame.header.type), frame.header.seq, m, tx_);
}

// An event on the link the host last used, numbered by event_seq_.
template <typename M>
void Firmware::SendEvent(const M& m) {
  std::array<uint8_t, proto::kMaxEncodedFrame> out;
  const size_t n = proto::EncodeEvent(m, event_seq_++, out);
  if (n > 0) hal_.Transmit(event_link_, std::span<const uint8_t>(out.data(), n));
}

}  // namespace nacre::fw
