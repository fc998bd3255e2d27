#include "drivers/rig.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "base/range.h"
#include "firmware-host/protocol/units.h"

namespace nacre::drivers {
namespace {

std::string Trimmed(const char* data, size_t n) {
  std::string s(data, n);
  const size_t end = s.find('\0');
  return end == std::string::npos ? s : s.substr(0, end);
}

// How long a dark spectrum stays valid (device uptime): the dark current follows the temperature.
constexpr double kDarkValidityS = 120;

// No limit on a value before Connect has read the rig's configuration (only finiteness is checked then).
constexpr double kHuge = std::numeric_limits<double>::max();

}  // namespace

Rig::Rig(Transport& transport, RigOptions options) : client_(transport, options.client), options_(options) {}

Status Rig::Connect() {
  NACRE_RETURN_IF_ERROR(client_.Connect());
  proto::IdentifyResponse id;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::IdentifyRequest{}, &id));
  if (id.protocol_version != proto::kProtocolVersion) {
    return Status::Error("rig speaks protocol version " + std::to_string(id.protocol_version) +
                         ", this host " + std::to_string(proto::kProtocolVersion));
  }
  info_.serial = Trimmed(id.serial.data(), id.serial.size());
  info_.model = Trimmed(id.model.data(), id.model.size());
  info_.fw_major = id.fw_major;
  info_.fw_minor = id.fw_minor;
  info_.fw_patch = id.fw_patch;
  info_.hw_revision = id.hw_revision;
  info_.protocol_version = id.protocol_version;
  info_.capabilities = id.capabilities;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::GetConfigRequest{}, &info_.config));
  configured_ = true;
  info_.wavelengths_nm.assign(id.pixel_count, 0);
  for (uint16_t first = 0; first < id.pixel_count;) {
    proto::GetWavelengthsRequest req;
    req.first_pixel = first;
    req.count =
        static_cast<uint16_t>(std::min<size_t>(proto::kMaxWavelengthsPerFrame, id.pixel_count - first));
    proto::WavelengthsResponse resp;
    NACRE_RETURN_IF_ERROR(client_.Call(req, &resp));
    if (resp.first_pixel != req.first_pixel || resp.count != req.count) {
      return Status::Error("GetWavelengths: asked pixels " + std::to_string(req.first_pixel) + "+" +
                           std::to_string(req.count) + ", got " + std::to_string(resp.first_pixel) + "+" +
                           std::to_string(resp.count));
    }
    for (size_t i = 0; i < resp.count; ++i)
      info_.wavelengths_nm[first + i] = proto::NmFromPm(resp.wavelength_pm[i]);
    first = static_cast<uint16_t>(first + resp.count);
  }
  if (options_.watchdog_ms > 0) NACRE_RETURN_IF_ERROR(SetWatchdog(options_.watchdog_ms));
  return Status::Ok();
}

Status Rig::SetWatchdog(uint32_t timeout_ms) {
  proto::AckResponse ack;
  return client_.Call(proto::SetWatchdogRequest{timeout_ms}, &ack);
}

StatusOr<double> Rig::MeasureClockRate(int wait_ms) {
  using Clock = std::chrono::steady_clock;
  NACRE_ASSIGN_OR_RETURN(proto::StatusResponse a, GetStatus());
  const Clock::time_point t0 = Clock::now();
  // Waiting through the client keeps dispatching whatever the rig sends meanwhile, and a status request
  // every millisecond keeps its watchdog fed: the rig's default 5 s pass in 5 ms of a rig simulated 1000x
  // faster, which this measurement is there to find out (it used to wait silently, and such a rig parked
  // and raised its watchdog fault before the scan had begun).
  StatusOr<proto::StatusResponse> b = a;
  for (Clock::time_point end = t0 + std::chrono::milliseconds(wait_ms); Clock::now() < end;) {
    NACRE_ASSIGN_OR_RETURN(std::optional<Event> e, client_.WaitEvent(1));
    if (e.has_value()) Dispatch(*e);
    b = GetStatus();
    if (!b.ok()) return b.status();
  }
  b = GetStatus();
  if (!b.ok()) return b.status();
  const double host_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!(host_s > 0) || b->uptime_us < a.uptime_us) return Status::Error("the rig's clock did not advance");
  // The two polls' own round trips are inside host_s too; at a 200 ms wait they are a few per cent.
  return static_cast<double>(b->uptime_us - a.uptime_us) * 1e-6 / host_s;
}

