// ProtocolClient: the host's end of the rig protocol (docs/protocol.md) over any Transport. It frames and
// numbers requests, waits for the matching response with a timeout, retries with the SAME sequence number
// and bytes (the device answers a retry from its replay cache and does not execute it twice), resynchronises
// after garbage (the frame decoder restarts at each 0x00 and bad frames are counted, never accepted),
// ignores stale responses to earlier requests, queues asynchronous events in arrival order, notices lost
// events from gaps in their counter, reconnects the transport when it drops, and reassembles streamed
// spectra (SpectrumChunk events) into whole spectra.
//
// Not thread-safe: one owner drives it (the rig API, rig.h).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "base/status.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"
#include "transport/transport.h"

namespace nacre::drivers {

// How long an attempt waits for its answer. The wait adapts to the link as TCP's retransmission timer
// does (RFC 6298): a smoothed round trip and its variation, measured on first attempts only (Karn's rule:
// the answer to a retry cannot be told from the answer to the first try), give
//   timeout = clamp(srtt + max(4 rttvar, min_response_timeout_ms / 2), min_response_timeout_ms,
//                   response_timeout_ms),
// doubled on each retry of the same request up to response_timeout_ms. Before the first measured round
// trip it is response_timeout_ms. A frame lost on a link that answers in 2 ms then costs tens of
// milliseconds, not 200 (a 10,000-sample scan with 1 % of frames dropped: docs/benchmarks/rig.md, soak).
struct ClientOptions {
  int response_timeout_ms = 200;     // per attempt: the first, and the most an attempt ever waits
  int min_response_timeout_ms = 10;  // the least (== response_timeout_ms: a fixed timeout)
  int attempts = 6;                  // first try + retries
  int reconnect_attempts = 3;        // per request, when the transport reports the link gone
  int reconnect_delay_ms = 50;       // before the second try; doubles up to 500 ms
  // A lost link is tried again for at least this long (and at least reconnect_attempts times) before the
  // request fails: a USB device or a USB serial adapter plugged back in takes about a second to enumerate
  // again, and a scan should ride over that instead of failing geometries.
  int reconnect_window_ms = 3000;
  // First sequence number; 0 picks a random one. A new session must not reuse the numbers of the last one:
  // the device answers a request whose seq and CRC match a cached response from the cache without
  // executing it (docs/protocol.md), so a second `nacre rig move` with the same target would not move.
  uint16_t initial_seq = 0;
};

// One asynchronous event as received (payload decoded on demand with proto::DecodePayload).
struct Event {
  proto::MessageType type;
  uint16_t seq = 0;
  std::vector<uint8_t> payload;
};

// A failed request's device-side error, kept so callers can branch on the code.
struct DeviceError {
  proto::ErrorCode code = proto::ErrorCode::kOk;
  uint32_t detail = 0;
};

// "stall(detector_zenith), lamp_failure" for a fault mask; "none" for 0.
std::string DescribeFaults(uint32_t faults);

// Human-readable message for an ErrorResponse: "MoveTo refused: out_of_limits (axis 2: detector_zenith)".
std::string DescribeError(proto::MessageType request, const proto::ErrorResponse& e);

class ProtocolClient {
 public:
  ProtocolClient(Transport& transport, ClientOptions options = {});

  // Opens the transport when needed and flushes any half frame on the device side (a lone 0x00).
  Status Connect();

  // Sends `request` and decodes the response into *response. Device errors come back as a Status whose
  // message names the request, the code and its detail; last_device_error() has the code.
  template <typename Req, typename Resp>
  Status Call(const Req& request, Resp* response) {
    std::array<uint8_t, proto::kMaxPayload> payload;
    const size_t n = proto::EncodePayload(request, std::span<uint8_t>(payload));
    if (n == 0 && !proto::IsEmptyPayload(request)) {
      return Status::Error(std::string(proto::ToString(Req::kType)) + ": request does not encode");
    }
    std::vector<uint8_t> body;
    NACRE_RETURN_IF_ERROR(Transact(Req::kType, std::span<const uint8_t>(payload.data(), n), &body));
    const proto::ErrorCode e = proto::DecodePayload(std::span<const uint8_t>(body), response);
    if (e != proto::ErrorCode::kOk) {
      return Status::Error(std::string(proto::ToString(Req::kType)) + " response: " +
                           std::string(proto::ToString(e)) + " (" + std::to_string(body.size()) + " bytes)");
    }
    return Status::Ok();
  }

