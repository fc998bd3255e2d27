#include "render/tensor_file.h"

#include <limits>
#include <set>

#include "base/text_file.h"

namespace nacre::render {
namespace {

constexpr char kMagic[12] = {'t', 'e', 'n', 's', 'o', 'r', '_', 'f', 'i', 'l', 'e', '\0'};
constexpr uint8_t kVersionMajor = 1, kVersionMinor = 0;
constexpr size_t kMagicBytes = sizeof(kMagic), kPreambleBytes = kMagicBytes + 2 + 4;  // magic, version, count
constexpr uint64_t kDataAlignment = 8;

// Little-endian integers appended to the output.
template <typename T>
void PutLe(std::string* out, T value) {
  for (size_t i = 0; i < sizeof(T); ++i)
    out->push_back(static_cast<char>((uint64_t(value) >> (8 * i)) & 0xff));
}
template <typename T>
void PatchLe(std::string* out, size_t at, T value) {
  for (size_t i = 0; i < sizeof(T); ++i)
    (*out)[at + i] = static_cast<char>((uint64_t(value) >> (8 * i)) & 0xff);
}

// A bounds-checked reader over the file's bytes: each Read names what it was reading, so that a truncated
// header reports the byte offset and the item.
class Cursor {
 public:
  Cursor(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}

  size_t offset() const { return at_; }

  template <typename T>
  Status Read(T* value, const std::string& what) {
    NACRE_RETURN_IF_ERROR(Need(sizeof(T), what));
    uint64_t v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v |= uint64_t(static_cast<uint8_t>(bytes_[at_ + i])) << (8 * i);
    *value = static_cast<T>(v);
    at_ += sizeof(T);
    return Status::Ok();
  }
  Status ReadBytes(size_t count, std::string* out, const std::string& what) {
    NACRE_RETURN_IF_ERROR(Need(count, what));
    out->assign(bytes_.substr(at_, count));
    at_ += count;
    return Status::Ok();
  }
  Status Error(size_t at, const std::string& message) const {
    return Status::Error(name_ + ": byte " + std::to_string(at) + ": " + message);
  }

