// A test double of the rig's hardware for the firmware tests: ideal motors (the encoder is where the
// setpoint is), home switches at their configured edges, hardware limit switches 3° outside the soft limits,
// a 401-pixel spectrometer with a deterministic signal, and knobs to inject faults (stall, frozen axis, lamp
// failure, over-temperature, a hung spectrometer). Also a harness (TestRig) that plays the host: it sends
// requests, steps simulated time and collects the device's frames.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <functional>
#include <optional>
#include <vector>

#include "firmware-host/firmware/firmware.h"
#include "firmware-host/hal.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"

namespace nacre::fw::testing {

inline constexpr int32_t kHardLimitMarginMdeg = 3000;

class TestHal : public Hal {
 public:
  // `power_on` is the true (logical) pose at power-on; raw encoder zero sits at `raw_zero` (arbitrary, so
  // that homing has something to find).
  TestHal(const RigConfig& config, const Pose& power_on, const Pose& raw_zero)
      : config_(config), pos_(power_on), raw_zero_(raw_zero) {
    out_[0].reserve(1 << 22);
    out_[1].reserve(1 << 22);
  }

  // ---- Hal ----
  void SetAxisSetpoint(Axis a, int32_t raw) override {
    const size_t i = static_cast<size_t>(a);
    if (!frozen_[i]) pos_.mdeg[i] = raw + raw_zero_.mdeg[i];
    setpoint_raw_[i] = raw;
    ++setpoint_calls_;
  }
  int32_t ReadAxisEncoder(Axis a) override {
    const size_t i = static_cast<size_t>(a);
    return pos_.mdeg[i] - raw_zero_.mdeg[i];
  }
  bool HomeSwitch(Axis a) override {
    if (switch_broken_[static_cast<size_t>(a)]) return false;
    const auto& ax = config_.axes[static_cast<size_t>(a)];
    return (static_cast<int64_t>(pos_[a]) - ax.home_switch_mdeg) * ax.home_direction >= 0;
  }
  bool LimitSwitch(Axis a) override {
    if (limits_disconnected_) return false;
    const auto& ax = config_.axes[static_cast<size_t>(a)];
    const int32_t lo = std::min(ax.min_mdeg, ax.home_switch_mdeg) - kHardLimitMarginMdeg;
    const int32_t hi = std::max(ax.max_mdeg, ax.home_switch_mdeg) + kHardLimitMarginMdeg;
    return pos_[a] <= lo || pos_[a] >= hi;
  }
  bool AxisStalled(Axis a) override { return stall_[static_cast<size_t>(a)]; }

  void SetLampPower(bool on) override { lamp_on_ = on; }
  void SetShutter(bool open) override { shutter_open_ = open; }
  bool LampOk() override { return lamp_on_ && !lamp_broken_; }

  uint16_t PixelCount() override { return 401; }
  uint32_t PixelWavelengthPm(uint16_t pixel) override { return 380000u + 1000u * pixel; }
  uint32_t SaturationCounts() override { return 65535; }
  void StartIntegration(uint32_t integration_us) override {
    exposure_start_us_ = now_us;
    exposure_us_ = integration_us;
    exposure_light_ = shutter_open_ && lamp_on_;
    exposure_shutter_open_ = shutter_open_;
    ++exposures_;
  }
  bool IntegrationReady() override {
    return !spectrometer_hung_ && now_us >= exposure_start_us_ + exposure_us_;
  }
  void ReadPixels(std::span<uint32_t> counts) override {
    // Dark level 500 counts; light: a smooth spectrum of up to 4 counts per µs of integration.
    for (size_t p = 0; p < 401; ++p) {
      uint64_t c = 500;
      if (exposure_light_) c += static_cast<uint64_t>(exposure_us_) * (1 + (p % 4)) / 1;
      counts[p] = static_cast<uint32_t>(std::min<uint64_t>(c, 65535));
    }
    dark_exposure_had_light_ |= dark_expected && exposure_shutter_open_;
  }