void Rig::Dispatch(const Event& e) {
  if (e.type == proto::MessageType::kFault) {
    proto::FaultEvent f;
    if (proto::DecodePayload(std::span<const uint8_t>(e.payload), &f) == proto::ErrorCode::kOk) {
      fault_events_.push_back(f);
    }
  }
}

std::vector<proto::FaultEvent> Rig::TakeFaultEvents() {
  std::vector<proto::FaultEvent> out;
  out.swap(fault_events_);
  return out;
}

StatusOr<proto::StatusResponse> Rig::GetStatus() {
  proto::StatusResponse s;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::GetStatusRequest{}, &s));
  return s;
}

StatusOr<uint32_t> Rig::ClearFaults(uint32_t mask) {
  proto::ClearFaultsResponse r;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::ClearFaultsRequest{mask}, &r));
  return r.remaining;
}

Status Rig::WaitMotion(uint32_t motion_id, double budget_s, const proto::Pose* target, const char* what) {
  double waited_s = 0;
  int polls = 0;
  while (waited_s <= budget_s) {
    NACRE_ASSIGN_OR_RETURN(std::optional<Event> e, client_.WaitEvent(options_.poll_ms));
    if (!e.has_value()) {
      waited_s += options_.poll_ms * 1e-3;
      // Heartbeat and fallback: if the MotionDone event was lost, the status shows the axes at rest at the
      // target. The motion is active from its acceptance until MotionDone goes out, and this GetStatus was
      // sent after the acceptance arrived, so that answer means done. (It used to need a gap in the event
      // counter as well; a MotionDone lost with no event after it left no gap, and the move failed after
      // its whole time budget: a soak under 1 % dropped frames met it at the white reference.)
      if (++polls % 5 == 0) {
        NACRE_ASSIGN_OR_RETURN(proto::StatusResponse s, GetStatus());
        if (s.faults & proto::fault::kMotionBlocking) {
          return Status::Error(std::string(what) + " failed: fault " + DescribeFaults(s.faults));
        }
        if (s.motion_state == proto::MotionState::kIdle && s.moving_mask == 0 &&
            (target == nullptr ? s.homed_mask == proto::kAllAxesMask : s.position == *target)) {
          return Status::Ok();  // done; its event was lost on the link
        }
      }
      continue;
    }
    const Event& ev = *e;
    Dispatch(ev);
    if (ev.type != proto::MessageType::kMotionDone) continue;
    proto::MotionDoneEvent done;
    if (proto::DecodePayload(std::span<const uint8_t>(ev.payload), &done) != proto::ErrorCode::kOk) continue;
    if (done.motion_id != motion_id) continue;
    if (done.result != proto::ErrorCode::kOk) {
      std::string msg = std::string(what) + " ended with " + std::string(proto::ToString(done.result));
      StatusOr<proto::StatusResponse> s = GetStatus();
      if (s.ok() && s->faults) msg += " (faults: " + DescribeFaults(s->faults) + ")";
      return Status::Error(msg);
    }
    return Status::Ok();
  }
  return Status::Error(std::string(what) + ": no MotionDone within " + std::to_string(budget_s) + " s");
}

Status Rig::Home() {
  proto::MotionAccepted acc;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::HomeRequest{proto::kAllAxesMask}, &acc));
  return WaitMotion(acc.motion_id, options_.home_timeout_s, nullptr, "Home");
}

