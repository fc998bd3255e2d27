#include "sim/rig.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/units.h"
#include "model/spectra/spectrum.h"
#include "sim/white_tile.h"

namespace nacre::sim {
namespace {

// Per-sensor temperature models: equilibrium rise with the lamp on, and the time constant.
ThermalParams SensorThermal(const ThermalParams& base, proto::TemperatureSensor s) {
  ThermalParams p = base;
  switch (s) {
    case proto::TemperatureSensor::kLampHousing:
      p.lamp_heating_c = 3 * base.lamp_heating_c;  // ~50 °C with the lamp on
      break;
    case proto::TemperatureSensor::kSpectrometer:
      p.lamp_heating_c = 0.4 * base.lamp_heating_c;
      p.fan_fail_heating_c = 0.5 * base.fan_fail_heating_c;
      break;
    case proto::TemperatureSensor::kController:
      p.ambient_c = base.ambient_c + 8;  // self-heating of the board
      p.lamp_heating_c = 0.2 * base.lamp_heating_c;
      p.fan_fail_heating_c = 0.5 * base.fan_fail_heating_c;
      break;
    case proto::TemperatureSensor::kMotorDrivers:
      p.ambient_c = base.ambient_c + 5;
      p.lamp_heating_c = 0.2 * base.lamp_heating_c;
      p.fan_fail_heating_c = 0.5 * base.fan_fail_heating_c;
      break;
  }
  return p;
}

}  // namespace

StatusOr<double> LinkRateFromName(const std::string& name) {
  if (name == "usb-fs") return 1.0e6;
  if (name == "uart-1m") return 1.0e5;
  if (name == "uart-921600") return 92160.0;
  if (name == "unlimited") return 0.0;
  return Status::Error("link '" + name + "': expected usb-fs, uart-1m, uart-921600 or unlimited");
}

std::vector<MotorParams> DefaultSimAxes(const fw::RigConfig& config) {
  std::vector<MotorParams> axes;
  // Power-on positions: near the park pose, off by odd amounts so that homing has real work to do.
  const double power_on_offset_deg[4] = {3.37, -4.81, 2.29, 6.13};
  for (int a = 0; a < proto::kAxisCount; ++a) {
    const proto::AxisConfig& c = config.axes[static_cast<size_t>(a)];
    MotorParams p;
    p.name = std::string(proto::ToString(static_cast<proto::Axis>(a)));
    const double lo = proto::DegFromMdeg(c.min_mdeg), hi = proto::DegFromMdeg(c.max_mdeg);
    p.driver_speed_deg_s = 2 * proto::DegFromMdeg(c.max_speed_mdeg_s);
    // The home switches sit just outside the soft range (docs/firmware.md); the end-of-travel switches and
    // the mechanical stops beyond them.
    p.limit_min_deg = lo - 4;
    p.limit_max_deg = hi + 4;
    p.min_deg = lo - 5;
    p.max_deg = hi + 5;
    p.home_switch_deg = proto::DegFromMdeg(c.home_switch_mdeg);
    p.home_direction = c.home_direction < 0 ? -1 : 1;
    double on = proto::DegFromMdeg(config.park.mdeg[static_cast<size_t>(a)]) + power_on_offset_deg[a];
    on = std::clamp(on, lo + 1, hi - 1);
    // Not on the switch's active side, or homing would start "already home".
    if (p.home_direction < 0 && on <= p.home_switch_deg) on = p.home_switch_deg + 5;
    if (p.home_direction > 0 && on >= p.home_switch_deg) on = p.home_switch_deg - 5;
    p.power_on_deg = on;
    axes.push_back(p);
  }
  return axes;
}

// ---------------------------------------------------------------------------------------------------------
// SimHal

namespace {
// The device parameters with the hardware faults of the fault spec applied.
LampParams LampWithFaults(const RigOptions& o) {
  LampParams p = o.lamp;
  p.fail_at_s = std::min(p.fail_at_s, o.faults.lamp_fail_at_s);
  return p;
}
ThermalParams ThermalWithFaults(const RigOptions& o, proto::TemperatureSensor s) {
  ThermalParams p = SensorThermal(o.thermal, s);
  p.overtemp_at_s = std::min(p.overtemp_at_s, o.faults.overtemp_at_s);
  return p;
}
}  // namespace

SimHal::SimHal(const RigOptions& options, const fw::RigConfig& config)
    : lamp_(LampWithFaults(options)),
      thermal_{SimThermal(ThermalWithFaults(options, proto::TemperatureSensor::kLampHousing)),
               SimThermal(ThermalWithFaults(options, proto::TemperatureSensor::kSpectrometer)),
               SimThermal(ThermalWithFaults(options, proto::TemperatureSensor::kController)),
               SimThermal(ThermalWithFaults(options, proto::TemperatureSensor::kMotorDrivers))},
      spectrometer_(options.spectrometer),
      aperture_(options.aperture),
      sample_includes_aperture_(options.sample_includes_aperture && options.sample != nullptr),
      serial_(options.serial),
      rng_(options.seed) {
  const std::vector<MotorParams> axes = options.axes.empty() ? DefaultSimAxes(config) : options.axes;
  NACRE_CHECK_EQ(axes.size(), static_cast<size_t>(proto::kAxisCount));
  for (const MotorParams& p : axes) motors_.emplace_back(p);
  for (const StallFault& s : options.faults.stalls) motors_[static_cast<size_t>(s.axis)].InjectStallAt(s.deg);
  NACRE_CHECK_LE(spectrometer_.pixel_nm().size(), fw::kMaxPixels);
  // The tile and (when none is given) the sample are defined on the spectrometer's own grid.
  white_ =
      std::make_shared<WhiteTile>(WhiteTile::Flat(spectrometer_.pixel_nm(), options.white_tile_reflectance));
  sample_ = options.sample ? options.sample : white_;
  frame_.assign(spectrometer_.pixel_nm().size(), 0);
}

void SimHal::Step(double dt_s) {
  now_s_ += dt_s;
  lamp_.Step(dt_s);
  for (SimThermal& t : thermal_) t.Step(dt_s, lamp_.on() && !lamp_.failed());
  for (SimMotor& m : motors_) m.Step(dt_s);
  if (integrating_ && now_s_ >= exposure_end_s_ - 1e-12 && !(hold_exposure_for_render_ && SignalPending())) {
    // The exposure sees the state at its end (the firmware does not move axes while integrating).
    const Geometry g = TrueGeometry();
    const std::vector<double>& signal = SignalAt(g);
    std::vector<double> lamp(spectrometer_.pixel_nm().size());
    for (size_t p = 0; p < lamp.size(); ++p) lamp[p] = lamp_.Output(spectrometer_.pixel_nm()[p]);
    const std::vector<double> rate = spectrometer_.PhotoRate(lamp, signal);
    const double t_ms = std::clamp(exposure_s_ * 1e3, spectrometer_.params().min_integration_ms,
                                   spectrometer_.params().max_integration_ms);
    const Scan scan =
        spectrometer_.Acquire(rate, t_ms, 1, temperature_c(proto::TemperatureSensor::kSpectrometer), rng_);
    frame_ = scan.sum_counts;
    integrating_ = false;
    ++exposures_;
  }
}

double SimHal::temperature_c(fw::TemperatureSensor s) const {
  return thermal_[static_cast<size_t>(s)].temperature_c();
}

Geometry SimHal::TrueGeometry() const {
  return Geometry{{motors_[0].load_deg(), motors_[1].load_deg()},
                  {motors_[2].load_deg(), motors_[3].load_deg()}};
}

std::array<int64_t, 5> SimHal::SignalKey(const Geometry& g) const {
  auto key_of = [](double deg) { return static_cast<int64_t>(std::llround(deg * 1e6)); };
  return {static_cast<int64_t>(slot_), key_of(g.in.theta_deg), key_of(g.in.phi_deg), key_of(g.out.theta_deg),
          key_of(g.out.phi_deg)};
}

bool SimHal::SignalPending() const {
  return pending_signal_.valid() &&
         pending_signal_.wait_for(std::chrono::seconds(0)) != std::future_status::ready;
}

const std::vector<double>& SimHal::SignalAt(const Geometry& g) {
  if (pending_signal_.valid()) {
    // Collect the worker's render, waiting for it if need be (one runs at a time, and nothing else
    // evaluates the model meanwhile).
    std::vector<double> rendered = pending_signal_.get();
    if (signal_cache_.size() > 4096) signal_cache_.clear();
    signal_cache_.emplace(pending_key_, std::move(rendered));
  }
  const std::array<int64_t, 5> key = SignalKey(g);
  auto it = signal_cache_.find(key);
  if (it != signal_cache_.end()) return it->second;
  if (signal_cache_.size() > 4096) signal_cache_.clear();
  return signal_cache_.emplace(key, RenderSignal(slot_ == HolderSlot::kWhiteTile ? *white_ : *sample_, g))
      .first->second;
}

std::vector<double> SimHal::RenderSignal(const SpectralBrdf& brdf, const Geometry& g) const {
  // Directions from the arm angles; a negative zenith is the same direction on the other side.
  const Vector3 wi = DirectionFromAngles(Radians(g.in.theta_deg), Radians(g.in.phi_deg));
  const Vector3 wo = DirectionFromAngles(Radians(g.out.theta_deg), Radians(g.out.phi_deg));
  std::vector<double> signal(spectrometer_.pixel_nm().size(), 0.0);
  if (wi.z() > 0 && wo.z() > 0) {
    std::vector<double> f(brdf.wavelengths_nm().size());
    if (sample_includes_aperture_ && &brdf == sample_.get()) {
      brdf.Eval(wi, wo, f);
    } else {
      // Non-owning alias: ApertureAveragedBrdf wants a shared_ptr; the brdf outlives this call.
      std::shared_ptr<const SpectralBrdf> alias(std::shared_ptr<const SpectralBrdf>(), &brdf);
      const ApertureAveragedBrdf averaged(alias, aperture_);
      averaged.Eval(wi, wo, f);
    }
    const std::vector<double> on_pixels = Resample(brdf.wavelengths_nm(), f, spectrometer_.pixel_nm());
    for (size_t p = 0; p < signal.size(); ++p) signal[p] = wo.z() * on_pixels[p];
  }
  return signal;
}

void SimHal::SetAxisSetpoint(fw::Axis axis, int32_t raw_mdeg) {
  motors_[static_cast<size_t>(axis)].SetSetpoint(proto::DegFromMdeg(raw_mdeg));
}
int32_t SimHal::ReadAxisEncoder(fw::Axis axis) {
  return motors_[static_cast<size_t>(axis)].encoder_raw_mdeg();
}
bool SimHal::HomeSwitch(fw::Axis axis) { return motors_[static_cast<size_t>(axis)].home_switch(); }
bool SimHal::LimitSwitch(fw::Axis axis) { return motors_[static_cast<size_t>(axis)].limit_switch(); }
bool SimHal::AxisStalled(fw::Axis axis) { return motors_[static_cast<size_t>(axis)].ReadStallFlag(); }

void SimHal::SetLampPower(bool on) {
  lamp_power_ = on;
  lamp_.SetOn(on);
}
void SimHal::SetShutter(bool open) { lamp_.SetShutterOpen(open); }
bool SimHal::LampOk() { return lamp_power_ && !lamp_.failed(); }

uint16_t SimHal::PixelCount() { return static_cast<uint16_t>(spectrometer_.pixel_nm().size()); }
uint32_t SimHal::PixelWavelengthPm(uint16_t pixel) {
  NACRE_CHECK_LT(pixel, spectrometer_.pixel_nm().size());
  return proto::PmFromNm(spectrometer_.pixel_nm()[pixel]);
}
uint32_t SimHal::SaturationCounts() { return spectrometer_.saturation_counts(); }

void SimHal::StartIntegration(uint32_t integration_us) {
  integrating_ = true;
  exposure_s_ = proto::SecondsFromUs(integration_us);
  exposure_end_s_ = now_s_ + exposure_s_;
  const Geometry g = TrueGeometry();
  const std::array<int64_t, 5> key = SignalKey(g);
  if (!pending_signal_.valid() && signal_cache_.find(key) == signal_cache_.end()) {
    pending_key_ = key;
    std::shared_ptr<const SpectralBrdf> brdf = slot_ == HolderSlot::kWhiteTile ? white_ : sample_;
    pending_signal_ = std::async(std::launch::async, [this, brdf, g] { return RenderSignal(*brdf, g); });
  }
}
bool SimHal::IntegrationReady() { return !integrating_; }
void SimHal::ReadPixels(std::span<uint32_t> counts) {
  NACRE_CHECK_GE(counts.size(), frame_.size());
  std::copy(frame_.begin(), frame_.end(), counts.begin());
}

int32_t SimHal::ReadTemperatureMc(fw::TemperatureSensor sensor) {
  return proto::MilliCelsiusFromCelsius(temperature_c(sensor));
}

std::array<char, proto::kSerialSize> SimHal::SerialNumber() {
  std::array<char, proto::kSerialSize> s{};
  std::memcpy(s.data(), serial_.data(), std::min(serial_.size(), s.size()));
  return s;
}

void SimHal::Transmit(fw::Link link, std::span<const uint8_t> bytes) {
  // One host link in the simulator: the USB one (events go to the link that last received a good frame,
  // and the simulator only ever feeds USB).
  if (link != fw::Link::kUsb) return;
  tx_.emplace_back(bytes.begin(), bytes.end());
}

std::vector<std::vector<uint8_t>> SimHal::TakeTransmitted() {
  std::vector<std::vector<uint8_t>> out;
  out.swap(tx_);
  return out;
}

// ---------------------------------------------------------------------------------------------------------
// SimRig

SimRig::SimRig(RigOptions options)
    : options_(std::move(options)),
      config_(fw::DefaultRigConfig()),
      hal_(options_, config_),
      firmware_(hal_, config_),
      link_rng_(options_.seed * 0x9E3779B97F4A7C15ull + 1) {
  NACRE_CHECK_GT(options_.tick_s, 0);
  next_periodic_disconnect_s_ = options_.faults.disconnect_every_s;
  firmware_.Start(0);
}

void SimRig::Send(std::vector<uint8_t> frame, std::deque<InFlight>* queue, double* line_free_s) {
  const FaultSpec& f = options_.faults;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int copies = 1;
  if (f.drop > 0 && u01(link_rng_) < f.drop) {
    ++stats_.dropped;
    copies = 0;
  } else if (f.dup > 0 && u01(link_rng_) < f.dup) {
    ++stats_.duplicated;
    copies = 2;
  }
  for (int c = 0; c < copies; ++c) {
    std::vector<uint8_t> bytes = frame;
    if (f.corrupt > 0) {
      for (uint8_t& b : bytes) {
        if (u01(link_rng_) < f.corrupt) {
          b ^= static_cast<uint8_t>(1u << std::uniform_int_distribution<int>(0, 7)(link_rng_));
          ++stats_.corrupted_bytes;
        }
      }
    }
    // The line carries one byte at a time: a frame leaves after the previous one, at the link's rate.
    const double start = std::max(now_s(), *line_free_s);
    const double wire_s = options_.link_bytes_per_s > 0 ? bytes.size() / options_.link_bytes_per_s : 0.0;
    *line_free_s = start + wire_s;
    queue->push_back({*line_free_s + f.latency_ms * 1e-3, std::move(bytes)});
  }
}

void SimRig::Receive(std::span<const uint8_t> bytes) {
  stats_.to_device_bytes += bytes.size();
  // Split the host's byte stream into frames at the delimiter so frame faults can act on whole frames.
  for (uint8_t b : bytes) {
    rx_partial_.push_back(b);
    if (b == proto::kDelimiter || rx_partial_.size() >= 2 * proto::kMaxEncodedFrame) {
      ++stats_.to_device_frames;
      Send(std::move(rx_partial_), &to_device_, &to_device_free_s_);
      rx_partial_.clear();
    }
  }
  DeliverToDevice();
}

void SimRig::DeliverToDevice() {
  while (!to_device_.empty() && to_device_.front().arrive_s <= now_s() + 1e-12) {
    firmware_.OnBytesReceived(fw::Link::kUsb, to_device_.front().bytes);
    to_device_.pop_front();
  }
  for (std::vector<uint8_t>& frame : hal_.TakeTransmitted()) {
    ++stats_.to_host_frames;
    Send(std::move(frame), &to_host_, &to_host_free_s_);
  }
}

void SimRig::Advance(double dt_s) {
  NACRE_CHECK_GE(dt_s, 0);
  tick_accum_s_ += dt_s;
  const bool held_at_start = hal_.HoldingForRender();
  int ticks = 0;
  while (tick_accum_s_ >= options_.tick_s * (1 - 1e-9)) {
    if (!held_at_start && hal_.HoldingForRender()) {
      // An exposure's render began during this step: the rest of the step is not taken (the server
      // slows time while the render runs), or the firmware would reach its spectrometer deadline.
      tick_accum_s_ = 0;
      break;
    }
    tick_accum_s_ -= options_.tick_s;
    ++ticks;
    hal_.Step(options_.tick_s);
    now_us_ = static_cast<uint64_t>(std::llround(hal_.now_s() * 1e6));
    DeliverToDevice();
    firmware_.Step(now_us_);
    DeliverToDevice();
    if (!disconnect_done_ && now_s() >= options_.faults.disconnect_at_s) {
      disconnect_done_ = true;
      disconnect_pending_ = true;
    }
    if (now_s() >= next_periodic_disconnect_s_) {
      next_periodic_disconnect_s_ += options_.faults.disconnect_every_s;
      disconnect_pending_ = true;
    }
  }
  if (ticks == 0 && held_at_start && hal_.HoldingForRender()) {
    // Simulated time stands still while a long render runs (sim/server.cpp), yet the rig must keep
    // answering the host's requests (a status poll, a heartbeat) or the host gives up on it: the link
    // carries frames at once and the firmware handles them at the same instant.
    for (InFlight& f : to_device_) f.arrive_s = std::min(f.arrive_s, now_s());
    DeliverToDevice();
    firmware_.Step(now_us_);
    DeliverToDevice();
    for (InFlight& f : to_host_) f.arrive_s = std::min(f.arrive_s, now_s());
  }
  while (!to_host_.empty() && to_host_.front().arrive_s <= now_s() + 1e-12) {
    stats_.to_host_bytes += to_host_.front().bytes.size();
    host_out_.insert(host_out_.end(), to_host_.front().bytes.begin(), to_host_.front().bytes.end());
    to_host_.pop_front();
  }
}

std::vector<uint8_t> SimRig::TakeOutput() {
  // Deliver what has already arrived (Advance(0) moves nothing else).
  Advance(0);
  std::vector<uint8_t> out;
  out.swap(host_out_);
  return out;
}

double SimRig::NextOutputInS() const {
  if (!host_out_.empty()) return 0;
  if (to_host_.empty()) return std::numeric_limits<double>::infinity();
  return std::max(0.0, to_host_.front().arrive_s - now_s());
}

bool SimRig::TakeDisconnect() {
  const bool d = disconnect_pending_;
  disconnect_pending_ = false;
  return d;
}

void SimRig::ResetLink() {
  rx_partial_.clear();
  to_device_.clear();
  to_host_.clear();
  host_out_.clear();
  hal_.TakeTransmitted();
}

}  // namespace nacre::sim
