// Tests of the rig protocol (firmware-host/protocol): CRC, COBS, golden frames, the round trip of every
// message, and the decoder's rejection and resynchronisation rules.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "firmware-host/protocol/crc32.h"
#include "firmware-host/protocol/errors.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"
#include "firmware-host/protocol/units.h"
#include "firmware-host/protocol/wire.h"

namespace nacre::proto {
namespace {

std::vector<uint8_t> Bytes(std::initializer_list<int> v) {
  std::vector<uint8_t> out;
  for (int b : v) out.push_back(static_cast<uint8_t>(b));
  return out;
}

std::vector<FrameDecoder::Result> DecodeStream(const std::vector<uint8_t>& wire, FrameDecoder& d,
                                               std::vector<std::vector<uint8_t>>* payloads = nullptr) {
  std::vector<FrameDecoder::Result> out;
  DecodeAll(d, wire, [&](const FrameDecoder::Result& r) {
    out.push_back(r);
    if (payloads) payloads->emplace_back(r.frame.payload.begin(), r.frame.payload.end());
  });
  return out;
}

std::vector<uint8_t> Wire(uint8_t type, uint8_t flags, uint16_t seq, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out(kMaxEncodedFrame);
  const size_t n = EncodeFrame(FrameHeader{type, flags, seq}, payload, out);
  out.resize(n);
  return out;
}

TEST(Crc32, CheckValue) {
  // CRC-32/ISO-HDLC check value from the CRC RevEng catalogue ("check=0xcbf43926").
  const char* s = "123456789";
  EXPECT_EQ(Crc32(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s), 9)), 0xCBF43926u);
  EXPECT_EQ(Crc32({}), 0u);
}

TEST(Crc32, IncrementalEqualsOneShot) {
  std::vector<uint8_t> data(1000);
  std::mt19937 rng(7);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  uint32_t state = kCrc32Init;
  state = Crc32Update(state, std::span<const uint8_t>(data).first(333));
  state = Crc32Update(state, std::span<const uint8_t>(data).subspan(333));
  EXPECT_EQ(Crc32Final(state), Crc32(data));
}

TEST(Cobs, ReferenceVectors) {
  // Examples from Cheshire & Baker, "Consistent Overhead Byte Stuffing" (IEEE/ACM ToN 1999), as listed on
  // Wikipedia's COBS article (encoded without the trailing delimiter).
  struct Case {
    std::vector<uint8_t> raw, enc;
  };
  const Case cases[] = {
      {Bytes({0x00}), Bytes({0x01, 0x01})},
      {Bytes({0x00, 0x00}), Bytes({0x01, 0x01, 0x01})},
      {Bytes({0x00, 0x11, 0x00}), Bytes({0x01, 0x02, 0x11, 0x01})},
      {Bytes({0x11, 0x22, 0x00, 0x33}), Bytes({0x03, 0x11, 0x22, 0x02, 0x33})},
      {Bytes({0x11, 0x22, 0x33, 0x44}), Bytes({0x05, 0x11, 0x22, 0x33, 0x44})},
      {Bytes({0x11, 0x00, 0x00, 0x00}), Bytes({0x02, 0x11, 0x01, 0x01, 0x01})},
  };
  for (const Case& c : cases) {
    std::vector<uint8_t> enc(CobsMaxEncodedSize(c.raw.size()));
    enc.resize(CobsEncode(c.raw, enc));
    EXPECT_EQ(enc, c.enc);
    std::vector<uint8_t> dec(c.raw.size() + 4);
    ErrorCode e;
    dec.resize(CobsDecode(c.enc, dec, &e));
    EXPECT_EQ(e, ErrorCode::kOk);
    EXPECT_EQ(dec, c.raw);
  }
  // 254 non-zero bytes make one full block (code 0xFF) with no zero after it; 255 bytes spill into a second.
  std::vector<uint8_t> raw(255);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<uint8_t>(1 + i % 255);
  std::vector<uint8_t> enc(CobsMaxEncodedSize(raw.size()));
  enc.resize(CobsEncode(raw, enc));
  ASSERT_EQ(enc.size(), 257u);
  EXPECT_EQ(enc[0], 0xFF);
  EXPECT_EQ(enc[255], 0x02);
  EXPECT_EQ(enc[256], raw[254]);
}

TEST(Cobs, RandomRoundTripHasNoZeros) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<uint8_t> raw(rng() % 1100);
    for (auto& b : raw) b = (rng() % 4 == 0) ? 0 : static_cast<uint8_t>(rng());
    std::vector<uint8_t> enc(CobsMaxEncodedSize(raw.size()));
    enc.resize(CobsEncode(raw, enc));
    ASSERT_FALSE(enc.empty());
    for (uint8_t b : enc) ASSERT_NE(b, 0);
    std::vector<uint8_t> dec(raw.size());
    ErrorCode e;
    dec.resize(CobsDecode(enc, dec, &e));
    ASSERT_EQ(e, ErrorCode::kOk);
    ASSERT_EQ(dec, raw);
  }
}