Status Rig::MoveDirect(const proto::Pose& target) {
  proto::MoveToRequest req;
  req.target = target;
  proto::MotionAccepted acc;
  NACRE_RETURN_IF_ERROR(client_.Call(req, &acc));
  return WaitMotion(acc.motion_id, proto::SecondsFromUs(acc.expected_duration_us) + options_.motion_margin_s,
                    &req.target, "MoveTo");
}

Status Rig::CheckTarget(const Geometry& g) const {
  const std::array<double, proto::kAxisCount> deg = {g.in.theta_deg, g.in.phi_deg, g.out.theta_deg,
                                                     g.out.phi_deg};
  const std::array<const char*, proto::kAxisCount> names = {"theta_i", "phi_i", "theta_o", "phi_o"};
  for (size_t k = 0; k < deg.size(); ++k) {
    const proto::AxisConfig& a = info_.config.axes[k];
    const double lo = configured_ ? proto::DegFromMdeg(a.min_mdeg) : -kHuge;
    const double hi = configured_ ? proto::DegFromMdeg(a.max_mdeg) : kHuge;
    NACRE_RETURN_IF_ERROR(CheckInRange(deg[k], lo, hi, names[k], " degrees (the rig's travel)"));
  }
  return Status::Ok();
}

Status Rig::CheckMeasure(double integration_ms, int averages) const {
  const proto::ConfigResponse& c = info_.config;
  NACRE_RETURN_IF_ERROR(CheckInRange(integration_ms, configured_ ? c.min_integration_us * 1e-3 : 0,
                                     configured_ ? c.max_integration_us * 1e-3 : kHuge, "integration time",
                                     " ms (the rig's range)"));
  NACRE_RETURN_IF_ERROR(
      CheckInRange(averages, 1, configured_ ? c.max_averages : 65535, "averages", " (the rig's range)"));
  return Status::Ok();
}

Status Rig::MoveTo(const Geometry& g) {
  NACRE_RETURN_IF_ERROR(CheckTarget(g));
  const proto::Pose target =
      proto::Pose::FromDeg(g.in.theta_deg, g.in.phi_deg, g.out.theta_deg, g.out.phi_deg);
  Status direct = MoveDirect(target);
  if (!direct.ok() && client_.last_device_error().code == proto::ErrorCode::kForbiddenZone) {
    // The straight joint-space path crosses the source/detector collision zone: go round it with the
    // detector at the pole (theta_o = 0), where it clears any source more than the zone away from the pole.
    NACRE_ASSIGN_OR_RETURN(proto::StatusResponse s, GetStatus());
    proto::Pose up = s.position;
    up[proto::Axis::kDetectorZenith] = 0;
    proto::Pose over = target;
    over[proto::Axis::kDetectorZenith] = 0;
    Status leg = MoveDirect(up);
    if (leg.ok()) leg = MoveDirect(over);
    if (leg.ok()) leg = MoveDirect(target);
    if (!leg.ok() && client_.last_device_error().code == proto::ErrorCode::kForbiddenZone) {
      // A detector that must pass the source in its plane: reach the target zenith on the opposite azimuth,
      // then swing round at that zenith.
      proto::Pose opposite = target;
      const int32_t phi = target[proto::Axis::kDetectorAzimuth];
      opposite[proto::Axis::kDetectorAzimuth] = phi > 0 ? phi - 180000 : phi + 180000;
      leg = MoveDirect(opposite);
      if (leg.ok()) leg = MoveDirect(target);
    }
    if (!leg.ok()) return Status::Error(direct.message() + "; the detours failed too: " + leg.message());
    direct = leg;
  }
  NACRE_RETURN_IF_ERROR(direct);
  commanded_ = g;
  return Status::Ok();
}

Status Rig::Abort() {
  proto::AckResponse ack;
  return client_.Call(proto::AbortRequest{}, &ack);
}

Status Rig::SelectSlot(proto::SampleSlot slot) {
  proto::AckResponse ack;
  return client_.Call(proto::SelectSlotRequest{slot}, &ack);
}

