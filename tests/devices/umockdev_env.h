// Helpers for tests that run the real libusb / libserialport code against devices faked by umockdev
// (see docs/rig.md, "How the drivers are tested"). umockdev's preload library must be loaded at process
// start, so the test re-executes itself under LD_PRELOAD once (marked by an environment variable, not by
// umockdev_in_mock_environment(), which stays false until a testbed exists).
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace nacre::testing {

inline constexpr int kSkipReturnCode = 77;  // CTest SKIP_RETURN_CODE for these tests

// Call first in main(). Returns only in the re-executed child (or if re-exec is impossible).
inline void ReexecUnderUmockdev(int argc, char** argv) {
  (void)argc;
  if (std::getenv("NACRE_UMOCKDEV_CHILD")) return;
  std::string preload = "libumockdev-preload.so.0";
  if (const char* old = std::getenv("LD_PRELOAD"); old && *old) preload = preload + ":" + old;
  setenv("LD_PRELOAD", preload.c_str(), 1);
  setenv("NACRE_UMOCKDEV_CHILD", "1", 1);
  execv("/proc/self/exe", argv);
}

}  // namespace nacre::testing
