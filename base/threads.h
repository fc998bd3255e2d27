// The one meaning of a thread-count option across Nacre: a positive value is that many threads, 0 (or a
// negative value) all the machine's hardware threads, and never fewer than one.
#pragma once

#include <algorithm>
#include <thread>

namespace nacre {

inline int ThreadCount(int option) {
  return option > 0 ? option : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace nacre
