// libFuzzer target for the rig protocol's frame decoder and payload codec, and the firmware's dispatch.
// Properties checked on every input (a failure traps):
//   - the decoder never reads or writes out of bounds (ASan) and reports every boundary with a known code;
//   - a frame it accepts re-encodes to a frame that decodes to the same header and payload;
//   - a payload a codec accepts re-encodes to exactly the same bytes (the encoding is canonical);
//   - the firmware survives any byte stream on either link (its answers are decodable frames).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "firmware-host/firmware/firmware.h"
#include "firmware-host/hal.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"

namespace {

using namespace nacre;

#define FUZZ_ASSERT(c)          \
  do {                          \
    if (!(c)) __builtin_trap(); \
  } while (0)

template <typename M>
void CheckCanonical(std::span<const uint8_t> payload) {
  M m;
  if (proto::DecodePayload(payload, &m) != proto::ErrorCode::kOk) return;
  uint8_t out[proto::kMaxPayload];
  const size_t n = proto::EncodePayload(m, std::span<uint8_t>(out, sizeof(out)));
  FUZZ_ASSERT(n == payload.size());
  FUZZ_ASSERT(n == 0 || std::memcmp(out, payload.data(), n) == 0);
}

void CheckAllCodecs(std::span<const uint8_t> p) {
  using namespace nacre::proto;
  CheckCanonical<IdentifyRequest>(p);
  CheckCanonical<PingRequest>(p);
  CheckCanonical<GetWavelengthsRequest>(p);
  CheckCanonical<HomeRequest>(p);
  CheckCanonical<MoveToRequest>(p);
  CheckCanonical<SetShutterRequest>(p);
  CheckCanonical<SetLampRequest>(p);
  CheckCanonical<MeasureRequest>(p);
  CheckCanonical<ClearFaultsRequest>(p);
  CheckCanonical<SetWatchdogRequest>(p);
  CheckCanonical<IdentifyResponse>(p);
  CheckCanonical<PingResponse>(p);
  CheckCanonical<StatusResponse>(p);
  CheckCanonical<ConfigResponse>(p);
  CheckCanonical<WavelengthsResponse>(p);
  CheckCanonical<MotionAccepted>(p);
  CheckCanonical<MeasureAccepted>(p);
  CheckCanonical<ClearFaultsResponse>(p);
  CheckCanonical<ErrorResponse>(p);
  CheckCanonical<MotionDoneEvent>(p);
  CheckCanonical<FaultEvent>(p);
  CheckCanonical<SpectrumChunkEvent>(p);
  CheckCanonical<MeasurementDoneEvent>(p);
}

// A heap-free HAL: ideal motors, everything healthy; checks that every byte the firmware sends decodes.
class FuzzHal : public fw::Hal {
 public:
  void SetAxisSetpoint(fw::Axis a, int32_t raw) override { pos_[static_cast<size_t>(a)] = raw; }
  int32_t ReadAxisEncoder(fw::Axis a) override { return pos_[static_cast<size_t>(a)]; }
  bool HomeSwitch(fw::Axis a) override {
    return pos_[static_cast<size_t>(a)] * (a == fw::Axis::kSourceZenith ? 1 : -1) >= 0;
  }
  bool LimitSwitch(fw::Axis) override { return false; }
  bool AxisStalled(fw::Axis) override { return false; }
  void SetLampPower(bool) override {}
  void SetShutter(bool) override {}
  bool LampOk() override { return true; }
  uint16_t PixelCount() override { return 401; }
  uint32_t PixelWavelengthPm(uint16_t p) override { return 380000u + 1000u * p; }
  uint32_t SaturationCounts() override { return 65535; }
  void StartIntegration(uint32_t) override {}
  bool IntegrationReady() override { return true; }
  void ReadPixels(std::span<uint32_t> c) override {
    for (size_t i = 0; i < 401; ++i) c[i] = static_cast<uint32_t>(i);
  }
  int32_t ReadTemperatureMc(fw::TemperatureSensor) override { return 25000; }
  std::array<char, proto::kSerialSize> SerialNumber() override { return {'F', 'U', 'Z', 'Z'}; }
  void Transmit(fw::Link, std::span<const uint8_t> bytes) override {
    proto::FrameDecoder::Result r;
    for (uint8_t b : bytes) {
      if (decoder_.Push(b, &r)) FUZZ_ASSERT(r.error == proto::ErrorCode::kOk);
    }
  }

 private:
  std::array<int32_t, 4> pos_{};
  proto::FrameDecoder decoder_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> in(data, size);
  proto::FrameDecoder decoder;
  proto::FrameDecoder::Result result;
  static uint8_t wire[proto::kMaxEncodedFrame];
  for (uint8_t b : in) {
    if (!decoder.Push(b, &result)) continue;
    FUZZ_ASSERT(proto::IsKnownErrorCode(static_cast<uint16_t>(result.error)));
    if (result.error != proto::ErrorCode::kOk) continue;
    FUZZ_ASSERT(result.frame.payload.size() <= proto::kMaxPayload);
    CheckAllCodecs(result.frame.payload);
    const proto::FrameHeader header = result.frame.header;
    uint8_t payload[proto::kMaxPayload];
    const size_t np = result.frame.payload.size();
    std::memcpy(payload, result.frame.payload.data(), np);
    const size_t n = proto::EncodeFrame(header, std::span<const uint8_t>(payload, np), wire);
    FUZZ_ASSERT(n > 0);
    proto::FrameDecoder again;
    proto::FrameDecoder::Result r2;
    bool got = false;
    for (size_t i = 0; i < n; ++i) got = again.Push(wire[i], &r2) || got;
    FUZZ_ASSERT(got && r2.error == proto::ErrorCode::kOk);
    FUZZ_ASSERT(r2.frame.header.type == header.type && r2.frame.header.seq == header.seq &&
                r2.frame.header.flags == header.flags && r2.frame.payload.size() == np);
    FUZZ_ASSERT(np == 0 || std::memcmp(r2.frame.payload.data(), payload, np) == 0);
  }

  // The firmware: split the input over both links and step time between chunks.
  static FuzzHal hal;
  fw::Firmware firmware(hal);
  firmware.Start(0);
  uint64_t now = 0;
  size_t at = 0;
  while (at < size) {
    const size_t chunk = std::min<size_t>(size - at, 1 + (data[at] % 64));
    firmware.OnBytesReceived(data[at] & 0x80 ? fw::Link::kUart : fw::Link::kUsb, in.subspan(at, chunk));
    at += chunk;
    now += 1000 * (1 + (chunk % 7));
    firmware.Step(now);
  }
  return 0;
}