Status Rig::RecoverMissing(uint32_t measurement_id, SpectrumAssembler* assembler) {
  if ((info_.capabilities & proto::kCapReadSpectrum) == 0) {
    return Status::Error("measurement " + std::to_string(measurement_id) + " incomplete: " +
                         assembler->MissingDescription() + " and the rig cannot re-read spectra");
  }
  // Short answers are more likely to cross a noisy link whole. With no chunk received at all the
  // assembler does not know the pixel count yet: take it from the rig's configuration.
  constexpr size_t kPiece = 64;
  std::vector<std::pair<uint16_t, uint16_t>> ranges = assembler->MissingRanges(kPiece);
  if (assembler->total_pixels() == 0) {
    for (size_t first = 0; first < info_.wavelengths_nm.size(); first += kPiece)
      ranges.emplace_back(static_cast<uint16_t>(first),
                          static_cast<uint16_t>(std::min(kPiece, info_.wavelengths_nm.size() - first)));
  }
  for (const auto& [first, count] : ranges) {
    proto::ReadSpectrumRequest req;
    req.measurement_id = measurement_id;
    req.first_pixel = first;
    req.count = count;
    proto::SpectrumChunkEvent chunk;
    NACRE_RETURN_IF_ERROR(client_.Call(req, &chunk));
    bool used = false;
    NACRE_RETURN_IF_ERROR(assembler->Add(chunk, &used));
    if (!used)
      return Status::Error("ReadSpectrum answered for measurement " + std::to_string(chunk.measurement_id));
  }
  return assembler->Complete() ? Status::Ok() : Status::Error(assembler->MissingDescription());
}

Status Rig::SetShutter(bool open) {
  proto::AckResponse ack;
  return client_.Call(proto::SetShutterRequest{open}, &ack);
}

Status Rig::SetLamp(bool on, bool wait_until_ready) {
  proto::AckResponse ack;
  NACRE_RETURN_IF_ERROR(client_.Call(proto::SetLampRequest{on}, &ack));
  if (!on || !wait_until_ready) return Status::Ok();
  double waited_s = 0;
  while (waited_s <= options_.lamp_timeout_s) {
    NACRE_ASSIGN_OR_RETURN(proto::StatusResponse s, GetStatus());
    if (s.lamp_state == proto::LampState::kReady &&
        s.lamp_on_ms >= info_.config.lamp_warmup_ms + static_cast<uint32_t>(options_.lamp_settle_s * 1e3)) {
      return Status::Ok();
    }
    if (s.lamp_state == proto::LampState::kFailed || (s.faults & proto::fault::kLampFailure)) {
      return Status::Error("lamp failed (faults: " + DescribeFaults(s.faults) + ")");
    }
    if (s.lamp_state == proto::LampState::kOff) {
      return Status::Error("lamp is off after SetLamp(on) (faults: " + DescribeFaults(s.faults) + ")");
    }
    NACRE_ASSIGN_OR_RETURN(std::optional<Event> e, client_.WaitEvent(options_.poll_ms * 10));
    if (e.has_value()) {
      Dispatch(*e);
    } else {
      waited_s += options_.poll_ms * 10e-3;
    }
  }
  return Status::Error("lamp not ready after " + std::to_string(options_.lamp_timeout_s) + " s");
}

