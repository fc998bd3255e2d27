// Reading a whole input file (a paint, a CSV table, a plan, a sample sidecar): the one place that turns a
// path into its text or into the message naming what is wrong with it.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "base/status.h"

namespace nacre {

// The file's bytes, or an error naming the path: "PATH: is a directory; expected a file", "PATH: cannot
// open the file", "PATH: cannot read the file". (A directory opens and reads as empty on Linux, which
// the parsers would then report as an empty document or a syntax error.)
StatusOr<std::string> ReadTextFile(const std::string& path);

// Writes `bytes` to the file (created or truncated), or an error naming the path: "PATH: cannot open the
// file for writing", "PATH: cannot write the file".
Status WriteWholeFile(const std::string& path, std::string_view bytes);

// "line L, column C" (1-based) of the byte at `offset` of `text`.
std::string LineColumnAt(std::string_view text, size_t offset);

// A JSON parser's syntax error in `text` as the documents' messages give it: "line L, column C: JSON syntax
// error while parsing value - unexpected end of input; expected ...", from nlohmann::json::parse_error's
// byte (1-based offset where parsing failed) and what() (its "[json.exception...] parse error at ..."
// prefix dropped).
std::string JsonSyntaxError(std::string_view text, size_t byte, const std::string& what);

// A number literal in `text` too large for a double ("1e999"), from nlohmann::json::out_of_range's what()
// ("... number overflow parsing '1e999'"): "line L, column C: JSON number '1e999' is out of range; expected
// a finite number", located at the literal's first occurrence.
std::string JsonNumberOutOfRange(std::string_view text, const std::string& what);

}  // namespace nacre