TEST(GoldenFrames, PingRequest) {
  // Ping, seq 1, nonce 0x11223344. Raw frame (frame.h layout):
  //   type 02 | flags 00 | seq 01 00 | length 04 00 | payload 44 33 22 11 | crc b2 08 1d 4f
  // CRC-32/ISO-HDLC of the first 10 bytes = 0x4F1D08B2, computed independently with Python's
  // zlib.crc32(bytes.fromhex("02000100040044332211")) and stored little-endian.
  // COBS: zeros at raw offsets 1, 3, 5 split it into blocks [02] [01] [04] [44 33 22 11 b2 08 1d 4f], coded
  // 02 02 | 02 01 | 02 04 | 09 44 .. 4f, then the 00 delimiter.
  const auto expected =
      Bytes({0x02, 0x02, 0x02, 0x01, 0x02, 0x04, 0x09, 0x44, 0x33, 0x22, 0x11, 0xb2, 0x08, 0x1d, 0x4f, 0x00});
  std::vector<uint8_t> out(kMaxEncodedFrame);
  out.resize(EncodeRequest(PingRequest{0x11223344}, 1, out));
  EXPECT_EQ(out, expected);
  FrameDecoder d;
  std::vector<std::vector<uint8_t>> payloads;
  auto results = DecodeStream(expected, d, &payloads);
  ASSERT_EQ(results.size(), 1u);
  ASSERT_EQ(results[0].error, ErrorCode::kOk);
  EXPECT_EQ(results[0].frame.header.type, 0x02);
  EXPECT_EQ(results[0].frame.header.seq, 1);
  PingRequest p;
  ASSERT_EQ(DecodePayload(payloads[0], &p), ErrorCode::kOk);
  EXPECT_EQ(p.nonce, 0x11223344u);
}

TEST(GoldenFrames, GetStatusEmptyPayload) {
  // GetStatus, seq 0x0102: raw 03 00 02 01 00 00 + crc b1 71 9d 9c (zlib.crc32 of 030002010000 = 0x9C9D71B1).
  // COBS blocks [03] [02 01] [] [b1 71 9d 9c]: 02 03 | 03 02 01 | 01 | 05 b1 71 9d 9c, then 00.
  const auto expected = Bytes({0x02, 0x03, 0x03, 0x02, 0x01, 0x01, 0x05, 0xb1, 0x71, 0x9d, 0x9c, 0x00});
  std::vector<uint8_t> out(kMaxEncodedFrame);
  out.resize(EncodeRequest(GetStatusRequest{}, 0x0102, out));
  EXPECT_EQ(out, expected);
}

TEST(GoldenFrames, MoveTo) {
  // MoveTo (45°, 0°, -30°, 180°), seq 7: payload = int32 LE 45000 (c8 af 00 00), 0, -30000 (d0 8a ff ff),
  // 180000 (20 bf 02 00); raw 11 00 07 00 10 00 <payload> + crc 62 37 96 12 (zlib.crc32 = 0x12963762).
  // COBS: [11] [07] [10] [c8 af] [] [] [] [] [] [d0 8a ff ff 20 bf 02] [62 37 96 12].
  // (-30° is outside the soft limits: the codec does not judge values, the firmware does.)
  const auto expected =
      Bytes({0x02, 0x11, 0x02, 0x07, 0x02, 0x10, 0x03, 0xc8, 0xaf, 0x01, 0x01, 0x01, 0x01, 0x01,
             0x08, 0xd0, 0x8a, 0xff, 0xff, 0x20, 0xbf, 0x02, 0x05, 0x62, 0x37, 0x96, 0x12, 0x00});
  MoveToRequest m;
  m.target = Pose::FromDeg(45, 0, -30, 180);
  std::vector<uint8_t> out(kMaxEncodedFrame);
  out.resize(EncodeRequest(m, 7, out));
  EXPECT_EQ(out, expected);
}

TEST(GoldenFrames, ErrorResponse) {
  // The device refusing a MoveTo (type 0x11) of seq 9 with forbidden_zone (0x0304), detail 123456 ppm:
  // payload 04 03 | 11 | 00 | 40 e2 01 00; raw 7f 01 09 00 08 00 <payload> + crc 7f 75 e9 6b
  // (zlib.crc32 of 7f010900080004031100 40e20100 = 0x6BE9757F).
  // COBS: [7f 01 09] [08] [04 03 11] [40 e2 01] [7f 75 e9 6b].
  const auto expected = Bytes({0x04, 0x7f, 0x01, 0x09, 0x02, 0x08, 0x04, 0x04, 0x03, 0x11,
                               0x04, 0x40, 0xe2, 0x01, 0x05, 0x7f, 0x75, 0xe9, 0x6b, 0x00});
  std::vector<uint8_t> out(kMaxEncodedFrame);
  out.resize(
      EncodeResponse(MessageType::kMoveTo, 9, ErrorResponse{ErrorCode::kForbiddenZone, 0x11, 123456}, out));
  EXPECT_EQ(out, expected);
}