StatusOr<Spectrum> Rig::MeasureOnce(double integration_ms, int averages, bool dark) {
  proto::MeasureRequest req;
  req.integration_us = proto::UsFromSeconds(integration_ms * 1e-3);
  req.averages = static_cast<uint16_t>(averages);
  req.dark = dark;
  proto::MeasureAccepted acc;
  NACRE_RETURN_IF_ERROR(client_.Call(req, &acc));
  SpectrumAssembler assembler(acc.measurement_id);
  auto Finish = [&](const proto::MeasurementDoneEvent& done) { return FinishSpectrum(assembler, done); };
  double budget_s = proto::SecondsFromUs(acc.expected_duration_us) * 1.5 + 2.0;
  double waited_s = 0;
  int polls = 0;
  while (waited_s <= budget_s) {
    NACRE_ASSIGN_OR_RETURN(std::optional<Event> e, client_.WaitEvent(options_.poll_ms));
    if (!e.has_value()) {
      waited_s += options_.poll_ms * 1e-3;
      if (++polls % 5 == 0) {
        StatusOr<proto::StatusResponse> s = GetStatus();  // heartbeat
        if (!s.ok()) return s.status();
        if (s->measurement_state == proto::MeasurementState::kIntegrating && waited_s + 1.0 > budget_s) {
          budget_s = std::max(budget_s, std::min(options_.measure_busy_timeout_s, waited_s + 1.0));
        }
        if (s->measurement_state == proto::MeasurementState::kIdle) {
          // The device has finished but MeasurementDone was lost on the link. The firmware is measuring
          // from the moment it accepts until it sends MeasurementDone, and this GetStatus was sent after
          // the acceptance arrived, so an idle answer means finished; the event went out before the
          // answer, and every transport keeps the order of bytes, so it is lost, not late. (Were it only
          // late, the re-read below still returns this measurement's spectrum, by its id, and the late
          // event is ignored as another measurement's.) The host used to wait out the expected duration
          // plus a second of its own time here: a second of wall time per lost event, 1000 s of a rig
          // simulated at --speedup 1000. Where the rig can re-read
          // its last spectrum, do so (it refuses if the measurement did not end normally); the summary
          // fields are then what was requested, and saturation is judged from the counts.
          const Status fetched = RecoverMissing(acc.measurement_id, &assembler);
          if (!fetched.ok()) {
            return Status::Error("measurement " + std::to_string(acc.measurement_id) +
                                 ": the device finished but its result was lost on the link (" +
                                 fetched.message() + ")");
          }
          proto::MeasurementDoneEvent done;
          done.measurement_id = acc.measurement_id;
          done.dark = dark;
          done.integration_us = req.integration_us;
          done.averages = req.averages;
          const double sat = static_cast<double>(info_.config.saturation_counts) * req.averages;
          for (uint32_t c : assembler.counts()) done.saturated_pixels += c >= 0.95 * sat ? 1 : 0;
          done.spectrometer_temp_mc =
              s->temperature_mc[static_cast<size_t>(proto::TemperatureSensor::kSpectrometer)];
          return Finish(done);
        }
      }
      continue;
    }
    const Event& ev = *e;
    Dispatch(ev);
    if (ev.type == proto::MessageType::kSpectrumChunk) {
      proto::SpectrumChunkEvent chunk;
      if (proto::DecodePayload(std::span<const uint8_t>(ev.payload), &chunk) != proto::ErrorCode::kOk)
        continue;
      bool used = false;
      NACRE_RETURN_IF_ERROR(assembler.Add(chunk, &used));
      continue;
    }
    if (ev.type != proto::MessageType::kMeasurementDone) continue;
    proto::MeasurementDoneEvent done;
    if (proto::DecodePayload(std::span<const uint8_t>(ev.payload), &done) != proto::ErrorCode::kOk) continue;
    if (done.measurement_id != acc.measurement_id) continue;
    if (done.result != proto::ErrorCode::kOk) {
      std::string msg = "measurement ended with " + std::string(proto::ToString(done.result));
      StatusOr<proto::StatusResponse> s = GetStatus();
      if (s.ok() && s->faults) msg += " (faults: " + DescribeFaults(s->faults) + ")";
      return Status::Error(msg);
    }
    if (!assembler.Complete()) {
      const std::string missing = assembler.MissingDescription();
      const Status fetched = RecoverMissing(acc.measurement_id, &assembler);
      if (!fetched.ok()) {
        return Status::Error("measurement " + std::to_string(acc.measurement_id) + " incomplete: " + missing +
                             "; re-reading: " + fetched.message());
      }
    }
    return Finish(done);
  }
  return Status::Error("measurement " + std::to_string(acc.measurement_id) + ": no result within " +
                       std::to_string(budget_s) + " s (" + assembler.MissingDescription() + ")");
}

