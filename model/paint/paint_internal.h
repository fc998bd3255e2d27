// Internal to model/paint (not a public header): the helpers paint.cpp and paint_schema.cpp share, and
// the JSON Schema validation, kept in its own file because valijson's templates are slow to compile.
#pragma once

#include <charconv>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "base/status.h"
#include "model/paint/paint.h"

namespace nacre::paint_internal {

using json = nlohmann::json;

inline std::string Num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// For computed values (sums, products): 6 significant digits.
inline std::string Short(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

inline std::string Key(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
inline std::string Index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }
inline std::string Where(const std::string& path) { return path.empty() ? "(document)" : path; }

inline std::string TypeName(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return "a value";
  }
}

// Shows a value in a message: numbers and short strings as they are, containers by type.
inline std::string Show(const json& v) {
  if (v.is_number() || v.is_boolean() || v.is_null()) return v.dump();
  if (v.is_string()) {
    std::string s = v.dump();
    if (s.size() > 40) s = s.substr(0, 37) + "...\"";
    return s;
  }
  return TypeName(v);
}

// Validates a parsed document against data/schema/paint.schema.json (compiled in); the first finding,
// as "path: what was expected".
Status ValidatePaintSchema(const json& doc);
// PaintNumberFields of a parsed document.
std::vector<PaintNumberField> NumberFieldsOf(const json& doc);

}  // namespace nacre::paint_internal