// ---- Round trips ------------------------------------------------------------------------------------

template <typename M>
void ExpectRoundTrip(const M& m, uint8_t type, uint8_t flags) {
  std::vector<uint8_t> wire(kMaxEncodedFrame);
  const size_t n = EncodeMessageFrame(type, flags, 0xBEEF, m, wire);
  ASSERT_GT(n, 0u);
  wire.resize(n);
  FrameDecoder d;
  std::vector<std::vector<uint8_t>> payloads;
  auto results = DecodeStream(wire, d, &payloads);
  ASSERT_EQ(results.size(), 1u);
  ASSERT_EQ(results[0].error, ErrorCode::kOk) << ToString(results[0].error);
  EXPECT_EQ(results[0].frame.header.type, type);
  EXPECT_EQ(results[0].frame.header.flags, flags);
  EXPECT_EQ(results[0].frame.header.seq, 0xBEEF);
  M back;
  ASSERT_EQ(DecodePayload(payloads[0], &back), ErrorCode::kOk);
  EXPECT_TRUE(back == m) << "type " << int(type);
  // Any other payload size is rejected.
  std::vector<uint8_t> longer = payloads[0];
  longer.push_back(0);
  EXPECT_EQ(DecodePayload(longer, &back), ErrorCode::kPayloadLength);
  if (!payloads[0].empty()) {
    std::vector<uint8_t> shorter(payloads[0].begin(), payloads[0].end() - 1);
    EXPECT_NE(DecodePayload(shorter, &back), ErrorCode::kOk);
  }
}

template <typename M>
void ExpectRequestRoundTrip(const M& m) {
  ExpectRoundTrip(m, static_cast<uint8_t>(M::kType), 0);
}
template <typename M>
void ExpectEventRoundTrip(const M& m) {
  ExpectRoundTrip(m, static_cast<uint8_t>(M::kType), kFlagEvent);
}
template <typename M>
void ExpectResponseRoundTrip(MessageType t, const M& m) {
  ExpectRoundTrip(m, static_cast<uint8_t>(t), kFlagResponse);
}

TEST(RoundTrip, EveryRequest) {
  ExpectRequestRoundTrip(IdentifyRequest{});
  ExpectRequestRoundTrip(PingRequest{0xDEADBEEF});
  ExpectRequestRoundTrip(GetStatusRequest{});
  ExpectRequestRoundTrip(GetConfigRequest{});
  ExpectRequestRoundTrip(GetWavelengthsRequest{253, 148});
  ExpectRequestRoundTrip(HomeRequest{kAllAxesMask});
  MoveToRequest mv;
  mv.target = Pose::FromDeg(45, -12.345, 60, 179.999);
  ExpectRequestRoundTrip(mv);
  ExpectRequestRoundTrip(StopRequest{});
  ExpectRequestRoundTrip(AbortRequest{});
  ExpectRequestRoundTrip(SetShutterRequest{true});
  ExpectRequestRoundTrip(SetShutterRequest{false});
  ExpectRequestRoundTrip(SetLampRequest{true});
  ExpectRequestRoundTrip(MeasureRequest{250000, 16, true});
  ExpectRequestRoundTrip(MeasureRequest{100, 1, false});
  ExpectRequestRoundTrip(ClearFaultsRequest{fault::kWatchdog | fault::StallAxis(2)});
  ExpectRequestRoundTrip(SetWatchdogRequest{2500});
  ExpectRequestRoundTrip(SelectSlotRequest{SampleSlot::kWhiteTile});
  ExpectRequestRoundTrip(ReadSpectrumRequest{7, 250, 32});
}