// The spectrum from a complete assembler and its MeasurementDone (see MeasureOnce).
StatusOr<Spectrum> Rig::FinishSpectrum(const SpectrumAssembler& assembler,
                                       const proto::MeasurementDoneEvent& done) const {
  if (assembler.counts().size() != info_.wavelengths_nm.size()) {
    return Status::Error("spectrum has " + std::to_string(assembler.counts().size()) +
                         " pixels, the rig reported " + std::to_string(info_.wavelengths_nm.size()));
  }
  Spectrum sp;
  sp.wavelengths_nm = info_.wavelengths_nm;
  sp.counts.resize(assembler.counts().size());
  const double n_avg = std::max<int>(1, done.averages);
  for (size_t p = 0; p < sp.counts.size(); ++p) sp.counts[p] = assembler.counts()[p] / n_avg;
  sp.integration_ms = done.integration_us * 1e-3;
  sp.averages = done.averages;
  sp.dark = done.dark;
  sp.saturated_pixels = done.saturated_pixels;
  sp.spectrometer_temp_c = proto::CelsiusFromMilliCelsius(done.spectrometer_temp_mc);
  sp.start_s = proto::SecondsFromUs(done.start_us);
  sp.end_s = proto::SecondsFromUs(done.end_us);
  sp.geometry = commanded_;
  return sp;
}

StatusOr<Spectrum> Rig::Measure(double integration_ms, int averages, bool dark) {
  NACRE_RETURN_IF_ERROR(CheckMeasure(integration_ms, averages));
  Status last;
  for (int attempt = 0; attempt < options_.measure_attempts; ++attempt) {
    StatusOr<Spectrum> s = MeasureOnce(integration_ms, averages, dark);
    if (s.ok()) return s;
    last = s.status();
    // Only a result lost on the link is worth repeating; a device error or fault is final.
    if (last.message().find("incomplete") == std::string::npos &&
        last.message().find("lost") == std::string::npos &&
        last.message().find("no result") == std::string::npos) {
      return last;
    }
  }
  return Status::Error(last.message() + " (after " + std::to_string(options_.measure_attempts) +
                       " attempts)");
}

StatusOr<Spectrum> Rig::DarkFor(double integration_ms, int averages) {
  const auto key = std::make_pair(proto::UsFromSeconds(integration_ms * 1e-3), averages);
  auto it = dark_cache_.find(key);
  if (it != dark_cache_.end()) {
    NACRE_ASSIGN_OR_RETURN(proto::StatusResponse s, GetStatus());
    if (proto::SecondsFromUs(s.uptime_us) - it->second.end_s < kDarkValidityS) return it->second;
  }
  NACRE_ASSIGN_OR_RETURN(Spectrum d, Measure(integration_ms, averages, true));
  // Darks past their validity are dropped here, or the cache would keep one (about 10 kB) per integration
  // time ever used: the automatic exposure picks a new time for nearly every geometry.
  std::erase_if(dark_cache_, [&](const auto& e) { return d.end_s - e.second.end_s >= kDarkValidityS; });
  dark_cache_[key] = d;
  return d;
}

double Rig::CountsVariance(double mean_counts, int averages) const {
  const NoiseCalibration& c = options_.noise;
  const double e = std::max(0.0, (mean_counts - c.bias_counts) * c.gain_e_per_count);
  const double per_scan =
      (e + c.read_noise_e * c.read_noise_e) / (c.gain_e_per_count * c.gain_e_per_count) + 1.0 / 12;
  return per_scan / std::max(1, averages);
}

StatusOr<std::pair<Spectrum, Spectrum>> Rig::MeasureWithDark(const MeasureSettings& settings,
                                                             const std::string& what) {
  double t = settings.integration_ms;
  for (int step = 0;; ++step) {
    NACRE_ASSIGN_OR_RETURN(Spectrum s, Measure(t, settings.averages));
    if (s.saturated_pixels > 0 && settings.autorange && step < options_.autorange_steps &&
        t / 2 >= info_.config.min_integration_us * 1e-3) {
      t /= 2;
      continue;
    }
    if (s.saturated_pixels > 0) {
      return Status::Error(what + " saturates " + std::to_string(s.saturated_pixels) + " pixels at " +
                           std::to_string(t) + " ms, the shortest integration allowed");
    }
    NACRE_ASSIGN_OR_RETURN(Spectrum d, DarkFor(t, settings.averages));
    return std::make_pair(std::move(s), std::move(d));
  }
}

