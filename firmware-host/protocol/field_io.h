// The three ways the codec walks a message's field list (messages.cpp, one `Fields(io, m)` per message):
// FieldWriter encodes, FieldReader decodes and checks, FieldSizer counts the bytes of a fixed layout at
// compile time. All three have the same method names, so a field list is written once, in wire order, and
// the encoder and decoder cannot disagree about it.
//
// Field methods: U8 U16 U32 U64 I8 I32 (integers), Bool (0 or 1), Enum (u8 up to a last value), Code (u16
// ErrorCode), FlagBit (u8 holding one flag, other bits 0), Chars and I32s (fixed arrays), Pose (4 x i32),
// Reserved (zero bytes) and Counted (the u32 array after a count: the only variable part of a payload).
// Checks: Check(ok) names the last field read; Mark() before a field and CheckAt(mark, ok) name an earlier
// one. Writing and sizing ignore checks (encoding never refused a value), reading keeps the first failure.
//
// Order of errors on decode (the codec's contract, checked by tests/firmware/protocol_test.cpp): a payload of
// the wrong size is kPayloadLength with its expected size before any value is judged; then the first failed
// check, in field list order, is kPayloadValue at that field's offset (docs/protocol.md: the detail). Counted
// ends the fixed header: if the header is short, kPayloadLength with the header's size; if a header check
// failed, that kPayloadValue; if the payload's size disagrees with the count, kPayloadLength with the implied
// size.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/protocol/errors.h"
#include "firmware-host/protocol/messages.h"
#include "firmware-host/protocol/wire.h"

namespace nacre::proto {

// A field's byte offset in the payload, from Mark().
struct FieldMark {
  size_t offset = 0;
};

class FieldWriter {
 public:
  explicit FieldWriter(std::span<uint8_t> out) : w_(out) {}
  void U8(uint8_t v) { w_.U8(v); }
  void U16(uint16_t v) { w_.U16(v); }
  void U32(uint32_t v) { w_.U32(v); }
  void U64(uint64_t v) { w_.U64(v); }
  void I8(int8_t v) { w_.U8(static_cast<uint8_t>(v)); }
  void I32(int32_t v) { w_.I32(v); }
  void Bool(bool v) { w_.U8(v ? 1 : 0); }
  template <typename E>
  void Enum(E v, E /*last*/) {
    w_.U8(static_cast<uint8_t>(v));
  }
  void Code(ErrorCode v) { w_.U16(static_cast<uint16_t>(v)); }
  void FlagBit(bool v, uint8_t bit) { w_.U8(v ? bit : 0); }
  template <size_t N>
  void Chars(const std::array<char, N>& a) {
    for (char c : a) w_.U8(static_cast<uint8_t>(c));
  }
  template <size_t N>
  void I32s(const std::array<int32_t, N>& a) {
    for (int32_t v : a) w_.I32(v);
  }
  void Pose(const ::nacre::proto::Pose& p) { I32s(p.mdeg); }
  void Reserved(size_t n, FieldMark = {}) {
    for (size_t i = 0; i < n; ++i) w_.U8(0);
  }
  // `count` entries of `a`; a count past the array is a failed encode (nothing to send).
  template <size_t N>
  void Counted(const std::array<uint32_t, N>& a, uint16_t count) {
    if (count > N) {
      failed_ = true;
      return;
    }
    for (size_t i = 0; i < count; ++i) w_.U32(a[i]);
  }
  FieldMark Mark() const { return {}; }
  void Check(bool) {}
  void CheckAt(FieldMark, bool) {}

  // Bytes written, or 0 when the buffer was too small or a count too large.
  size_t size() const { return failed_ ? 0 : w_.size(); }

