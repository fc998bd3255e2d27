// NACRE_CHECK: the channel for bugs (a broken invariant inside Nacre), never for bad user input.
// A failed check prints the file, line, condition and any streamed state, then aborts.
//   NACRE_CHECK(mu > 0) << "mu = " << mu;
//   NACRE_CHECK_LE(a, b);   // prints both operands
#pragma once

#include <cstdlib>
#include <iostream>
#include <sstream>

namespace nacre::internal {

class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition) {
    stream_ << file << ":" << line << ": check failed: " << condition << " ";
  }
  [[noreturn]] ~CheckFailure() {
    std::cerr << stream_.str() << std::endl;
    std::abort();
  }
  std::ostream& stream() { return stream_; }

 private:
  std::ostringstream stream_;
};

}  // namespace nacre::internal

#define NACRE_CHECK(condition) \
  if (condition) {             \
  } else                       \
    ::nacre::internal::CheckFailure(__FILE__, __LINE__, #condition).stream()

#define NACRE_CHECK_OP(a, op, b) NACRE_CHECK((a)op(b)) << "(" << (a) << " vs " << (b) << ") "
#define NACRE_CHECK_EQ(a, b) NACRE_CHECK_OP(a, ==, b)
#define NACRE_CHECK_NE(a, b) NACRE_CHECK_OP(a, !=, b)
#define NACRE_CHECK_LT(a, b) NACRE_CHECK_OP(a, <, b)
#define NACRE_CHECK_LE(a, b) NACRE_CHECK_OP(a, <=, b)
#define NACRE_CHECK_GT(a, b) NACRE_CHECK_OP(a, >, b)
#define NACRE_CHECK_GE(a, b) NACRE_CHECK_OP(a, >=, b)
