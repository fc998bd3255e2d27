// Framing of the rig protocol: how one message travels as bytes over USB bulk endpoints or a UART.
//
// A frame is COBS-encoded (Consistent Overhead Byte Stuffing) and followed by one 0x00 delimiter, so a
// receiver can always resynchronise at the next 0x00. Before COBS ("raw frame"), little-endian:
//
//   offset  size  field
//   0       1     type     MessageType (messages.h)
//   1       1     flags    bit 0 kFlagResponse, bit 1 kFlagEvent, bits 2..7 reserved (0)
//   2       2     seq      request: host's sequence number; response: the request's; event: device counter
//   4       2     length   payload length N, 0..kMaxPayload
//   6       N     payload  message body (messages.h)
//   6+N     4     crc      CRC-32/ISO-HDLC of bytes [0, 6+N)
//
// Wire bytes: COBS(raw frame) 0x00. A raw frame is at most kMaxRawFrame bytes, so an encoded frame with its
// delimiter is at most kMaxEncodedFrame bytes. An empty frame (0x00 0x00) is ignored: a host may send a
// lone 0x00 to flush a half-received frame before its first request.
//
// Decoder rules (FrameDecoder::Push), each reported with an ErrorCode and followed by a clean restart at the
// byte after the next 0x00:
//   - more than kMaxEncodedFrame - 1 bytes without a delimiter: kFrameOversized (bytes are skipped, not
//   stored)
//   - a COBS code byte pointing past the delimiter: kFrameCobs
//   - fewer than kHeaderSize + kCrcSize raw bytes: kFrameTooShort
//   - length field != raw size - kHeaderSize - kCrcSize: kFrameLength
//   - CRC mismatch: kFrameCrc (header not trusted, no answer: the host times out and retries)
//   - reserved flag bits, or both response and event set: kFrameFlags
//   - unknown type with a good CRC: kFrameUnknownType, with the header returned so the device can answer
//     with an Error frame carrying the same seq.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/protocol/errors.h"

namespace nacre::proto {

inline constexpr size_t kOffsetType = 0;
inline constexpr size_t kOffsetFlags = 1;
inline constexpr size_t kOffsetSeq = 2;
inline constexpr size_t kOffsetLength = 4;
inline constexpr size_t kHeaderSize = 6;  // == offset of the payload
inline constexpr size_t kCrcSize = 4;
inline constexpr size_t kMaxPayload = 1024;
inline constexpr size_t kMaxRawFrame = kHeaderSize + kMaxPayload + kCrcSize;  // 1034
// COBS adds one byte per started 254-byte block (+1); plus the 0x00 delimiter.
inline constexpr size_t CobsMaxEncodedSize(size_t raw) { return raw + raw / 254 + 1; }
inline constexpr size_t kMaxEncodedFrame = CobsMaxEncodedSize(kMaxRawFrame) + 1;  // 1040
inline constexpr uint8_t kDelimiter = 0x00;

inline constexpr uint8_t kFlagResponse = 1u << 0;
inline constexpr uint8_t kFlagEvent = 1u << 1;
inline constexpr uint8_t kFlagsReserved = 0xFCu;

// COBS-encodes `in` into `out` (no delimiter). Returns bytes written, or 0 if `out` is too small
// (needs CobsMaxEncodedSize(in.size())).
size_t CobsEncode(std::span<const uint8_t> in, std::span<uint8_t> out);
// Decodes one COBS block (no delimiter inside). Returns bytes written, or 0 with *error set on a malformed
// block (kFrameCobs: zero byte or code past the end; kFrameOversized: output too small).
size_t CobsDecode(std::span<const uint8_t> in, std::span<uint8_t> out, ErrorCode* error);

struct FrameHeader {
  uint8_t type = 0;  // a MessageType value; kept raw so unknown types can be reported
  uint8_t flags = 0;
  uint16_t seq = 0;
};

// A decoded frame: header plus a view of the payload, valid until the decoder is fed again.
struct FrameView {
  FrameHeader header;
  std::span<const uint8_t> payload;
};

// Encodes header + payload into wire bytes (COBS + delimiter) in `out`. Returns bytes written, or 0 when the
// payload exceeds kMaxPayload or `out` is too small (kMaxEncodedFrame always suffices).
size_t EncodeFrame(const FrameHeader& header, std::span<const uint8_t> payload, std::span<uint8_t> out);

// Checks a raw (COBS-decoded) frame's layout, length and CRC and returns the view into it. Used by
// FrameDecoder; exposed for tests and for transports that deliver whole frames.
ErrorCode ParseRawFrame(std::span<const uint8_t> raw, FrameView* frame);

// Streaming decoder: push bytes as they arrive; no heap, one fixed buffer of kMaxRawFrame bytes.
class FrameDecoder {
 public:
  struct Result {
    ErrorCode error = ErrorCode::kOk;  // kOk: `frame` is valid
    FrameView frame;                   // also filled for kFrameUnknownType (header only trusted)
  };
  // Counters since construction (for the device status and host diagnostics).
  struct Stats {
    uint32_t frames = 0;
    uint32_t errors = 0;
    uint32_t bytes = 0;
  };

  // Feeds one byte. Returns true at a frame boundary (a 0x00 ending a non-empty frame), with *result filled;
  // false otherwise. result->frame.payload points into the decoder and is valid until the next Push.
  bool Push(uint8_t byte, Result* result);
  // Discards a partially received frame (e.g. after a link reset).
  void Reset();
  const Stats& stats() const { return stats_; }

 private:
  // Incremental COBS state: `left_` data bytes of the current block are still to come; `zero_pending_` when
  // the block ended below 0xFF, so a zero precedes the next block's data.
  std::array<uint8_t, kMaxRawFrame + 1> raw_{};
  size_t size_ = 0;
  size_t encoded_ = 0;  // encoded bytes seen in this frame
  uint8_t left_ = 0;
  bool zero_pending_ = false;
  bool overflow_ = false;
  Stats stats_;
};

// Convenience for tests and the host: feeds every byte of `bytes` and calls on_result(const Result&) at each
// frame boundary.
template <typename F>
void DecodeAll(FrameDecoder& decoder, std::span<const uint8_t> bytes, F&& on_result) {
  FrameDecoder::Result result;
  for (uint8_t b : bytes) {
    if (decoder.Push(b, &result)) on_result(static_cast<const FrameDecoder::Result&>(result));
  }
}

}  // namespace nacre::proto