TEST(RoundTrip, EveryResponse) {
  IdentifyResponse id;
  id.fw_major = 1;
  id.fw_minor = 2;
  id.fw_patch = 3;
  id.hw_revision = 4;
  id.serial = {'N', 'C', 'R', '-', '0', '0', '4', '2'};
  id.model = {'N', 'A', 'C', 'R', 'E'};
  id.capabilities = kCapUsb | kCapUart | kCapCollisionGuard;
  id.pixel_count = 401;
  ExpectResponseRoundTrip(MessageType::kIdentify, id);
  ExpectResponseRoundTrip(MessageType::kPing, PingResponse{7, 0x0123456789ABCDEFull});

  StatusResponse st;
  st.uptime_us = 123456789012ull;
  st.position = Pose::FromDeg(45, 0, 15, 180);
  st.target = Pose::FromDeg(60, -90, 30, 90);
  st.moving_mask = 0x05;
  st.homed_mask = 0x0F;
  st.motion_state = MotionState::kParking;
  st.measurement_state = MeasurementState::kIntegrating;
  st.faults = fault::kWatchdog | fault::kLampFailure;
  st.lamp_state = LampState::kWarmingUp;
  st.shutter_open = true;
  st.lamp_on_ms = 4242;
  st.temperature_mc = {25000, -5000, 71000, 33333};
  st.watchdog_timeout_ms = 5000;
  st.rx_frames = 10;
  st.rx_errors = 2;
  st.duplicates = 1;
  ExpectResponseRoundTrip(MessageType::kGetStatus, st);

  ConfigResponse cfg;
  for (int k = 0; k < kAxisCount; ++k) {
    cfg.axes[static_cast<size_t>(k)] =
        AxisConfig{-1000 * k, 85000, 30000, 60000, -1000, static_cast<int8_t>(k % 2 ? 1 : -1)};
  }
  cfg.min_separation_mdeg = 5000;
  cfg.park = Pose::FromDeg(80, 0, 0, 0);
  cfg.pixel_count = 401;
  cfg.max_averages = 1000;
  cfg.saturation_counts = 65535;
  cfg.min_integration_us = 100;
  cfg.max_integration_us = 10000000;
  cfg.watchdog_timeout_ms = 5000;
  cfg.lamp_warmup_ms = 60000;
  cfg.over_temperature_mc = 70000;
  cfg.wavelength_first_pm = 380000;
  cfg.wavelength_last_pm = 780000;
  ExpectResponseRoundTrip(MessageType::kGetConfig, cfg);

  WavelengthsResponse wl;
  wl.first_pixel = 0;
  wl.count = kMaxWavelengthsPerFrame;
  for (size_t i = 0; i < wl.count; ++i) wl.wavelength_pm[i] = 380000 + 1000 * static_cast<uint32_t>(i);
  ExpectResponseRoundTrip(MessageType::kGetWavelengths, wl);
  wl.count = 1;
  ExpectResponseRoundTrip(MessageType::kGetWavelengths, wl);

  ExpectResponseRoundTrip(MessageType::kMoveTo, MotionAccepted{9, 1500000});
  ExpectResponseRoundTrip(MessageType::kMeasure, MeasureAccepted{3, 160000});
  ExpectResponseRoundTrip(MessageType::kStop, AckResponse{});
  ExpectResponseRoundTrip(MessageType::kClearFaults, ClearFaultsResponse{fault::LimitAxis(1)});
  ExpectRoundTrip(ErrorResponse{ErrorCode::kForbiddenZone, 0x11, 420000},
                  static_cast<uint8_t>(MessageType::kError), kFlagResponse);
}

TEST(RoundTrip, EveryEvent) {
  ExpectEventRoundTrip(MotionDoneEvent{12, MotionKind::kHome, ErrorCode::kStall, Pose::FromDeg(1, 2, 3, 4)});
  ExpectEventRoundTrip(FaultEvent{fault::StallAxis(3), fault::StallAxis(3) | fault::kWatchdog,
                                  ErrorCode::kStall, 3, 987654321ull});
  SpectrumChunkEvent chunk;
  chunk.measurement_id = 5;
  chunk.total_pixels = 401;
  chunk.first_pixel = 253;
  chunk.count = 148;
  for (size_t i = 0; i < chunk.count; ++i) chunk.counts[i] = 0xFFFF0000u + static_cast<uint32_t>(i);
  ExpectEventRoundTrip(chunk);
  chunk.first_pixel = 0;
  chunk.count = kMaxPixelsPerChunk;  // a full 1024-byte payload
  ExpectEventRoundTrip(chunk);
  MeasurementDoneEvent md;
  md.measurement_id = 5;
  md.result = ErrorCode::kOk;
  md.dark = true;
  md.integration_us = 20000;
  md.averages = 8;
  md.saturated_pixels = 3;
  md.start_us = 1000;
  md.end_us = 181000;
  md.peak_counts = 65535;
  md.spectrometer_temp_mc = 30125;
  ExpectEventRoundTrip(md);
}

TEST(RoundTrip, MaximumPayloadFitsMaximumFrame) {
  std::vector<uint8_t> payload(kMaxPayload, 0xAB);
  std::vector<uint8_t> out(kMaxEncodedFrame);
  EXPECT_EQ(EncodeFrame(FrameHeader{0x42, kFlagEvent, 1}, payload, out),
            kMaxRawFrame + kMaxRawFrame / 254 + 2);
  payload.push_back(0);
  EXPECT_EQ(EncodeFrame(FrameHeader{0x42, kFlagEvent, 1}, payload, out), 0u);  // too long: refused
}

// ---- Payload validation -------------------------------------------------------------------------------