StatusOr<WhiteReference> Rig::TakeWhiteReference(const Geometry& g, const MeasureSettings& settings,
                                                 const std::vector<double>& tile_reflectance) {
  NACRE_RETURN_IF_ERROR(MoveTo(g));
  NACRE_ASSIGN_OR_RETURN(auto wd, MeasureWithDark(settings, "white reference"));
  WhiteReference ref;
  ref.white = wd.first;
  ref.dark = wd.second;
  const size_t n = ref.white.counts.size();
  if (tile_reflectance.size() != 1 && tile_reflectance.size() != n) {
    return Status::Error("tile reflectance has " + std::to_string(tile_reflectance.size()) +
                         " values; expected 1 or one per pixel (" + std::to_string(n) + ")");
  }
  for (size_t p = 0; p < n; ++p) {
    ref.tile_f.push_back((tile_reflectance.size() == 1 ? tile_reflectance[0] : tile_reflectance[p]) / kPi);
  }
  return ref;
}

StatusOr<BrdfMeasurement> Rig::Correct(const Spectrum& s, const Spectrum& d, const WhiteReference& w) const {
  const size_t n = s.counts.size();
  if (d.counts.size() != n || w.white.counts.size() != n || w.dark.counts.size() != n ||
      w.tile_f.size() != n) {
    return Status::Error("sample, dark and white spectra have different pixel counts");
  }
  if (std::abs(d.integration_ms - s.integration_ms) > 1e-6) {
    return Status::Error("dark taken at " + std::to_string(d.integration_ms) + " ms, sample at " +
                         std::to_string(s.integration_ms) + " ms");
  }
  const double cos_o = std::cos(Radians(s.geometry.out.theta_deg));
  const double cos_w = std::cos(Radians(w.white.geometry.out.theta_deg));
  if (!(cos_o > 1e-3))
    return Status::Error("detector at the horizon: cos(theta_o) = " + std::to_string(cos_o));
  const double scale = cos_w / cos_o * (w.white.integration_ms / s.integration_ms);
  BrdfMeasurement m;
  m.geometry = s.geometry;
  m.wavelengths_nm = s.wavelengths_nm;
  m.integration_ms = s.integration_ms;
  m.averages = s.averages;
  m.f.resize(n);
  m.u.resize(n);
  for (size_t p = 0; p < n; ++p) {
    const double num = s.counts[p] - d.counts[p];
    const double den = w.white.counts[p] - w.dark.counts[p];
    const double var_num = CountsVariance(s.counts[p], s.averages) + CountsVariance(d.counts[p], d.averages);
    const double var_den = CountsVariance(w.white.counts[p], w.white.averages) +
                           CountsVariance(w.dark.counts[p], w.dark.averages);
    if (!(den > 0)) {
      m.f[p] = 0;
      m.u[p] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double k = w.tile_f[p] * scale;
    m.f[p] = num / den * k;
    // First-order propagation: u^2 = k^2 (var_num / den^2 + num^2 var_den / den^4).
    m.u[p] = k * std::sqrt(var_num / (den * den) + num * num * var_den / (den * den * den * den));
  }
  return m;
}

StatusOr<BrdfMeasurement> Rig::MeasureBrdf(const Geometry& g, const WhiteReference& white,
                                           const MeasureSettings& settings) {
  NACRE_RETURN_IF_ERROR(MoveTo(g));
  NACRE_ASSIGN_OR_RETURN(auto sd, MeasureWithDark(settings, "sample"));
  return Correct(sd.first, sd.second, white);
}

}  // namespace nacre::drivers