  // The next queued event, waiting up to timeout_ms for one to arrive. nullopt on timeout.
  StatusOr<std::optional<Event>> WaitEvent(int timeout_ms);
  // Reads whatever has arrived without waiting (events are queued).
  Status Poll();
  size_t queued_events() const { return events_.size(); }

  const DeviceError& last_device_error() const { return last_error_; }

  struct Stats {
    uint64_t requests = 0;
    uint64_t retries = 0;
    uint64_t timeouts = 0;         // attempts that got no answer in time
    uint64_t bad_frames = 0;       // frames the decoder rejected (CRC, COBS, length, ...)
    uint64_t stale_responses = 0;  // responses to an earlier sequence number
    uint64_t unexpected = 0;       // good frames of the wrong kind (ignored)
    uint64_t events = 0;
    uint64_t lost_events = 0;  // gaps in the event counter
    uint64_t reconnects = 0;
    uint64_t bytes_in = 0, bytes_out = 0;
    double srtt_ms = 0, rttvar_ms = 0;  // the smoothed round trip and its variation (0: none measured yet)
    int timeout_ms = 0;                 // what a first attempt waits now
  };
  const Stats& stats() const { return stats_; }
  Transport& transport() { return transport_; }

 private:
  Status Transact(proto::MessageType type, std::span<const uint8_t> payload, std::vector<uint8_t>* body);
  // Reads for up to timeout_ms (simulated or real, see client.cpp), dispatching frames. Returns when
  // `want_seq` has been answered (true), or on timeout (false).
  StatusOr<bool> Pump(int timeout_ms, std::optional<uint16_t> want_seq, uint8_t want_type,
                      std::vector<uint8_t>* body, bool stop_on_event);
  Status Reconnect();
  // The first attempt's timeout now (see ClientOptions), and a measured first-attempt round trip.
  int FirstAttemptTimeoutMs() const;
  void AddRoundTrip(int64_t rtt_us);

  Transport& transport_;
  ClientOptions options_;
  proto::FrameDecoder decoder_;
  uint16_t next_seq_ = 1;
  std::deque<Event> events_;
  std::optional<uint16_t> last_event_seq_;
  DeviceError last_error_;
  bool error_response_ = false;
  bool have_rtt_ = false;
  double srtt_us_ = 0, rttvar_us_ = 0;
  Stats stats_;
};

// Reassembles one measurement's SpectrumChunk events. Chunks may arrive in any order; duplicates are
// accepted only if identical. Complete() once every pixel of total_pixels has arrived.
class SpectrumAssembler {
 public:
  explicit SpectrumAssembler(uint32_t measurement_id) : id_(measurement_id) {}
  // Returns an error for a chunk that contradicts earlier ones (other total, overlapping different data).
  // Chunks of other measurements are ignored (returns OK, *used = false).
  Status Add(const proto::SpectrumChunkEvent& chunk, bool* used);
  bool Complete() const { return total_ > 0 && received_ == total_; }
  // The first missing pixel range, for messages ("pixels 253-505 missing").
  std::string MissingDescription() const;
  // Missing pixel ranges as (first, count), each count at most max_count. Empty before any chunk arrived.
  std::vector<std::pair<uint16_t, uint16_t>> MissingRanges(size_t max_count) const;
  uint16_t total_pixels() const { return total_; }
  const std::vector<uint32_t>& counts() const { return counts_; }

 private:
  uint32_t id_;
  uint16_t total_ = 0;
  size_t received_ = 0;
  std::vector<uint32_t> counts_;
  std::vector<bool> have_;
};

}  // namespace nacre::drivers