TEST(Payload, RejectsBadValuesWithTheFieldOffset) {
  uint32_t offset = 99;
  SetShutterRequest sh;
  EXPECT_EQ(DecodePayload(Bytes({2}), &sh, &offset), ErrorCode::kPayloadValue);
  EXPECT_EQ(offset, 0u);
  MeasureRequest me;
  EXPECT_EQ(DecodePayload(Bytes({1, 0, 0, 0, 1, 0, 0x02, 0}), &me, &offset), ErrorCode::kPayloadValue);
  EXPECT_EQ(offset, 6u);  // flags byte: only bit 0 defined
  EXPECT_EQ(DecodePayload(Bytes({1, 0, 0, 0, 1, 0, 0x01, 7}), &me, &offset), ErrorCode::kPayloadValue);
  EXPECT_EQ(offset, 7u);
  HomeRequest h;
  EXPECT_EQ(DecodePayload(Bytes({0x10}), &h, &offset), ErrorCode::kPayloadValue);
  GetWavelengthsRequest gw;
  EXPECT_EQ(DecodePayload(Bytes({0, 0, 0, 0}), &gw, &offset), ErrorCode::kPayloadValue);  // count 0
  EXPECT_EQ(DecodePayload(Bytes({0, 0, 0, 1}), &gw, &offset), ErrorCode::kPayloadValue);  // count 256
  ErrorResponse er;
  EXPECT_EQ(DecodePayload(Bytes({0x34, 0x12, 0, 0, 0, 0, 0, 0}), &er, &offset), ErrorCode::kPayloadValue);
  SpectrumChunkEvent ch;
  // count 2 but first 400 of 401 pixels: beyond the spectrum.
  EXPECT_EQ(
      DecodePayload(Bytes({1, 0, 0, 0, 0x91, 1, 0x90, 1, 2, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0}), &ch, &offset),
      ErrorCode::kPayloadValue);
  // count 1 but two pixels of data.
  EXPECT_EQ(
      DecodePayload(Bytes({1, 0, 0, 0, 0x91, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0}), &ch, &offset),
      ErrorCode::kPayloadLength);
  EXPECT_EQ(offset, 16u);
}

// Decodes `valid`'s encoding after setting the bytes in `patches` (offset, value) and resizing it to `size`
// (when given); returns the error code and the reported offset.
struct Decoded {
  ErrorCode code;
  uint32_t offset;
  bool operator==(const Decoded&) const = default;
};
template <typename M>
Decoded DecodePatched(const M& valid, std::initializer_list<std::pair<size_t, int>> patches, int size = -1) {
  std::vector<uint8_t> p(kMaxPayload);
  p.resize(EncodePayload(valid, p));
  for (const auto& [at, v] : patches) p.at(at) = static_cast<uint8_t>(v);
  if (size >= 0) p.resize(static_cast<size_t>(size), 0);
  M m;
  uint32_t offset = 0xDEADBEEF;
  const ErrorCode code = DecodePayload(p, &m, &offset);
  return {code, offset};
}
constexpr ErrorCode kValue = ErrorCode::kPayloadValue;
constexpr ErrorCode kLength = ErrorCode::kPayloadLength;

