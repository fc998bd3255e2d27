#include "drivers/client.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

namespace nacre::drivers {
namespace {

std::string Hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%04x", v);
  return buf;
}

}  // namespace

std::string DescribeFaults(uint32_t faults) {
  if (faults == 0) return "none";
  std::string s;
  auto add = [&](const std::string& name) { s += (s.empty() ? "" : ", ") + name; };
  for (int a = 0; a < proto::kAxisCount; ++a) {
    if (faults & proto::fault::StallAxis(a))
      add("stall(" + std::string(proto::ToString(static_cast<proto::Axis>(a))) + ")");
    if (faults & proto::fault::LimitAxis(a))
      add("limit_switch(" + std::string(proto::ToString(static_cast<proto::Axis>(a))) + ")");
  }
  if (faults & proto::fault::kLampFailure) add("lamp_failure");
  if (faults & proto::fault::kOverTemperature) add("over_temperature");
  if (faults & proto::fault::kWatchdog) add("watchdog");
  if (faults & proto::fault::kHomingFailed) add("homing_failed");
  if (faults & proto::fault::kSpectrometer) add("spectrometer");
  if (faults & proto::fault::kParkBlocked) add("park_blocked");
  if (faults & proto::fault::kFollowingError) add("following_error");
  if (faults & ~proto::fault::kAll) add("unknown bits " + Hex(faults & ~proto::fault::kAll));
  return s;
}

std::string DescribeError(proto::MessageType request, const proto::ErrorResponse& e) {
  std::string s =
      std::string(proto::ToString(request)) + " refused by the rig: " + std::string(proto::ToString(e.code));
  switch (e.code) {
    case proto::ErrorCode::kOutOfLimits:
      if (e.detail < static_cast<uint32_t>(proto::kAxisCount)) {
        s += " (axis " + std::to_string(e.detail) + ": " +
             std::string(proto::ToString(static_cast<proto::Axis>(e.detail))) + ")";
      }
      break;
    case proto::ErrorCode::kForbiddenZone:
      s += " (the path enters the source/detector collision zone at " + std::to_string(e.detail / 10000.0) +
           " % of its length)";
      break;
    case proto::ErrorCode::kFaultActive:
      s += " (active faults: " + DescribeFaults(e.detail) + ")";
      break;
    case proto::ErrorCode::kPayloadValue:
      s += " (field " + std::to_string(e.detail) + ")";
      break;
    case proto::ErrorCode::kBusy:
      s += e.detail == proto::kBusyMotion        ? " (a motion is in progress)"
           : e.detail == proto::kBusyMeasurement ? " (a measurement is in progress)"
           : e.detail == proto::kBusyLinkInUse ? " (another host is connected to the rig; one host at a time)"
                                               : " (detail " + std::to_string(e.detail) + ")";
      break;
    default:
      if (e.detail != 0) s += " (detail " + std::to_string(e.detail) + ")";
  }
  return s;
}

ProtocolClient::ProtocolClient(Transport& transport, ClientOptions options)
    : transport_(transport), options_(options) {
  next_seq_ = options_.initial_seq;
  while (next_seq_ == 0) next_seq_ = static_cast<uint16_t>(std::random_device{}());
}

Status ProtocolClient::Connect() {
  if (!transport_.is_connected()) NACRE_RETURN_IF_ERROR(transport_.Open());
  decoder_.Reset();
  const uint8_t flush = proto::kDelimiter;
  ++stats_.bytes_out;
  return transport_.Write(std::span<const uint8_t>(&flush, 1), options_.response_timeout_ms);
}

Status ProtocolClient::Reconnect() {
  Status last = Status::Error("not attempted");
  const auto start = std::chrono::steady_clock::now();
  int delay_ms = std::max(1, options_.reconnect_delay_ms);
  int tries = 0;
  int64_t elapsed_ms = 0;
  while (true) {
    transport_.Close();
    last = Connect();
    ++tries;
    if (last.ok()) {
      ++stats_.reconnects;
      return last;
    }
    elapsed_ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start)
            .count();
    if (tries >= options_.reconnect_attempts && elapsed_ms >= options_.reconnect_window_ms) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    delay_ms = std::min(2 * delay_ms, std::max(500, options_.reconnect_delay_ms));
  }
  return Status::Error(transport_.name() + ": link lost and " + std::to_string(tries) +
                       " reconnect attempts over " + std::to_string(elapsed_ms) + " ms failed (" +
                       last.message() + ")");
}

