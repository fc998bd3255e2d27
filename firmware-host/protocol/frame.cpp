#include "firmware-host/protocol/frame.h"

#include "firmware-host/protocol/crc32.h"
#include "firmware-host/protocol/messages.h"
#include "firmware-host/protocol/wire.h"

namespace nacre::proto {

size_t CobsEncode(std::span<const uint8_t> in, std::span<uint8_t> out) {
  if (out.size() < CobsMaxEncodedSize(in.size())) return 0;
  size_t code_at = 0;  // where the current block's code byte goes
  size_t at = 1;
  uint8_t code = 1;
  for (uint8_t b : in) {
    if (b == 0) {
      out[code_at] = code;
      code_at = at++;
      code = 1;
      continue;
    }
    out[at++] = b;
    if (++code == 0xFF) {
      out[code_at] = code;
      code_at = at++;
      code = 1;
    }
  }
  out[code_at] = code;
  return at;
}

size_t CobsDecode(std::span<const uint8_t> in, std::span<uint8_t> out, ErrorCode* error) {
  size_t at = 0;
  size_t n = 0;
  while (at < in.size()) {
    const uint8_t code = in[at++];
    if (code == 0 || at + (code - 1u) > in.size()) {
      *error = ErrorCode::kFrameCobs;
      return 0;
    }
    for (uint8_t i = 1; i < code; ++i) {
      if (in[at] == 0) {
        *error = ErrorCode::kFrameCobs;
        return 0;
      }
      if (n >= out.size()) {
        *error = ErrorCode::kFrameOversized;
        return 0;
      }
      out[n++] = in[at++];
    }
    if (code != 0xFF && at < in.size()) {
      if (n >= out.size()) {
        *error = ErrorCode::kFrameOversized;
        return 0;
      }
      out[n++] = 0;
    }
  }
  *error = ErrorCode::kOk;
  return n;
}

size_t EncodeFrame(const FrameHeader& header, std::span<const uint8_t> payload, std::span<uint8_t> out) {
  if (payload.size() > kMaxPayload) return 0;
  std::array<uint8_t, kMaxRawFrame> raw;
  const size_t raw_size = kHeaderSize + payload.size() + kCrcSize;
  const std::span<uint8_t> r(raw.data(), raw_size);
  WriteU8(r, kOffsetType, header.type);
  WriteU8(r, kOffsetFlags, header.flags);
  WriteU16Le(r, kOffsetSeq, header.seq);
  WriteU16Le(r, kOffsetLength, static_cast<uint16_t>(payload.size()));
  for (size_t i = 0; i < payload.size(); ++i) raw[kHeaderSize + i] = payload[i];
  const size_t crc_at = kHeaderSize + payload.size();
  WriteU32Le(r, crc_at, Crc32(r.first(crc_at)));
  if (out.empty()) return 0;
  const size_t n = CobsEncode(r, out.first(out.size() - 1));
  if (n == 0) return 0;
  out[n] = kDelimiter;
  return n + 1;
}

ErrorCode ParseRawFrame(std::span<const uint8_t> raw, FrameView* frame) {
  if (raw.size() > kMaxRawFrame) return ErrorCode::kFrameOversized;
  if (raw.size() < kHeaderSize + kCrcSize) return ErrorCode::kFrameTooShort;
  uint16_t length = 0;
  ReadU16Le(raw, kOffsetLength, &length);
  if (static_cast<size_t>(length) != raw.size() - kHeaderSize - kCrcSize) return ErrorCode::kFrameLength;
  const size_t crc_at = kHeaderSize + length;
  uint32_t crc = 0;
  ReadU32Le(raw, crc_at, &crc);
  if (crc != Crc32(raw.first(crc_at))) return ErrorCode::kFrameCrc;
  ReadU8(raw, kOffsetType, &frame->header.type);
  ReadU8(raw, kOffsetFlags, &frame->header.flags);
  ReadU16Le(raw, kOffsetSeq, &frame->header.seq);
  frame->payload = raw.subspan(kHeaderSize, length);
  const uint8_t flags = frame->header.flags;
  if ((flags & kFlagsReserved) != 0 ||
      (flags & (kFlagResponse | kFlagEvent)) == (kFlagResponse | kFlagEvent)) {
    return ErrorCode::kFrameFlags;
  }
  if (!IsKnownMessageType(frame->header.type)) return ErrorCode::kFrameUnknownType;
  return ErrorCode::kOk;
}

void FrameDecoder::Reset() {
  size_ = 0;
  encoded_ = 0;
  left_ = 0;
  zero_pending_ = false;
  overflow_ = false;
}

bool FrameDecoder::Push(uint8_t byte, Result* result) {
  ++stats_.bytes;
  if (byte == kDelimiter) {
    if (encoded_ == 0) return false;  // empty frame: a flush, ignored
    result->frame = FrameView{};
    if (overflow_) {
      result->error = ErrorCode::kFrameOversized;
    } else if (left_ != 0) {
      result->error = ErrorCode::kFrameCobs;  // the last block promised more bytes than arrived
    } else {
      result->error = ParseRawFrame(std::span<const uint8_t>(raw_.data(), size_), &result->frame);
    }
    if (result->error == ErrorCode::kOk) {
      ++stats_.frames;
    } else {
      ++stats_.errors;
    }
    Reset();
    return true;
  }
  ++encoded_;
  if (overflow_) return false;
  if (encoded_ > kMaxEncodedFrame - 1) {
    overflow_ = true;
    return false;
  }
  if (left_ == 0) {  // a code byte
    if (zero_pending_) {
      if (size_ >= raw_.size()) {
        overflow_ = true;
        return false;
      }
      raw_[size_++] = 0;
    }
    left_ = static_cast<uint8_t>(byte - 1);
    zero_pending_ = byte != 0xFF;
    return false;
  }
  if (size_ >= raw_.size()) {
    overflow_ = true;
    return false;
  }
  raw_[size_++] = byte;
  --left_;
  return false;
}

}  // namespace nacre::proto