// Every value check of every layout with the offset it reports (docs/protocol.md), and the order of the
// errors: a fixed payload's size is judged before its values; a variable payload's header before its count's
// implied size. messages.cpp derives these offsets from its field lists; this pins them.
TEST(Payload, EveryValueCheckReportsItsFieldOffset) {
  EXPECT_EQ(DecodePatched(IdentifyRequest{}, {}, 1), (Decoded{kLength, 0}));
  EXPECT_EQ(DecodePatched(GetWavelengthsRequest{0, 1}, {{2, 0}}), (Decoded{kValue, 2}));
  EXPECT_EQ(DecodePatched(GetWavelengthsRequest{0, 1}, {{2, 0}, {3, 1}}), (Decoded{kValue, 2}));
  EXPECT_EQ(DecodePatched(HomeRequest{}, {{0, 0x10}}), (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(SetShutterRequest{}, {{0, 2}}), (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(SetLampRequest{}, {{0, 2}}), (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(MeasureRequest{}, {{6, 2}}), (Decoded{kValue, 6}));
  EXPECT_EQ(DecodePatched(MeasureRequest{}, {{7, 1}}), (Decoded{kValue, 7}));
  EXPECT_EQ(DecodePatched(MeasureRequest{}, {{6, 2}, {7, 1}}), (Decoded{kValue, 6}));  // the first one
  EXPECT_EQ(DecodePatched(MeasureRequest{}, {{6, 2}}, 7), (Decoded{kLength, 8}));      // size first
  EXPECT_EQ(DecodePatched(SelectSlotRequest{}, {{0, 2}}), (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(ReadSpectrumRequest{1, 0, 1}, {{6, 0}}), (Decoded{kValue, 6}));
  EXPECT_EQ(DecodePatched(ReadSpectrumRequest{1, 0, 1}, {{6, 254}}), (Decoded{kValue, 6}));

  for (const auto& [at, v] : {std::pair{40, 0x10}, {41, 0x10}, {42, 5}, {43, 2}, {48, 4}, {49, 2}, {50, 1}}) {
    EXPECT_EQ(DecodePatched(StatusResponse{}, {{static_cast<size_t>(at), v}}),
              (Decoded{kValue, uint32_t(at)}));
  }
  EXPECT_EQ(DecodePatched(StatusResponse{}, {{51, 1}}), (Decoded{kValue, 50}));  // u16 reserved
  EXPECT_EQ(DecodePatched(StatusResponse{}, {{40, 0x10}}, 87), (Decoded{kLength, 88}));
  // An axis record's direction and its three padding bytes are all reported at the direction.
  EXPECT_EQ(DecodePatched(ConfigResponse{}, {{2 * 24 + 20, 0}}), (Decoded{kValue, 68}));
  EXPECT_EQ(DecodePatched(ConfigResponse{}, {{1 * 24 + 22, 1}}), (Decoded{kValue, 44}));
  EXPECT_EQ(DecodePatched(ConfigResponse{}, {{3 * 24 + 21, 1}, {1 * 24 + 23, 1}}), (Decoded{kValue, 44}));

  WavelengthsResponse wl;
  wl.count = 2;
  EXPECT_EQ(DecodePatched(wl, {{2, 0}, {3, 1}}), (Decoded{kValue, 2}));  // count 256, before the size
  EXPECT_EQ(DecodePatched(wl, {}, 3), (Decoded{kLength, 4}));
  EXPECT_EQ(DecodePatched(wl, {}, 13), (Decoded{kLength, 12}));
  EXPECT_EQ(DecodePatched(ErrorResponse{ErrorCode::kBusy, 0x10, 1}, {{0, 0}, {1, 0}}), (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(ErrorResponse{ErrorCode::kBusy, 0x10, 1}, {{0, 0x34}, {1, 0x12}}),
            (Decoded{kValue, 0}));
  EXPECT_EQ(DecodePatched(ErrorResponse{ErrorCode::kBusy, 0x10, 1}, {{3, 1}}), (Decoded{kValue, 3}));

  EXPECT_EQ(DecodePatched(MotionDoneEvent{}, {{4, 3}}), (Decoded{kValue, 4}));
  EXPECT_EQ(DecodePatched(MotionDoneEvent{}, {{5, 1}}), (Decoded{kValue, 5}));
  EXPECT_EQ(DecodePatched(MotionDoneEvent{}, {{6, 0x34}, {7, 0x12}}), (Decoded{kValue, 6}));
  EXPECT_EQ(DecodePatched(FaultEvent{}, {{8, 0x34}, {9, 0x12}}), (Decoded{kValue, 8}));
  EXPECT_EQ(DecodePatched(FaultEvent{}, {{10, 4}}), (Decoded{kValue, 10}));
  EXPECT_EQ(DecodePatched(FaultEvent{}, {{11, 1}}), (Decoded{kValue, 11}));
  SpectrumChunkEvent ch;
  ch.total_pixels = 401;
  ch.count = 2;
  EXPECT_EQ(DecodePatched(ch, {{8, 254}}), (Decoded{kValue, 8}));  // count over the limit (and past the end)
  EXPECT_EQ(DecodePatched(ch, {{6, 0x90}, {7, 1}}), (Decoded{kValue, 6}));  // first 400 + 2 > 401
  EXPECT_EQ(DecodePatched(ch, {{10, 1}}), (Decoded{kValue, 10}));
  EXPECT_EQ(DecodePatched(ch, {}, 11), (Decoded{kLength, 12}));
  EXPECT_EQ(DecodePatched(ch, {}, 24), (Decoded{kLength, 20}));
  EXPECT_EQ(DecodePatched(MeasurementDoneEvent{}, {{4, 0x34}, {5, 0x12}}), (Decoded{kValue, 4}));
  EXPECT_EQ(DecodePatched(MeasurementDoneEvent{}, {{6, 2}}), (Decoded{kValue, 6}));
  EXPECT_EQ(DecodePatched(MeasurementDoneEvent{}, {{7, 1}}), (Decoded{kValue, 7}));
}

TEST(Units, OneTableOfConversions) {
  EXPECT_EQ(MdegFromDeg(45.0), 45000);
  EXPECT_EQ(MdegFromDeg(-0.0005), -1);  // rounds half away from zero
  EXPECT_EQ(MdegFromDeg(1e12), INT32_MAX);
  EXPECT_DOUBLE_EQ(DegFromMdeg(-179999), -179.999);
  EXPECT_EQ(PmFromNm(555.5), 555500u);
  EXPECT_EQ(UsFromSeconds(0.25), 250000u);
  EXPECT_EQ(MilliCelsiusFromCelsius(-12.5), -12500);
}

TEST(Names, ToStringFromStringPairs) {
  for (uint16_t raw = 0; raw < 0x0500; ++raw) {
    if (!IsKnownErrorCode(raw)) continue;
    const auto code = static_cast<ErrorCode>(raw);
    EXPECT_EQ(ErrorCodeFromString(ToString(code)), code);
  }
  for (int raw = 0; raw < 256; ++raw) {
    if (!IsKnownMessageType(static_cast<uint8_t>(raw))) continue;
    const auto t = static_cast<MessageType>(raw);
    EXPECT_EQ(MessageTypeFromString(ToString(t)), t);
  }
  EXPECT_FALSE(ErrorCodeFromString("no_such_error").has_value());
}

// ---- Decoder: rejection and resynchronisation -------------------------------------------------------

// A good frame used to show that the stream resynchronises after each kind of damage.
std::vector<uint8_t> GoodPing(uint16_t seq) {
  std::vector<uint8_t> out(kMaxEncodedFrame);
  out.resize(EncodeRequest(PingRequest{seq * 3u}, seq, out));
  return out;
}

void ExpectErrorThenGood(const std::vector<uint8_t>& damaged, ErrorCode expected) {
  FrameDecoder d;
  std::vector<uint8_t> stream = damaged;
  const auto good = GoodPing(77);
  stream.insert(stream.end(), good.begin(), good.end());
  auto results = DecodeStream(stream, d);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].error, expected) << ToString(results[0].error);
  ASSERT_EQ(results[1].error, ErrorCode::kOk);
  EXPECT_EQ(results[1].frame.header.seq, 77);
  EXPECT_EQ(d.stats().errors, 1u);
  EXPECT_EQ(d.stats().frames, 1u);
}

TEST(Decoder, BitFlipInPayloadIsCrcError) {
  auto f = GoodPing(5);
  // Encoded byte 1 is the type (raw byte 0, after the first COBS code): 0x02 -> 0x03.
  ASSERT_EQ(f[1], 0x02);
  f[1] ^= 0x01;
  ExpectErrorThenGood(f, ErrorCode::kFrameCrc);
}

TEST(Decoder, EverySingleBitFlipIsRejected) {
  const auto good = GoodPing(5);
  for (size_t i = 0; i + 1 < good.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      auto f = good;
      f[i] ^= static_cast<uint8_t>(1u << bit);
      FrameDecoder d;
      std::vector<uint8_t> stream = f;
      const auto next = GoodPing(9);
      stream.insert(stream.end(), next.begin(), next.end());
      auto results = DecodeStream(stream, d);
      // A flip may create a 0x00 (splitting the frame) but never yields a good frame other than the last.
      ASSERT_GE(results.size(), 2u) << "byte " << i << " bit " << bit;
      for (size_t r = 0; r + 1 < results.size(); ++r) {
        EXPECT_NE(results[r].error, ErrorCode::kOk) << "byte " << i << " bit " << bit;
      }
      EXPECT_EQ(results.back().error, ErrorCode::kOk);
      EXPECT_EQ(results.back().frame.header.seq, 9);
    }
  }
}

TEST(Decoder, TruncatedFrameIsLengthOrCobsError) {
  const auto good = GoodPing(5);
  for (size_t keep = 1; keep + 1 < good.size(); ++keep) {
    std::vector<uint8_t> f(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(keep));
    f.push_back(0);  // the delimiter arrives early (bytes lost)
    FrameDecoder d;
    auto results = DecodeStream(f, d);
    ASSERT_EQ(results.size(), 1u);
    const ErrorCode e = results[0].error;
    EXPECT_TRUE(e == ErrorCode::kFrameCobs || e == ErrorCode::kFrameTooShort || e == ErrorCode::kFrameLength)
        << keep << ": " << ToString(e);
  }
  // Cut after the whole last COBS block but before the CRC ends: the length check catches it.
  std::vector<uint8_t> raw = Bytes({0x02, 0, 1, 0, 4, 0, 0x44, 0x33, 0x22, 0x11, 0xb2, 0x08});
  std::vector<uint8_t> enc(64);
  enc.resize(CobsEncode(raw, enc));
  enc.push_back(0);
  ExpectErrorThenGood(enc, ErrorCode::kFrameLength);
  // A COBS block promising more bytes than arrive.
  ExpectErrorThenGood(Bytes({0x05, 0x11, 0x22, 0x00}), ErrorCode::kFrameCobs);
  // Too short for a header and CRC.
  ExpectErrorThenGood(Bytes({0x04, 0x11, 0x22, 0x33, 0x00}), ErrorCode::kFrameTooShort);
}

TEST(Decoder, GarbageIsDroppedAndStreamResynchronises) {
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> stream;
    const size_t n = 1 + rng() % 3000;
    for (size_t i = 0; i < n; ++i) stream.push_back(static_cast<uint8_t>(rng()));
    stream.push_back(0);  // the host's flush byte
    const auto good = GoodPing(static_cast<uint16_t>(trial));
    stream.insert(stream.end(), good.begin(), good.end());
    FrameDecoder d;
    auto results = DecodeStream(stream, d);
    ASSERT_FALSE(results.empty());
    ASSERT_EQ(results.back().error, ErrorCode::kOk) << trial;
    EXPECT_EQ(results.back().frame.header.seq, trial);
    // Random bytes forming a good frame with a correct CRC-32 are possible only with odds ~2^-32.
    for (size_t r = 0; r + 1 < results.size(); ++r) EXPECT_NE(results[r].error, ErrorCode::kOk);
  }
}

TEST(Decoder, OversizedFrameIsRejectedWithoutOverrun) {
  std::vector<uint8_t> f(5000, 0x7A);  // no delimiter for 5000 bytes
  f.push_back(0);
  ExpectErrorThenGood(f, ErrorCode::kFrameOversized);
  // A well-formed frame with a 1025-byte payload (one over the limit), encoded by hand.
  std::vector<uint8_t> raw(kHeaderSize + 1025 + kCrcSize, 0x11);
  WriteU16Le(raw, kOffsetLength, 1025);
  WriteU32Le(raw, kHeaderSize + 1025, Crc32(std::span<const uint8_t>(raw).first(kHeaderSize + 1025)));
  std::vector<uint8_t> enc(CobsMaxEncodedSize(raw.size()));
  enc.resize(CobsEncode(raw, enc));
  enc.push_back(0);
  ExpectErrorThenGood(enc, ErrorCode::kFrameOversized);
}

TEST(Decoder, UnknownTypeKeepsHeaderForTheErrorAnswer) {
  const auto f = Wire(0x66, 0, 4242, Bytes({1, 2, 3}));
  FrameDecoder d;
  auto results = DecodeStream(f, d);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].error, ErrorCode::kFrameUnknownType);
  EXPECT_EQ(results[0].frame.header.type, 0x66);
  EXPECT_EQ(results[0].frame.header.seq, 4242);
  ExpectErrorThenGood(f, ErrorCode::kFrameUnknownType);
}

