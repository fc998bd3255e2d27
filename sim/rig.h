// The simulated rig, firmware and all: SimHal implements the controller's HAL (firmware-host/hal.h) over the
// simulated devices (devices.h, spectrometer.h) and the sample on the holder; SimRig puts the real firmware
// (nacre_firmware) on top and a fault-injecting byte link in front of it. SimRig has no clock of its own:
// Advance(dt) steps it, so tests are deterministic; `nacre sim` steps it from the wall clock times a
// speed-up factor and moves its bytes over a socket (server.h).
//
// The optical signal: for the load angles of the four axes (θi, φi, θo, φo) the detector sees
//   F(λ) = cos θo · f̄(ωi, ωo, λ),   f̄ = the sample's BRDF averaged over the source and detector cones
// (model/core/aperture.h), interpolated onto the spectrometer's pixels; counts follow spectrometer.h.
// docs/rig.md writes out the measurement equation the host inverts.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "firmware-host/firmware/config.h"
#include "firmware-host/firmware/firmware.h"
#include "firmware-host/hal.h"
#include "model/core/aperture.h"
#include "model/core/brdf.h"
#include "sim/devices.h"
#include "sim/faults.h"
#include "sim/spectrometer.h"

namespace nacre::sim {

// Which sample sits in the beam: the holder carries the sample and the white reference tile side by side.
enum class HolderSlot { kSample = 0, kWhiteTile = 1 };

// The link's byte-rate limit (bytes per second, both directions independently). Named presets:
//   usb-fs      1,000,000 B/s  (USB 2.0 full-speed bulk, 19 x 64-byte packets per 1 ms frame is 1.216 MB/s
//                               in theory; 1 MB/s is a realistic sustained figure)
//   uart-1m       100,000 B/s  (1 Mbaud 8N1, the firmware's UART default: 10 bits per byte)
//   uart-921600    92,160 B/s  (921600 baud 8N1)
//   unlimited           0
StatusOr<double> LinkRateFromName(const std::string& name);

struct RigOptions {
  std::shared_ptr<const SpectralBrdf> sample;  // nullptr: a second white tile
  double white_tile_reflectance = 0.98;        // the reference tile on the holder (flat)
  ApertureOptions aperture;                    // source divergence and detector acceptance
  // The sample's values are already averaged over that aperture (the full model traces both cones
  // itself, apps/nacre/cmd_sim.cpp); otherwise the rig averages them by quadrature (ApertureAveragedBrdf).
  bool sample_includes_aperture = false;
  SpectrometerParams spectrometer;
  LampParams lamp;
  ThermalParams thermal;
  // Overrides of the simulated axes; empty: derived from the firmware's configuration (DefaultSimAxes).
  std::vector<MotorParams> axes;
  FaultSpec faults;
  double link_bytes_per_s = 1.0e6;  // usb-fs
  uint64_t seed = 1;
  double tick_s = 1e-3;  // firmware step (1 kHz, as on the board)
  std::string serial = "SIM-00001";
};

// The four axes as built: travel, switches and power-on positions that agree with fw::DefaultRigConfig().
std::vector<MotorParams> DefaultSimAxes(const fw::RigConfig& config);

class SimHal final : public fw::Hal {
 public:
  explicit SimHal(const RigOptions& options, const fw::RigConfig& config);

  // Advances the devices by dt_s of simulated time (the firmware is stepped by SimRig).
  void Step(double dt_s);
  void MountSlot(HolderSlot slot) { slot_ = slot; }
  HolderSlot slot() const { return slot_; }

  // ---- fw::Hal ----
  void SetAxisSetpoint(fw::Axis axis, int32_t raw_mdeg) override;
  int32_t ReadAxisEncoder(fw::Axis axis) override;
  bool HomeSwitch(fw::Axis axis) override;
  bool LimitSwitch(fw::Axis axis) override;
  bool AxisStalled(fw::Axis axis) override;
  void SetLampPower(bool on) override;
  void SetShutter(bool open) override;
  bool LampOk() override;
  uint16_t PixelCount() override;
  uint32_t PixelWavelengthPm(uint16_t pixel) override;
  uint32_t SaturationCounts() override;
  void StartIntegration(uint32_t integration_us) override;
  bool IntegrationReady() override;
  void ReadPixels(std::span<uint32_t> counts) override;
  int32_t ReadTemperatureMc(fw::TemperatureSensor sensor) override;
  std::array<char, proto::kSerialSize> SerialNumber() override;
  void Transmit(fw::Link link, std::span<const uint8_t> bytes) override;
  // The holder is a sample changer: the sample and the white tile side by side.
  bool HasSampleChanger() override { return true; }
  bool SelectSlot(proto::SampleSlot slot) override {
    MountSlot(slot == proto::SampleSlot::kWhiteTile ? HolderSlot::kWhiteTile : HolderSlot::kSample);
    return true;
  }

  // The frames the firmware transmitted on the USB link since the last call (one entry per frame).
  std::vector<std::vector<uint8_t>> TakeTransmitted();

