// Byte order on the wire: every multi-byte integer of the rig protocol is little-endian and is read or
// written only through these bounds-checked helpers. A Reader/Writer remembers an overrun instead of
// touching memory past the end, so a codec checks ok() once at the end.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace nacre::proto {

// Single-value helpers: return false (and leave *value / the buffer untouched) when `at + size` does not fit.
inline bool ReadU8(std::span<const uint8_t> in, size_t at, uint8_t* value) {
  if (at >= in.size()) return false;
  *value = in[at];
  return true;
}
inline bool ReadU16Le(std::span<const uint8_t> in, size_t at, uint16_t* value) {
  if (in.size() < 2 || at > in.size() - 2) return false;
  *value = static_cast<uint16_t>(in[at] | (in[at + 1] << 8));
  return true;
}
inline bool ReadU32Le(std::span<const uint8_t> in, size_t at, uint32_t* value) {
  if (in.size() < 4 || at > in.size() - 4) return false;
  *value = static_cast<uint32_t>(in[at]) | (static_cast<uint32_t>(in[at + 1]) << 8) |
           (static_cast<uint32_t>(in[at + 2]) << 16) | (static_cast<uint32_t>(in[at + 3]) << 24);
  return true;
}
inline bool ReadU64Le(std::span<const uint8_t> in, size_t at, uint64_t* value) {
  uint32_t lo = 0, hi = 0;
  if (!ReadU32Le(in, at, &lo) || !ReadU32Le(in, at + 4, &hi)) return false;
  *value = static_cast<uint64_t>(lo) | (static_cast<uint64_t>(hi) << 32);
  return true;
}
inline bool WriteU8(std::span<uint8_t> out, size_t at, uint8_t value) {
  if (at >= out.size()) return false;
  out[at] = value;
  return true;
}
inline bool WriteU16Le(std::span<uint8_t> out, size_t at, uint16_t value) {
  if (out.size() < 2 || at > out.size() - 2) return false;
  out[at] = static_cast<uint8_t>(value);
  out[at + 1] = static_cast<uint8_t>(value >> 8);
  return true;
}
inline bool WriteU32Le(std::span<uint8_t> out, size_t at, uint32_t value) {
  if (out.size() < 4 || at > out.size() - 4) return false;
  for (int i = 0; i < 4; ++i) out[at + i] = static_cast<uint8_t>(value >> (8 * i));
  return true;
}
inline bool WriteU64Le(std::span<uint8_t> out, size_t at, uint64_t value) {
  if (out.size() < 8 || at > out.size() - 8) return false;
  for (int i = 0; i < 8; ++i) out[at + i] = static_cast<uint8_t>(value >> (8 * i));
  return true;
}

// Sequential reader over a payload. Any read past the end sets a sticky failure and yields 0.
class WireReader {
 public:
  explicit WireReader(std::span<const uint8_t> in) : in_(in) {}
  uint8_t U8() {
    uint8_t v = 0;
    Advance(ReadU8(in_, at_, &v), 1);
    return v;
  }
  uint16_t U16() {
    uint16_t v = 0;
    Advance(ReadU16Le(in_, at_, &v), 2);
    return v;
  }
  uint32_t U32() {
    uint32_t v = 0;
    Advance(ReadU32Le(in_, at_, &v), 4);
    return v;
  }
  uint64_t U64() {
    uint64_t v = 0;
    Advance(ReadU64Le(in_, at_, &v), 8);
    return v;
  }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  void Bytes(std::span<uint8_t> out) {
    if (!ok_ || in_.size() - at_ < out.size()) {
      ok_ = false;
      return;
    }
    for (size_t i = 0; i < out.size(); ++i) out[i] = in_[at_ + i];
    at_ += out.size();
  }
  bool ok() const { return ok_; }
  size_t position() const { return at_; }
  size_t remaining() const { return ok_ ? in_.size() - at_ : 0; }

 private:
  void Advance(bool read, size_t n) {
    if (ok_ && read) {
      at_ += n;
    } else {
      ok_ = false;
    }
  }
  std::span<const uint8_t> in_;
  size_t at_ = 0;
  bool ok_ = true;
};

// Sequential writer into a fixed buffer. Any write past the end sets a sticky failure.
class WireWriter {
 public:
  explicit WireWriter(std::span<uint8_t> out) : out_(out) {}
  void U8(uint8_t v) { Advance(WriteU8(out_, at_, v), 1); }
  void U16(uint16_t v) { Advance(WriteU16Le(out_, at_, v), 2); }
  void U32(uint32_t v) { Advance(WriteU32Le(out_, at_, v), 4); }
  void U64(uint64_t v) { Advance(WriteU64Le(out_, at_, v), 8); }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void Bytes(std::span<const uint8_t> in) {
    if (!ok_ || out_.size() - at_ < in.size()) {
      ok_ = false;
      return;
    }
    for (size_t i = 0; i < in.size(); ++i) out_[at_ + i] = in[i];
    at_ += in.size();
  }
  bool ok() const { return ok_; }
  // Bytes written, or 0 after an overrun.
  size_t size() const { return ok_ ? at_ : 0; }

 private:
  void Advance(bool wrote, size_t n) {
    if (ok_ && wrote) {
      at_ += n;
    } else {
      ok_ = false;
    }
  }
  std::span<uint8_t> out_;
  size_t at_ = 0;
  bool ok_ = true;
};

}  // namespace nacre::proto