TEST(Decoder, ReservedFlagsAreRejected) {
  ExpectErrorThenGood(Wire(0x02, 0x04, 1, Bytes({1, 2, 3, 4})), ErrorCode::kFrameFlags);
  ExpectErrorThenGood(Wire(0x02, kFlagResponse | kFlagEvent, 1, Bytes({1, 2, 3, 4})), ErrorCode::kFrameFlags);
}

TEST(Decoder, LengthFieldMismatch) {
  std::vector<uint8_t> raw = Bytes({0x02, 0, 1, 0, 5, 0, 0x44, 0x33, 0x22, 0x11});  // says 5, has 4
  const uint32_t crc = Crc32(raw);
  for (int i = 0; i < 4; ++i) raw.push_back(static_cast<uint8_t>(crc >> (8 * i)));
  std::vector<uint8_t> enc(64);
  enc.resize(CobsEncode(raw, enc));
  enc.push_back(0);
  ExpectErrorThenGood(enc, ErrorCode::kFrameLength);
}

TEST(Decoder, EmptyFramesAreIgnored) {
  FrameDecoder d;
  std::vector<uint8_t> stream = Bytes({0, 0, 0});
  const auto good = GoodPing(3);
  stream.insert(stream.end(), good.begin(), good.end());
  auto results = DecodeStream(stream, d);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].error, ErrorCode::kOk);
}