  int32_t ReadTemperatureMc(TemperatureSensor s) override { return temperature_mc[static_cast<size_t>(s)]; }
  std::array<char, proto::kSerialSize> SerialNumber() override {
    std::array<char, proto::kSerialSize> s{};
    std::memcpy(s.data(), "NCR-TEST-0001", 13);
    return s;
  }
  void Transmit(Link link, std::span<const uint8_t> bytes) override {
    auto& out = out_[static_cast<size_t>(link)];
    out.insert(out.end(), bytes.begin(), bytes.end());
  }

  // ---- Test access ----
  const Pose& true_pose() const { return pos_; }
  void set_true_pose(const Pose& p) { pos_ = p; }
  std::vector<uint8_t>& output(Link link) { return out_[static_cast<size_t>(link)]; }
  bool lamp_on() const { return lamp_on_; }
  bool shutter_open() const { return shutter_open_; }
  int exposures() const { return exposures_; }

  uint64_t now_us = 0;
  std::array<bool, kAxisCount> stall_{};
  std::array<bool, kAxisCount> frozen_{};         // axis ignores setpoints (following error)
  std::array<bool, kAxisCount> switch_broken_{};  // home switch never closes
  bool limits_disconnected_ = false;
  bool lamp_broken_ = false;
  bool spectrometer_hung_ = false;
  bool dark_expected = false;
  bool dark_exposure_had_light_ = false;
  std::array<int32_t, proto::kTemperatureCount> temperature_mc{25000, 30000, 35000, 32000};
  int setpoint_calls_ = 0;

 private:
  RigConfig config_;
  Pose pos_;
  Pose raw_zero_;
  std::array<int32_t, kAxisCount> setpoint_raw_{};
  bool lamp_on_ = false, shutter_open_ = false;
  uint64_t exposure_start_us_ = 0;
  uint32_t exposure_us_ = 0;
  bool exposure_light_ = false, exposure_shutter_open_ = false;
  int exposures_ = 0;
  std::array<std::vector<uint8_t>, 2> out_;
};

// One frame received by the host.
struct HostFrame {
  proto::FrameHeader header;
  std::vector<uint8_t> payload;
  std::vector<uint8_t> wire;  // the exact bytes, for replay comparisons
  proto::FrameView view() const { return {header, payload}; }
  bool is_event() const { return header.flags == proto::kFlagEvent; }
  bool is(proto::MessageType t) const { return header.type == static_cast<uint8_t>(t); }
};

template <typename M>
M DecodeOrFail(const HostFrame& f) {
  M m;
  const proto::ErrorCode e = proto::DecodePayload(std::span<const uint8_t>(f.payload), &m);
  EXPECT_EQ(e, proto::ErrorCode::kOk) << proto::ToString(e) << " decoding type " << int(f.header.type);
  return m;
}

// Plays the host against a Firmware on a TestHal.
class TestRig {
 public:
  explicit TestRig(const RigConfig& config = DefaultRigConfig(), const Pose* power_on = nullptr)
      : config_(config),
        hal_(config, power_on ? *power_on : config.park, Pose::FromDeg(-3.25, 17.5, 2.125, -41.0)),
        fw_(hal_, config) {
    fw_.Start(0);
  }

  TestHal& hal() { return hal_; }
  Firmware& fw() { return fw_; }
  uint64_t now_us() const { return now_us_; }
  const RigConfig& config() const { return config_; }

  // Steps time forward by `duration_us` in ticks of `tick_us`, calling `check` after every Step.
  void Advance(uint64_t duration_us, uint64_t tick_us = 1000) {
    const uint64_t end = now_us_ + duration_us;
    while (now_us_ < end) {
      now_us_ = std::min(end, now_us_ + tick_us);
      hal_.now_us = now_us_;
      fw_.Step(now_us_);
      Collect();
      if (check) check();
    }
  }
  // Steps until `done()` or `timeout_us`; returns whether done.
  bool AdvanceUntil(const std::function<bool()>& done, uint64_t timeout_us, uint64_t tick_us = 1000) {
    const uint64_t end = now_us_ + timeout_us;
    while (now_us_ < end) {
      if (done()) return true;
      Advance(tick_us, tick_us);
    }
    return done();
  }