 private:
  WireWriter w_;
  bool failed_ = false;
};

class FieldReader {
 public:
  explicit FieldReader(std::span<const uint8_t> in) : in_(in), r_(in) {}
  void U8(uint8_t& v) { v = Begin(1).U8(); }
  void U16(uint16_t& v) { v = Begin(2).U16(); }
  void U32(uint32_t& v) { v = Begin(4).U32(); }
  void U64(uint64_t& v) { v = Begin(8).U64(); }
  void I8(int8_t& v) { v = static_cast<int8_t>(Begin(1).U8()); }
  void I32(int32_t& v) { v = Begin(4).I32(); }
  void Bool(bool& v) {
    const uint8_t b = Begin(1).U8();
    v = b == 1;
    Check(b <= 1);
  }
  // A u8 enum whose values run from 0 to `last`; *v is set only to a valid value.
  template <typename E>
  void Enum(E& v, E last) {
    const uint8_t raw = Begin(1).U8();
    Check(raw <= static_cast<uint8_t>(last));
    if (raw <= static_cast<uint8_t>(last)) v = static_cast<E>(raw);
  }
  // A u16 ErrorCode; *v is set only to a known code.
  void Code(ErrorCode& v) {
    const uint16_t raw = Begin(2).U16();
    Check(IsKnownErrorCode(raw));
    if (IsKnownErrorCode(raw)) v = static_cast<ErrorCode>(raw);
  }
  void FlagBit(bool& v, uint8_t bit) {
    const uint8_t flags = Begin(1).U8();
    Check((flags & ~bit) == 0);
    v = (flags & bit) != 0;
  }
  template <size_t N>
  void Chars(std::array<char, N>& a) {
    for (char& c : a) c = static_cast<char>(Begin(1).U8());
  }
  template <size_t N>
  void I32s(std::array<int32_t, N>& a) {
    for (int32_t& v : a) I32(v);
  }
  void Pose(::nacre::proto::Pose& p) { I32s(p.mdeg); }
  // `n` bytes that must be 0; a non-zero one fails at the first of them, or at `names` when given (a
  // layout whose reserved bytes are reported as part of an earlier field).
  void Reserved(size_t n, FieldMark names = {kNoMark}) {
    const size_t first = at_;
    bool zero = true;
    for (size_t i = 0; i < n; ++i) zero = Begin(1).U8() == 0 && zero;
    CheckAt({names.offset == kNoMark ? first : names.offset}, zero);
  }
  template <size_t N>
  void Counted(std::array<uint32_t, N>& a, uint16_t count) {
    if (!r_.ok()) return End(ErrorCode::kPayloadLength, at_);  // header short: its size
    if (bad_) return End(ErrorCode::kPayloadValue, bad_offset_);
    const size_t expected = at_ + 4 * static_cast<size_t>(count);
    if (in_.size() != expected) return End(ErrorCode::kPayloadLength, expected);
    if (count > N) return End(ErrorCode::kPayloadValue, field_at_);  // the field list checks it first
    for (size_t i = 0; i < count; ++i) U32(a[i]);
  }
  FieldMark Mark() const { return {at_}; }
  void Check(bool ok) { CheckAt({field_at_}, ok); }
  void CheckAt(FieldMark mark, bool ok) {
    if (!ok && !bad_) {
      bad_ = true;
      bad_offset_ = mark.offset;
    }
  }

  // The decode's result once the whole field list has run (see the order above); *bad_offset as in
  // DecodePayload.
  ErrorCode Finish(uint32_t* bad_offset) const {
    ErrorCode e = ErrorCode::kOk;
    size_t detail = 0;
    if (ended_) {
      e = end_code_;
      detail = end_detail_;
    } else if (in_.size() != at_ || !r_.ok()) {
      e = ErrorCode::kPayloadLength;
      detail = at_;  // the layout's size: at_ counts every field, read or not
    } else if (bad_) {
      e = ErrorCode::kPayloadValue;
      detail = bad_offset_;
    }
    if (e != ErrorCode::kOk && bad_offset) *bad_offset = static_cast<uint32_t>(detail);
    return e;
  }

 private:
  static constexpr size_t kNoMark = ~size_t{0};
  // Starts a field of `n` bytes: remembers its offset for Check and advances the layout position even past
  // the end of a short payload, so that sizes and offsets stay those of the layout.
  WireReader& Begin(size_t n) {
    field_at_ = at_;
    at_ += n;
    return r_;
  }
  void End(ErrorCode code, size_t detail) {
    ended_ = true;
    end_code_ = code;
    end_detail_ = detail;
  }

  std::span<const uint8_t> in_;
  WireReader r_;
  size_t at_ = 0;        // layout position
  size_t field_at_ = 0;  // offset of the last field begun
  bool bad_ = false;
  size_t bad_offset_ = 0;
  bool ended_ = false;
  ErrorCode end_code_ = ErrorCode::kOk;
  size_t end_detail_ = 0;
};

// Counts a fixed layout's bytes (constexpr: the sizes in messages.cpp are checked against docs/protocol.md
// at compile time, and RequestPayloadSize comes from the same field lists).
class FieldSizer {
 public:
  constexpr void U8(uint8_t) { size_ += 1; }
  constexpr void U16(uint16_t) { size_ += 2; }
  constexpr void U32(uint32_t) { size_ += 4; }
  constexpr void U64(uint64_t) { size_ += 8; }
  constexpr void I8(int8_t) { size_ += 1; }
  constexpr void I32(int32_t) { size_ += 4; }
  constexpr void Bool(bool) { size_ += 1; }
  template <typename E>
  constexpr void Enum(E, E) {
    size_ += 1;
  }
  constexpr void Code(ErrorCode) { size_ += 2; }
  constexpr void FlagBit(bool, uint8_t) { size_ += 1; }
  template <size_t N>
  constexpr void Chars(const std::array<char, N>&) {
    size_ += N;
  }
  template <size_t N>
  constexpr void I32s(const std::array<int32_t, N>&) {
    size_ += 4 * N;
  }
  constexpr void Pose(const ::nacre::proto::Pose& p) { I32s(p.mdeg); }
  constexpr void Reserved(size_t n, FieldMark = {}) { size_ += n; }
  template <size_t N>
  constexpr void Counted(const std::array<uint32_t, N>&, uint16_t) {
    variable_ = true;
  }
  constexpr FieldMark Mark() const { return {size_}; }
  constexpr void Check(bool) {}
  constexpr void CheckAt(FieldMark, bool) {}

  constexpr size_t size() const { return size_; }
  constexpr bool variable() const { return variable_; }

 private:
  size_t size_ = 0;
  bool variable_ = false;
};

}  // namespace nacre::proto