TEST(Decoder, BackToBackFramesAndByteAtATime) {
  std::vector<uint8_t> stream;
  for (uint16_t s = 0; s < 100; ++s) {
    const auto g = GoodPing(s);
    stream.insert(stream.end(), g.begin(), g.end());
  }
  FrameDecoder d;
  int n = 0;
  FrameDecoder::Result r;
  for (uint8_t b : stream) {
    if (d.Push(b, &r)) {
      ASSERT_EQ(r.error, ErrorCode::kOk);
      EXPECT_EQ(r.frame.header.seq, n);
      ++n;
    }
  }
  EXPECT_EQ(n, 100);
}

TEST(Decoder, RandomFramesRoundTripThroughDamagedStream) {
  // Property: interleave random good frames with random damage; every good frame that was not itself
  // damaged comes out intact, in order.
  std::mt19937 rng(99);
  FrameDecoder d;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<uint8_t> payload(rng() % (kMaxPayload + 1));
    for (auto& b : payload) b = (rng() % 3 == 0) ? 0 : static_cast<uint8_t>(rng());
    const auto good = Wire(0x42, kFlagEvent, static_cast<uint16_t>(trial), payload);
    std::vector<uint8_t> stream;
    if (rng() % 2) {  // damage before it: random bytes ending in a delimiter
      for (int i = 0; i < 20; ++i) stream.push_back(static_cast<uint8_t>(rng()));
      stream.push_back(0);
    }
    stream.insert(stream.end(), good.begin(), good.end());
    std::vector<std::vector<uint8_t>> payloads;
    auto results = DecodeStream(stream, d, &payloads);
    ASSERT_FALSE(results.empty());
    ASSERT_EQ(results.back().error, ErrorCode::kOk);
    EXPECT_EQ(results.back().frame.header.seq, trial);
    EXPECT_EQ(payloads.back(), payload);
  }
}

}  // namespace
}  // namespace nacre::proto
