#include "transport/transport.h"

#include <chrono>

namespace nacre::drivers {

int64_t SteadyNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The in-process simulator's link overrides it with its simulated time.
int64_t Transport::NowUs() const { return SteadyNowUs(); }

}  // namespace nacre::drivers
