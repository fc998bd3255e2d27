// The RGL "tensor file" (Dupuy & Jakob 2018, "An adaptive parameterization for efficient material
// acquisition and rendering"): the container of measured BSDFs that pbrt-v4's `measured` material and
// Mitsuba 3's `measured` plugin read. A file is a list of named fields, each an n-dimensional array of one
// element type, stored row-major (the last index fastest). This file models it in memory and reads and
// writes it; what the fields of a BSDF mean is the business of the code that fills them.
//
// The layout, all integers little-endian (as read by pbrt-v4's src/pbrt/bxdfs.cpp, class Tensor, and
// written by Mitsuba 3's src/python/python/tensor_io.py):
//
//   offset 0   12 bytes  "tensor_file\0"
//   offset 12  2 bytes   version: 1, 0
//   offset 14  uint32    number of fields F
//   then F field headers, each:
//     uint16 name length L, L bytes of name (UTF-8, no terminator),
//     uint16 ndim, uint8 dtype (TensorDtype), uint64 byte offset of the data from the file's start,
//     ndim x uint64 shape
//   then the data of each field: product(shape) x DtypeSize(dtype) bytes at its offset.
//
// WriteTensorFile puts the data after the headers, in field order, each starting on a multiple of 8 bytes
// (as Mitsuba's writer). ReadTensorFile accepts any offsets that lie inside the file, as long as the
// fields' data do not add up to more than the file's size.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "base/status.h"

namespace nacre::render {

// The element types, with their codes in the file (Mitsuba's Struct::Type numbering; 0 is invalid).
enum class TensorDtype : uint8_t {
  kUInt8 = 1,
  kInt8 = 2,
  kUInt16 = 3,
  kInt16 = 4,
  kUInt32 = 5,
  kInt32 = 6,
  kUInt64 = 7,
  kInt64 = 8,
  kFloat16 = 9,  // IEEE half; held as raw bytes (no C++ type here)
  kFloat32 = 10,
  kFloat64 = 11,
};
inline constexpr uint8_t kMinTensorDtype = 1, kMaxTensorDtype = 11;

// Bytes per element: 1, 2, 4 or 8.
size_t DtypeSize(TensorDtype dtype);
// "uint8", "int8", ..., "float16", "float32", "float64".
std::string_view ToString(TensorDtype dtype);

// The C++ type of each dtype's elements (float16 has none).
template <typename T>
struct TensorDtypeOf;
template <>
struct TensorDtypeOf<uint8_t> {
  static constexpr TensorDtype value = TensorDtype::kUInt8;
};
template <>
struct TensorDtypeOf<int8_t> {
  static constexpr TensorDtype value = TensorDtype::kInt8;
};
template <>
struct TensorDtypeOf<uint16_t> {
  static constexpr TensorDtype value = TensorDtype::kUInt16;
};
template <>
struct TensorDtypeOf<int16_t> {
  static constexpr TensorDtype value = TensorDtype::kInt16;
};
template <>
struct TensorDtypeOf<uint32_t> {
  static constexpr TensorDtype value = TensorDtype::kUInt32;
};
template <>
struct TensorDtypeOf<int32_t> {
  static constexpr TensorDtype value = TensorDtype::kInt32;
};
template <>
struct TensorDtypeOf<uint64_t> {
  static constexpr TensorDtype value = TensorDtype::kUInt64;
};
template <>
struct TensorDtypeOf<int64_t> {
  static constexpr TensorDtype value = TensorDtype::kInt64;
};
template <>
struct TensorDtypeOf<float> {
  static constexpr TensorDtype value = TensorDtype::kFloat32;
};
template <>
struct TensorDtypeOf<double> {
  static constexpr TensorDtype value = TensorDtype::kFloat64;
};

// The elements are copied to and from the file's bytes as they lie in memory.
static_assert(std::endian::native == std::endian::little, "tensor files are little-endian");

struct TensorField {
  std::string name;
  TensorDtype dtype = TensorDtype::kUInt8;
  std::vector<uint64_t> shape;  // empty: one element (a scalar)
  std::vector<uint8_t> data;    // ElementCount() x DtypeSize(dtype) bytes, little-endian, row-major

  // product(shape); the caller knows it does not overflow (ReadTensorFile checks it).
  uint64_t ElementCount() const;

  // The elements as T, which must be the dtype's type (a check failure otherwise: a bug of the caller).
  template <typename T>
  std::vector<T> Values() const {
    NACRE_CHECK(dtype == TensorDtypeOf<T>::value) << "field '" << name << "' is " << ToString(dtype)
                                                  << ", read as " << ToString(TensorDtypeOf<T>::value);
    std::vector<T> out(data.size() / sizeof(T));
    if (!out.empty()) std::memcpy(out.data(), data.data(), out.size() * sizeof(T));
    return out;
  }

  bool operator==(const TensorField&) const = default;
};

// A field of T elements with this shape (values.size() must be product(shape); a check failure otherwise).
template <typename T>
TensorField MakeTensorField(std::string name, std::vector<uint64_t> shape, const std::vector<T>& values) {
  TensorField field{std::move(name), TensorDtypeOf<T>::value, std::move(shape), {}};
  NACRE_CHECK(field.ElementCount() == values.size())
      << "field '" << field.name << "': shape holds " << field.ElementCount() << " elements, given "
      << values.size();
  field.data.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(field.data.data(), values.data(), field.data.size());
  return field;
}
// A 1-D uint8 field of the text's bytes (as the `description` of a BSDF file).
TensorField MakeTextField(std::string name, std::string_view text);

struct TensorFile {
  std::vector<TensorField> fields;  // in file order; names are unique

  // The field of that name, or nullptr.
  const TensorField* Find(std::string_view name) const;
  bool operator==(const TensorFile&) const = default;
};

// The file's bytes; an error names the field when one cannot be written (a name or ndim beyond 65535, data
// whose size does not match its shape and dtype, a dtype outside the list, a name used twice).
StatusOr<std::string> SerializeTensorFile(const TensorFile& file);
// `name` prefixes the messages, which give the byte offset and what was expected there: a bad magic,
// another version, a truncated header, an unknown dtype, a shape whose size overflows 64 bits, data that
// runs past the end of the file, fields whose data add up to more than the file (overlapping fields), a
// name used twice.
StatusOr<TensorFile> ParseTensorFile(std::string_view bytes, const std::string& name);

Status WriteTensorFile(const std::string& path, const TensorFile& file);
StatusOr<TensorFile> ReadTensorFile(const std::string& path);

}  // namespace nacre::render
