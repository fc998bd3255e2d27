// The Firmware's measurements: the Measure (light or dark), SetShutter, SelectSlot and ReadSpectrum requests,
// and the stepping of a measurement (settle, integrate, read and sum each average, stream the spectrum,
// report).
#include <algorithm>

#include "firmware-host/firmware/firmware.h"
#include "firmware-host/firmware/firmware_internal.h"

namespace nacre::fw {

using internal::SaturatingU32;
using proto::ErrorCode;
using proto::FrameView;

// ---- Requests ------------------------------------------------------------------------------------------

size_t Firmware::OnSetShutter(const FrameView& f, const proto::SetShutterRequest& req) {
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  shutter_open_ = req.open;
  hal_.SetShutter(req.open);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnMeasure(const FrameView& f, const proto::MeasureRequest& req) {
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  if (req.integration_us < config_.min_integration_us || req.integration_us > config_.max_integration_us) {
    return Error(f, ErrorCode::kPayloadValue, 0);
  }
  const uint64_t sat = hal_.SaturationCounts();
  if (req.averages == 0 || req.averages > config_.max_averages || sat * req.averages > 0xFFFFFFFFull) {
    return Error(f, ErrorCode::kPayloadValue, 4);
  }
  if (faults_ & proto::fault::kSpectrometer) return Error(f, ErrorCode::kFaultActive, faults_);
  if (!req.dark) {
    const uint32_t blocking = faults_ & (proto::fault::kLampFailure | proto::fault::kOverTemperature);
    if (blocking != 0) return Error(f, ErrorCode::kFaultActive, blocking);
    if (lamp_state() != proto::LampState::kReady) {
      return Error(f, ErrorCode::kLampNotReady, static_cast<uint32_t>(lamp_state()));
    }
  }
  measuring_ = true;
  measure_ = req;
  measurement_id_ = next_measurement_id_++;
  exposures_done_ = 0;
  exposing_ = false;
  peak_counts_ = 0;
  last_measurement_ok_ = false;  // sum_ is about to hold a new measurement
  std::fill_n(sum_.begin(), pixel_count_, 0u);
  std::fill_n(saturated_.begin(), pixel_count_, false);
  measure_start_us_ = now_us_;
  shutter_before_ = shutter_open_;
  const bool want_open = !req.dark;
  settle_until_us_ = now_us_ + (want_open != shutter_open_ ? config_.shutter_settle_us : 0);
  shutter_open_ = want_open;
  hal_.SetShutter(want_open);
  const uint64_t expected =
      (settle_until_us_ - now_us_) + static_cast<uint64_t>(req.averages) * req.integration_us;
  return Respond(f, proto::MeasureAccepted{measurement_id_, SaturatingU32(expected)});
}

size_t Firmware::OnSelectSlot(const FrameView& f, const proto::SelectSlotRequest& req) {
  if (!hal_.HasSampleChanger()) return Error(f, ErrorCode::kUnsupported, 0);
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  if (!hal_.SelectSlot(req.slot)) return Error(f, ErrorCode::kUnsupported, 1);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnReadSpectrum(const FrameView& f, const proto::ReadSpectrumRequest& req) {
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  // Only the last measurement, and only once it has finished normally, is held.
  if (!last_measurement_ok_ || req.measurement_id != measurement_id_)
    return Error(f, ErrorCode::kPayloadValue, 0);
  if (static_cast<uint32_t>(req.first_pixel) + req.count > pixel_count_)
    return Error(f, ErrorCode::kPayloadValue, 4);
  proto::SpectrumChunkEvent chunk;
  chunk.measurement_id = measurement_id_;
  chunk.total_pixels = pixel_count_;
  chunk.first_pixel = req.first_pixel;
  chunk.count = req.count;
  std::copy_n(sum_.begin() + req.first_pixel, req.count, chunk.counts.begin());
  return Respond(f, chunk);
}

// ---- Stepping ------------------------------------------------------------------------------------------

void Firmware::StepMeasurement() {
  if (!measuring_ || now_us_ < settle_until_us_) return;
  if (!exposing_) {
    hal_.StartIntegration(measure_.integration_us);
    exposing_ = true;
    exposure_deadline_us_ = now_us_ + measure_.integration_us + config_.spectrometer_timeout_margin_us;
    return;
  }
  if (!hal_.IntegrationReady()) {
    if (now_us_ > exposure_deadline_us_) {
      RaiseFault(proto::fault::kSpectrometer, ErrorCode::kSpectrometerTimeout, proto::kNoAxis);
      FinishMeasurement(ErrorCode::kSpectrometerTimeout);
    }
    return;
  }
  hal_.ReadPixels(std::span<uint32_t>(read_.data(), pixel_count_));
  const uint32_t sat = hal_.SaturationCounts();
  for (size_t p = 0; p < pixel_count_; ++p) {
    const uint32_t v = std::min(read_[p], sat);
    sum_[p] += v;
    if (v >= sat) saturated_[p] = true;
    peak_counts_ = std::max(peak_counts_, v);
  }
  exposing_ = false;
  if (++exposures_done_ < measure_.averages) {
    hal_.StartIntegration(measure_.integration_us);
    exposing_ = true;
    exposure_deadline_us_ = now_us_ + measure_.integration_us + config_.spectrometer_timeout_margin_us;
    return;
  }
  // Done: shutter back as it was, stream the summed spectrum, then the summary.
  shutter_open_ = shutter_before_;
  hal_.SetShutter(shutter_before_);
  proto::SpectrumChunkEvent chunk;
  chunk.measurement_id = measurement_id_;
  chunk.total_pixels = pixel_count_;
  for (size_t first = 0; first < pixel_count_; first += proto::kMaxPixelsPerChunk) {
    const size_t n = std::min<size_t>(proto::kMaxPixelsPerChunk, pixel_count_ - first);
    chunk.first_pixel = static_cast<uint16_t>(first);
    chunk.count = static_cast<uint16_t>(n);
    std::copy_n(sum_.begin() + static_cast<std::ptrdiff_t>(first), n, chunk.counts.begin());
    SendEvent(chunk);
  }
  FinishMeasurement(ErrorCode::kOk);
}

void Firmware::FinishMeasurement(ErrorCode result) {
  measuring_ = false;
  last_measurement_ok_ = result == ErrorCode::kOk;
  exposing_ = false;
  if (result != ErrorCode::kOk) {
    shutter_open_ = false;
    hal_.SetShutter(false);
  }
  proto::MeasurementDoneEvent ev;
  ev.measurement_id = measurement_id_;
  ev.result = result;
  ev.dark = measure_.dark;
  ev.integration_us = measure_.integration_us;
  ev.averages = exposures_done_;
  ev.saturated_pixels =
      static_cast<uint16_t>(std::count(saturated_.begin(), saturated_.begin() + pixel_count_, true));
  ev.start_us = measure_start_us_ - start_us_;
  ev.end_us = now_us_ - start_us_;
  ev.peak_counts = peak_counts_;
  ev.spectrometer_temp_mc = hal_.ReadTemperatureMc(TemperatureSensor::kSpectrometer);
  SendEvent(ev);
}

}  // namespace nacre::fw