  void SendBytes(std::span<const uint8_t> bytes, Link link = Link::kUsb) {
    fw_.OnBytesReceived(link, bytes);
    Collect();
  }
  // Sends a request with the next sequence number and returns the response frame, if any.
  template <typename M>
  std::optional<HostFrame> Request(const M& m, Link link = Link::kUsb) {
    return RequestWithSeq(m, next_seq_++, link);
  }
  template <typename M>
  std::optional<HostFrame> RequestWithSeq(const M& m, uint16_t seq, Link link = Link::kUsb) {
    std::array<uint8_t, proto::kMaxEncodedFrame> buf;
    const size_t n = proto::EncodeRequest(m, seq, buf);
    EXPECT_GT(n, 0u);
    last_request_.assign(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    return SendAndAwait(last_request_, seq, link);
  }
  std::optional<HostFrame> SendAndAwait(const std::vector<uint8_t>& wire, uint16_t seq,
                                        Link link = Link::kUsb) {
    const size_t before = frames_.size();
    SendBytes(wire, link);
    for (size_t i = before; i < frames_.size(); ++i) {
      if (!frames_[i].is_event() && frames_[i].header.seq == seq) return frames_[i];
    }
    return std::nullopt;
  }
  const std::vector<uint8_t>& last_request() const { return last_request_; }

  // Frames received so far (responses and events, in order).
  std::vector<HostFrame>& frames() { return frames_; }
  std::vector<HostFrame> Events(proto::MessageType type) const {
    std::vector<HostFrame> out;
    for (const HostFrame& f : frames_) {
      if (f.is_event() && f.is(type)) out.push_back(f);
    }
    return out;
  }
  uint32_t host_decode_errors() const { return host_errors_; }

  // Homes the rig and waits for the MotionDone event; returns its result.
  proto::ErrorCode HomeAndWait(uint64_t timeout_us = 400000000) {
    const size_t before = Events(proto::MessageType::kMotionDone).size();
    auto r = Request(proto::HomeRequest{});
    EXPECT_TRUE(r.has_value());
    if (!r || r->is(proto::MessageType::kError)) return proto::ErrorCode::kBusy;
    KeepAliveUntil([&] { return Events(proto::MessageType::kMotionDone).size() > before; }, timeout_us);
    auto done = Events(proto::MessageType::kMotionDone);
    if (done.size() <= before) return proto::ErrorCode::kAborted;
    return DecodeOrFail<proto::MotionDoneEvent>(done.back()).result;
  }
  // Like AdvanceUntil, with a Ping every second so the watchdog stays quiet.
  bool KeepAliveUntil(const std::function<bool()>& done, uint64_t timeout_us, uint64_t tick_us = 1000) {
    const uint64_t end = now_us_ + timeout_us;
    uint64_t next_ping = now_us_ + 1000000;
    while (now_us_ < end) {
      if (done()) return true;
      if (now_us_ >= next_ping) {
        Request(proto::PingRequest{0x5EED});
        next_ping = now_us_ + 1000000;
      }
      Advance(tick_us, tick_us);
    }
    return done();
  }

  std::function<void()> check;

 private:
  void Collect() {
    for (int l = 0; l < 2; ++l) {
      auto& out = hal_.output(static_cast<Link>(l));
      proto::FrameDecoder::Result result;
      for (uint8_t b : out) {
        current_wire_.push_back(b);
        if (!host_decoder_.Push(b, &result)) continue;
        if (result.error != proto::ErrorCode::kOk) {
          ++host_errors_;
        } else {
          HostFrame f;
          f.header = result.frame.header;
          f.payload.assign(result.frame.payload.begin(), result.frame.payload.end());
          f.wire = current_wire_;
          frames_.push_back(std::move(f));
        }
        current_wire_.clear();
      }
      out.clear();
    }
  }

  RigConfig config_;
  TestHal hal_;
  Firmware fw_;
  uint64_t now_us_ = 0;
  uint16_t next_seq_ = 1;
  proto::FrameDecoder host_decoder_;
  std::vector<uint8_t> current_wire_;
  std::vector<uint8_t> last_request_;
  std::vector<HostFrame> frames_;
  uint32_t host_errors_ = 0;
};

}  // namespace nacre::fw::testing