StatusOr<bool> ProtocolClient::Pump(int timeout_ms, std::optional<uint16_t> want_seq, uint8_t want_type,
                                    std::vector<uint8_t>* body, bool stop_on_event) {
  std::array<uint8_t, 2048> buf;
  int64_t remaining_us = static_cast<int64_t>(std::max(0, timeout_ms)) * 1000;
  bool answered = false;
  while (true) {
    const int64_t t0 = SteadyNowUs();
    NACRE_ASSIGN_OR_RETURN(size_t n, transport_.Read(buf, static_cast<int>((remaining_us + 999) / 1000)));
    // A Read that returned nothing waited its whole timeout (in the transport's time, which for the
    // in-process simulator is simulated time); otherwise charge the wall-clock time it took.
    if (n == 0) return answered;
    remaining_us -= std::max<int64_t>(SteadyNowUs() - t0, 0);
    stats_.bytes_in += n;
    proto::FrameDecoder::Result result;
    size_t events_before = events_.size();
    for (size_t i = 0; i < n; ++i) {
      if (!decoder_.Push(buf[i], &result)) continue;
      if (result.error != proto::ErrorCode::kOk) {
        ++stats_.bad_frames;
        continue;
      }
      const proto::FrameHeader& h = result.frame.header;
      if (h.flags & proto::kFlagEvent) {
        if (!proto::IsKnownMessageType(h.type)) {
          ++stats_.unexpected;
          continue;
        }
        if (last_event_seq_ && static_cast<uint16_t>(*last_event_seq_ + 1) != h.seq) {
          stats_.lost_events += static_cast<uint16_t>(h.seq - *last_event_seq_ - 1);
        }
        last_event_seq_ = h.seq;
        ++stats_.events;
        events_.push_back(
            Event{static_cast<proto::MessageType>(h.type), h.seq,
                  std::vector<uint8_t>(result.frame.payload.begin(), result.frame.payload.end())});
        continue;
      }
      if (h.flags & proto::kFlagResponse) {
        const bool is_error = h.type == static_cast<uint8_t>(proto::MessageType::kError);
        if (want_seq && h.seq == *want_seq && !answered && (h.type == want_type || is_error)) {
          body->assign(result.frame.payload.begin(), result.frame.payload.end());
          error_response_ = is_error;
          answered = true;
        } else {
          ++stats_.stale_responses;  // e.g. the late answer to an attempt we already retried
        }
        continue;
      }
      ++stats_.unexpected;
    }
    if (answered) return true;
    if (stop_on_event && events_.size() > events_before) return false;
    if (remaining_us <= 0) return false;
  }
}

Status ProtocolClient::Transact(proto::MessageType type, std::span<const uint8_t> payload,
                                std::vector<uint8_t>* body) {
  std::array<uint8_t, proto::kMaxEncodedFrame> frame;
  const uint16_t seq = next_seq_++;
  const size_t n = proto::EncodeFrame(proto::FrameHeader{static_cast<uint8_t>(type), 0, seq}, payload, frame);
  if (n == 0) return Status::Error(std::string(proto::ToString(type)) + ": request too large to frame");
  ++stats_.requests;
  int reconnects = 0;
  int timeout_ms = FirstAttemptTimeoutMs();
  for (int attempt = 0; attempt < options_.attempts; ++attempt) {
    if (attempt > 0) {
      ++stats_.retries;
      timeout_ms = std::min(2 * timeout_ms, options_.response_timeout_ms);
    }
    if (!transport_.is_connected()) {
      if (++reconnects > options_.reconnect_attempts) break;
      NACRE_RETURN_IF_ERROR(Reconnect());
    }
    // The same bytes every attempt: same seq and CRC, so the device recognises a retry.
    Status w = transport_.Write(std::span<const uint8_t>(frame.data(), n), options_.response_timeout_ms);
    if (!w.ok()) {
      if (!transport_.is_connected()) continue;  // reconnect and resend
      return w;
    }
    stats_.bytes_out += n;
    const int64_t sent_us = transport_.NowUs();
    StatusOr<bool> got = Pump(timeout_ms, seq, static_cast<uint8_t>(type), body, false);
    if (!got.ok()) {
      if (!transport_.is_connected()) continue;
      return got.status();
    }
    if (*got) {
      if (attempt == 0) AddRoundTrip(transport_.NowUs() - sent_us);
      if (error_response_) {
        proto::ErrorResponse e;
        if (proto::DecodePayload(std::span<const uint8_t>(*body), &e) != proto::ErrorCode::kOk) {
          return Status::Error(std::string(proto::ToString(type)) + ": malformed Error response");
        }
        last_error_ = {e.code, e.detail};
        return Status::Error(DescribeError(type, e));
      }
      last_error_ = {};
      return Status::Ok();
    }
    ++stats_.timeouts;
  }
  return Status::Error(std::string(proto::ToString(type)) + " (seq " + std::to_string(seq) +
                       "): no valid response from " + transport_.name() + " after " +
                       std::to_string(options_.attempts) + " attempts (the last waited " +
                       std::to_string(timeout_ms) + " ms)");
}