 private:
  Status Need(size_t count, const std::string& what) const {
    if (bytes_.size() - at_ >= count) return Status::Ok();
    return Error(at_, "truncated header: expected " + what + " (" + std::to_string(count) +
                          " bytes), the file has " + std::to_string(bytes_.size() - at_) + " left");
  }
  std::string_view bytes_;
  const std::string& name_;
  size_t at_ = 0;
};

// product(shape) x element size, or false when it does not fit in 64 bits.
bool DataBytes(const std::vector<uint64_t>& shape, size_t element_size, uint64_t* bytes) {
  *bytes = 0;
  for (const uint64_t extent : shape)
    if (extent == 0) return true;  // no elements, however large the other extents
  uint64_t n = element_size;
  for (const uint64_t extent : shape) {
    if (extent != 0 && n > std::numeric_limits<uint64_t>::max() / extent) return false;
    n *= extent;
  }
  *bytes = n;
  return true;
}

std::string ShapeString(const std::vector<uint64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

Status CheckMagicAndVersion(std::string_view bytes, const std::string& name) {
  if (bytes.size() < kPreambleBytes && bytes.substr(0, kMagicBytes) == std::string_view(kMagic, kMagicBytes))
    return Status::Error(name + ": byte " + std::to_string(bytes.size()) + ": truncated header: expected " +
                         std::to_string(kPreambleBytes) +
                         " bytes of magic, version and field count, the file has " +
                         std::to_string(bytes.size()));
  if (bytes.size() < kMagicBytes || bytes.substr(0, kMagicBytes) != std::string_view(kMagic, kMagicBytes))
    return Status::Error(name + ": byte 0: not a tensor file: expected the 12 bytes \"tensor_file\\0\"");
  const uint8_t major = static_cast<uint8_t>(bytes[kMagicBytes]),
                minor = static_cast<uint8_t>(bytes[kMagicBytes + 1]);
  if (major != kVersionMajor || minor != kVersionMinor)
    return Status::Error(name + ": byte 12: tensor file version " + std::to_string(major) + "." +
                         std::to_string(minor) + "; expected 1.0");
  return Status::Ok();
}

// One field header and its data; `index` and the field's name go into the messages. `data_left` is what
// the fields' data may still take: writers do not overlap fields, and a file whose fields all point at one
// large block would otherwise make the reader copy it once per field.
StatusOr<TensorField> ParseField(Cursor& cursor, std::string_view bytes, uint32_t index,
                                 uint64_t* data_left) {
  const std::string which = "field " + std::to_string(index);
  uint16_t name_length = 0, ndim = 0;
  uint8_t dtype_code = 0;
  uint64_t data_offset = 0;
  TensorField field;
  NACRE_RETURN_IF_ERROR(cursor.Read(&name_length, "the name length of " + which));
  NACRE_RETURN_IF_ERROR(cursor.ReadBytes(name_length, &field.name, "the name of " + which));
  const std::string named = which + " '" + field.name + "'";
  NACRE_RETURN_IF_ERROR(cursor.Read(&ndim, "the ndim of " + named));
  const size_t dtype_at = cursor.offset();
  NACRE_RETURN_IF_ERROR(cursor.Read(&dtype_code, "the dtype of " + named));
  if (dtype_code < kMinTensorDtype || dtype_code > kMaxTensorDtype)
    return cursor.Error(dtype_at, named + ": unknown dtype " + std::to_string(dtype_code) +
                                      "; expected 1 (uint8) to 11 (float64)");
  field.dtype = static_cast<TensorDtype>(dtype_code);
  NACRE_RETURN_IF_ERROR(cursor.Read(&data_offset, "the data offset of " + named));
  const size_t shape_at = cursor.offset();
  field.shape.resize(ndim);
  for (uint16_t d = 0; d < ndim; ++d)
    NACRE_RETURN_IF_ERROR(
        cursor.Read(&field.shape[d], "extent " + std::to_string(d) + " of the shape of " + named));

  uint64_t data_bytes = 0;
  if (!DataBytes(field.shape, DtypeSize(field.dtype), &data_bytes))
    return cursor.Error(shape_at, named + ": shape " + ShapeString(field.shape) + " of " +
                                      std::string(ToString(field.dtype)) + " holds more than 2^64 bytes");
  if (data_offset > bytes.size() || data_bytes > bytes.size() - data_offset)
    return cursor.Error(shape_at - 8, named + ": its data (" + std::to_string(data_bytes) +
                                          " bytes of shape " + ShapeString(field.shape) + " at offset " +
                                          std::to_string(data_offset) + ") runs past the end of the file (" +
                                          std::to_string(bytes.size()) + " bytes)");
  if (data_bytes > *data_left)
    return cursor.Error(
        shape_at - 8, named + ": its data (" + std::to_string(data_bytes) +
                          " bytes) overlaps other fields': the fields' data add up to more than the file's " +
                          std::to_string(bytes.size()) + " bytes");
  *data_left -= data_bytes;
  const auto* begin = reinterpret_cast<const uint8_t*>(bytes.data()) + data_offset;
  field.data.assign(begin, begin + data_bytes);
  return field;
}

Status CheckWritable(const TensorField& field) {
  const std::string named = "field '" + field.name + "'";
  if (field.name.size() > std::numeric_limits<uint16_t>::max())
    return Status::Error(named + ": the name is " + std::to_string(field.name.size()) +
                         " bytes; at most 65535 fit");
  if (field.shape.size() > std::numeric_limits<uint16_t>::max())
    return Status::Error(named + ": " + std::to_string(field.shape.size()) +
                         " dimensions; at most 65535 fit");
  const auto code = static_cast<uint8_t>(field.dtype);
  if (code < kMinTensorDtype || code > kMaxTensorDtype)
    return Status::Error(named + ": dtype code " + std::to_string(code) + " is not one of 1 to 11");
  uint64_t data_bytes = 0;
  const bool fits = DataBytes(field.shape, DtypeSize(field.dtype), &data_bytes);
  if (!fits || data_bytes != field.data.size())
    return Status::Error(named + ": " + std::to_string(field.data.size()) + " bytes of data; shape " +
                         ShapeString(field.shape) + " of " + std::string(ToString(field.dtype)) + " needs " +
                         (fits ? std::to_string(data_bytes) : std::string("more than 2^64")));
  return Status::Ok();
}

}  // namespace

size_t DtypeSize(TensorDtype dtype) {
  switch (dtype) {
    case TensorDtype::kUInt8:
    case TensorDtype::kInt8:
      return 1;
    case TensorDtype::kUInt16:
    case TensorDtype::kInt16:
    case TensorDtype::kFloat16:
      return 2;
    case TensorDtype::kUInt32:
    case TensorDtype::kInt32:
    case TensorDtype::kFloat32:
      return 4;
    case TensorDtype::kUInt64:
    case TensorDtype::kInt64:
    case TensorDtype::kFloat64:
      return 8;
  }
  return 0;  // not a dtype (only a cast of a bad code gets here)
}

std::string_view ToString(TensorDtype dtype) {
  switch (dtype) {
    case TensorDtype::kUInt8:
      return "uint8";
    case TensorDtype::kInt8:
      return "int8";
    case TensorDtype::kUInt16:
      return "uint16";
    case TensorDtype::kInt16:
      return "int16";
    case TensorDtype::kUInt32:
      return "uint32";
    case TensorDtype::kInt32:
      return "int32";
    case TensorDtype::kUInt64:
      return "uint64";
    case TensorDtype::kInt64:
      return "int64";
    case TensorDtype::kFloat16:
      return "float16";
    case TensorDtype::kFloat32:
      return "float32";
    case TensorDtype::kFloat64:
      return "float64";
  }
  return "invalid";
}

uint64_t TensorField::ElementCount() const {
  uint64_t n = 1;
  for (const uint64_t extent : shape) n *= extent;
  return n;
}

TensorField MakeTextField(std::string name, std::string_view text) {
  return MakeTensorField(std::move(name), {text.size()}, std::vector<uint8_t>(text.begin(), text.end()));
}

const TensorField* TensorFile::Find(std::string_view name) const {
  for (const TensorField& field : fields)
    if (field.name == name) return &field;
  return nullptr;
}

StatusOr<std::string> SerializeTensorFile(const TensorFile& file) {
  if (file.fields.size() > std::numeric_limits<uint32_t>::max())
    return Status::Error(std::to_string(file.fields.size()) + " fields; at most 2^32 - 1 fit");
  std::set<std::string_view> names;
  for (const TensorField& field : file.fields) {
    NACRE_RETURN_IF_ERROR(CheckWritable(field));
    if (!names.insert(field.name).second) return Status::Error("field '" + field.name + "' appears twice");
  }

  std::string out(kMagic, kMagicBytes);
  PutLe<uint8_t>(&out, kVersionMajor);
  PutLe<uint8_t>(&out, kVersionMinor);
  PutLe<uint32_t>(&out, static_cast<uint32_t>(file.fields.size()));
  std::vector<size_t> offset_at;  // where each field's data offset goes, known once the headers are written
  for (const TensorField& field : file.fields) {
    PutLe<uint16_t>(&out, static_cast<uint16_t>(field.name.size()));
    out += field.name;
    PutLe<uint16_t>(&out, static_cast<uint16_t>(field.shape.size()));
    PutLe<uint8_t>(&out, static_cast<uint8_t>(field.dtype));
    offset_at.push_back(out.size());
    PutLe<uint64_t>(&out, 0);
    for (const uint64_t extent : field.shape) PutLe<uint64_t>(&out, extent);
  }
  for (size_t i = 0; i < file.fields.size(); ++i) {
    out.resize((out.size() + kDataAlignment - 1) / kDataAlignment * kDataAlignment, '\0');
    PatchLe<uint64_t>(&out, offset_at[i], out.size());
    const std::vector<uint8_t>& data = file.fields[i].data;
    out.append(reinterpret_cast<const char*>(data.data()), data.size());
  }
  return out;
}

StatusOr<TensorFile> ParseTensorFile(std::string_view bytes, const std::string& name) {
  NACRE_RETURN_IF_ERROR(CheckMagicAndVersion(bytes, name));
  Cursor cursor(bytes, name);
  std::string skipped;
  NACRE_RETURN_IF_ERROR(cursor.ReadBytes(kMagicBytes + 2, &skipped, "the magic and version"));
  uint32_t count = 0;
  NACRE_RETURN_IF_ERROR(cursor.Read(&count, "the field count"));
  TensorFile file;
  std::set<std::string> names;
  uint64_t data_left = bytes.size();
  for (uint32_t i = 0; i < count; ++i) {
    const size_t field_at = cursor.offset();
    NACRE_ASSIGN_OR_RETURN(auto field, ParseField(cursor, bytes, i, &data_left));
    if (!names.insert(field.name).second)
      return cursor.Error(field_at,
                          "field " + std::to_string(i) + " '" + field.name + "': the name appears twice");
    file.fields.push_back(std::move(field));
  }
  return file;
}

Status WriteTensorFile(const std::string& path, const TensorFile& file) {
  auto bytes = SerializeTensorFile(file);
  if (!bytes.ok()) return bytes.status().WithContext(path);
  return WriteWholeFile(path, *bytes);
}

StatusOr<TensorFile> ReadTensorFile(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(auto bytes, ReadTextFile(path));
  return ParseTensorFile(bytes, path);
}

}  // namespace nacre::render
