// Status and StatusOr: how Nacre's libraries report bad input without exceptions crossing a library
// boundary. A Status is either OK or carries one human-readable message that names the offending field,
// byte or value and what was expected ("layers[1].flakes[0].pvc: 1.7 is outside [0, 1)").
// Bugs are not reported this way: they are NACRE_CHECK failures (check.h).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "base/check.h"

namespace nacre {

class Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return Status(); }
  static Status Error(std::string message) { return Status(std::move(message), true); }

  bool ok() const { return !error_; }
  const std::string& message() const { return message_; }

  // Prefixes the message with a location, e.g. Status::Error("1.7 is outside").WithContext("pvc")
  // gives "pvc: 1.7 is outside".
  Status WithContext(const std::string& where) const { return ok() ? *this : Error(where + ": " + message_); }

 private:
  Status(std::string message, bool error) : message_(std::move(message)), error_(error) {}
  std::string message_;
  bool error_ = false;
};

template <typename T>
class StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT
    NACRE_CHECK(!status_.ok()) << "StatusOr built from an OK status without a value";
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    NACRE_CHECK(ok()) << status_.message();
    return *value_;
  }
  T& value() & {
    NACRE_CHECK(ok()) << status_.message();
    return *value_;
  }
  T&& value() && {
    NACRE_CHECK(ok()) << status_.message();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace nacre

// Returns early from a function returning Status or StatusOr when `expr` (a Status) is not OK.
#define NACRE_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::nacre::Status nacre_status_ = (expr);        \
    if (!nacre_status_.ok()) return nacre_status_; \
  } while (0)

// Declares or assigns `lhs` from `expr` (a StatusOr), or returns its error early from a function returning
// Status or StatusOr:
//   NACRE_ASSIGN_OR_RETURN(Paint paint, LoadPaint(path));
//   NACRE_ASSIGN_OR_RETURN(auto grid, WavelengthGrid::FromValues(nm));
// `lhs` receives the value itself (not a StatusOr). One per line (the temporary is named after it).
// (The expression may hold commas; `lhs` may not.)
#define NACRE_ASSIGN_OR_RETURN(lhs, ...) \
  NACRE_ASSIGN_OR_RETURN_IMPL_(NACRE_STATUS_CONCAT_(nacre_statusor_, __LINE__), lhs, __VA_ARGS__)
#define NACRE_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, ...) \
  auto tmp = (__VA_ARGS__);                         \
  if (!tmp.ok()) return tmp.status();               \
  lhs = std::move(tmp).value()
#define NACRE_STATUS_CONCAT_(a, b) NACRE_STATUS_CONCAT_IMPL_(a, b)
#define NACRE_STATUS_CONCAT_IMPL_(a, b) a##b