int ProtocolClient::FirstAttemptTimeoutMs() const {
  const int hi = std::max(1, options_.response_timeout_ms);
  const int lo = std::clamp(options_.min_response_timeout_ms, 1, hi);
  if (!have_rtt_) return hi;
  const double rto_us = srtt_us_ + std::max(4 * rttvar_us_, lo * 500.0);
  return std::clamp(static_cast<int>(std::ceil(rto_us / 1000)), lo, hi);
}

void ProtocolClient::AddRoundTrip(int64_t rtt_us) {
  const double r = static_cast<double>(std::max<int64_t>(rtt_us, 0));
  if (!have_rtt_) {
    srtt_us_ = r;
    rttvar_us_ = r / 2;
    have_rtt_ = true;
  } else {
    rttvar_us_ = 0.75 * rttvar_us_ + 0.25 * std::abs(srtt_us_ - r);
    srtt_us_ = 0.875 * srtt_us_ + 0.125 * r;
  }
  stats_.srtt_ms = srtt_us_ * 1e-3;
  stats_.rttvar_ms = rttvar_us_ * 1e-3;
  stats_.timeout_ms = FirstAttemptTimeoutMs();
}

StatusOr<std::optional<Event>> ProtocolClient::WaitEvent(int timeout_ms) {
  if (events_.empty()) {
    if (!transport_.is_connected()) NACRE_RETURN_IF_ERROR(Reconnect());
    std::vector<uint8_t> unused;
    StatusOr<bool> r = Pump(timeout_ms, std::nullopt, 0, &unused, true);
    if (!r.ok()) {
      if (transport_.is_connected()) return r.status();
      NACRE_RETURN_IF_ERROR(Reconnect());
    }
  }
  if (events_.empty()) return std::optional<Event>();
  Event e = std::move(events_.front());
  events_.pop_front();
  return std::optional<Event>(std::move(e));
}

Status ProtocolClient::Poll() {
  std::vector<uint8_t> unused;
  StatusOr<bool> r = Pump(0, std::nullopt, 0, &unused, false);
  return r.ok() ? Status::Ok() : r.status();
}

// ---------------------------------------------------------------------------------------------------------
// SpectrumAssembler

Status SpectrumAssembler::Add(const proto::SpectrumChunkEvent& chunk, bool* used) {
  *used = false;
  if (chunk.measurement_id != id_) return Status::Ok();
  if (chunk.total_pixels == 0) return Status::Error("spectrum chunk with total_pixels = 0");
  if (total_ == 0) {
    total_ = chunk.total_pixels;
    counts_.assign(total_, 0);
    have_.assign(total_, false);
  } else if (chunk.total_pixels != total_) {
    return Status::Error("spectrum chunk says " + std::to_string(chunk.total_pixels) +
                         " pixels, earlier ones " + std::to_string(total_));
  }
  if (static_cast<size_t>(chunk.first_pixel) + chunk.count > total_) {
    return Status::Error("spectrum chunk pixels " + std::to_string(chunk.first_pixel) + "+" +
                         std::to_string(chunk.count) + " run past the " + std::to_string(total_) + " pixels");
  }
  for (size_t i = 0; i < chunk.count; ++i) {
    const size_t p = chunk.first_pixel + i;
    if (have_[p]) {
      if (counts_[p] != chunk.counts[i]) {
        return Status::Error("spectrum chunk contradicts an earlier one at pixel " + std::to_string(p));
      }
      continue;
    }
    have_[p] = true;
    counts_[p] = chunk.counts[i];
    ++received_;
  }
  *used = true;
  return Status::Ok();
}

std::vector<std::pair<uint16_t, uint16_t>> SpectrumAssembler::MissingRanges(size_t max_count) const {
  std::vector<std::pair<uint16_t, uint16_t>> out;
  size_t p = 0;
  while (p < total_) {
    if (have_[p]) {
      ++p;
      continue;
    }
    const size_t first = p;
    while (p < total_ && !have_[p] && p - first < max_count) ++p;
    out.emplace_back(static_cast<uint16_t>(first), static_cast<uint16_t>(p - first));
  }
  return out;
}

std::string SpectrumAssembler::MissingDescription() const {
  if (total_ == 0) return "no chunk received";
  size_t a = 0;
  while (a < total_ && have_[a]) ++a;
  if (a == total_) return "complete";
  size_t b = a;
  while (b + 1 < total_ && !have_[b + 1]) ++b;
  return "pixels " + std::to_string(a) + "-" + std::to_string(b) + " missing (" +
         std::to_string(total_ - received_) + " of " + std::to_string(total_) + " in all)";
}

}  // namespace nacre::drivers
