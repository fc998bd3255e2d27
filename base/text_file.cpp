#include "base/text_file.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

namespace nacre {

StatusOr<std::string> ReadTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return Status::Error(path + ": is a directory; expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return Status::Error(path + ": cannot read the file");
  return text.str();
}

Status WriteWholeFile(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Status::Error(path + ": cannot open the file for writing");
  out.write(bytes.data(), std::streamsize(bytes.size()));
  out.close();
  if (!out) return Status::Error(path + ": cannot write the file");
  return Status::Ok();
}

std::string LineColumnAt(std::string_view text, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < std::min(offset, text.size()); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

std::string JsonSyntaxError(std::string_view text, size_t byte, const std::string& what) {
  std::string detail = what;
  const size_t at = detail.find("syntax error");
  if (at != std::string::npos) detail = detail.substr(at);
  return LineColumnAt(text, byte > 0 ? byte - 1 : 0) + ": JSON " + detail;
}

std::string JsonNumberOutOfRange(std::string_view text, const std::string& what) {
  std::string detail = what;
  const size_t q1 = detail.find('\'');
  const size_t q2 = q1 == std::string::npos ? q1 : detail.find('\'', q1 + 1);
  std::string where;
  if (q2 != std::string::npos) {
    const size_t at = text.find(detail.substr(q1 + 1, q2 - q1 - 1));
    if (at != std::string_view::npos) where = LineColumnAt(text, at) + ": ";
    detail = detail.substr(q1, q2 - q1 + 1);
  }
  return where + "JSON number " + detail + " is out of range; expected a finite number";
}

}  // namespace nacre