  // ---- For tests and the simulator ----
  SimMotor& motor(int axis) { return motors_[static_cast<size_t>(axis)]; }
  const SimLamp& lamp() const { return lamp_; }
  const SimSpectrometer& spectrometer() const { return spectrometer_; }
  double now_s() const { return now_s_; }
  double temperature_c(fw::TemperatureSensor s) const;
  // The geometry the optics see now: directions from the load angles of the four axes.
  Geometry TrueGeometry() const;
  // The detected signal F(λ) on the pixel grid for the mounted slot at `g` (cached per geometry).
  const std::vector<double>& SignalAt(const Geometry& g);
  // A paint model can take longer to render a new geometry than a host waits for an answer (200 ms),
  // and the simulator's loop used to stop answering meanwhile: the host saw request retries on a link
  // with no faults. So an exposure's signal is rendered on a worker thread from the start of the
  // exposure (the axes do not move while integrating). SignalPending: that render is still running.
  // With SetHoldExposureWhileRendering(true) (the server, sim/server.cpp) the exposure does not end
  // before its render is done, so the rig can be stepped and answer meanwhile; otherwise (in-process
  // links, tests) the exposure's end waits for the render. Either way the counts are the same.
  bool SignalPending() const;
  void SetHoldExposureWhileRendering(bool hold) { hold_exposure_for_render_ = hold; }
  bool HoldingForRender() const { return hold_exposure_for_render_ && SignalPending(); }
  uint64_t exposures() const { return exposures_; }

 private:
  std::vector<SimMotor> motors_;
  SimLamp lamp_;
  std::array<SimThermal, proto::kTemperatureCount> thermal_;
  SimSpectrometer spectrometer_;
  std::shared_ptr<const SpectralBrdf> sample_;
  std::shared_ptr<const SpectralBrdf> white_;
  ApertureOptions aperture_;
  bool sample_includes_aperture_ = false;
  HolderSlot slot_ = HolderSlot::kSample;
  std::string serial_;
  std::mt19937_64 rng_;
  double now_s_ = 0;
  bool lamp_power_ = false;
  // Exposure in progress.
  bool integrating_ = false;
  double exposure_end_s_ = 0;
  double exposure_s_ = 0;
  std::vector<uint32_t> frame_;  // the last finished exposure
  uint64_t exposures_ = 0;
  // Cache of F(λ) per (slot, geometry rounded to 1e-6 degree).
  std::map<std::array<int64_t, 5>, std::vector<double>> signal_cache_;
  // The render started by StartIntegration for pending_key_ (valid() until collected by SignalAt).
  std::future<std::vector<double>> pending_signal_;
  std::array<int64_t, 5> pending_key_{};
  bool hold_exposure_for_render_ = false;
  std::array<int64_t, 5> SignalKey(const Geometry& g) const;
  std::vector<double> RenderSignal(const SpectralBrdf& brdf, const Geometry& g) const;
  std::vector<std::vector<uint8_t>> tx_;
};

// The whole device behind a byte link with fault injection, latency and a byte-rate limit.
class SimRig {
 public:
  explicit SimRig(RigOptions options);
  SimRig(const SimRig&) = delete;
  SimRig& operator=(const SimRig&) = delete;

  // Bytes from the host (any bytes: garbage is the firmware's decoder's problem, as on a real link).
  void Receive(std::span<const uint8_t> bytes);
  // Advances simulated time by dt_s: devices, firmware ticks, and the link's deliveries.
  void Advance(double dt_s);
  // Bytes for the host that have arrived at the host's end of the link by now.
  std::vector<uint8_t> TakeOutput();
  // Simulated time until the next byte for the host arrives (or infinity when none is in flight).
  double NextOutputInS() const;

  // Disconnect faults: true once when disconnect_at_s has passed, and once per disconnect_every_s period;
  // the server (or the in-process link) then drops the connection.
  bool TakeDisconnect();
  // A new host connection: in-flight bytes of the old one are lost.
  void ResetLink();

  double now_s() const { return hal_.now_s(); }
  SimHal& hal() { return hal_; }
  fw::Firmware& firmware() { return firmware_; }
  const RigOptions& options() const { return options_; }

  // Link statistics (for tests and the benchmark).
  struct LinkStats {
    uint64_t to_device_frames = 0, to_host_frames = 0;
    uint64_t dropped = 0, duplicated = 0, corrupted_bytes = 0;
    uint64_t to_device_bytes = 0, to_host_bytes = 0;
  };
  const LinkStats& link_stats() const { return stats_; }

 private:
  struct InFlight {
    double arrive_s;
    std::vector<uint8_t> bytes;
  };
  // Applies drop/dup/corrupt to one frame and queues it with latency and the rate limit.
  void Send(std::vector<uint8_t> frame, std::deque<InFlight>* queue, double* line_free_s);
  void DeliverToDevice();

  RigOptions options_;
  fw::RigConfig config_;
  SimHal hal_;
  fw::Firmware firmware_;
  std::mt19937_64 link_rng_;
  std::vector<uint8_t> rx_partial_;  // host bytes not yet ending in a delimiter
  std::deque<InFlight> to_device_, to_host_;
  double to_device_free_s_ = 0, to_host_free_s_ = 0;
  std::vector<uint8_t> host_out_;
  bool disconnect_done_ = false;
  bool disconnect_pending_ = false;
  double next_periodic_disconnect_s_ = 0;  // set from disconnect_every_s in the constructor
  uint64_t now_us_ = 0;
  double tick_accum_s_ = 0;
  LinkStats stats_;
};

}  // namespace nacre::sim
