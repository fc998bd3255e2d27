#include "sim/sim_link.h"

#include <algorithm>
#include <cmath>

namespace nacre::sim {

Status SimLinkTransport::Open() {
  if (connected_) return Status::Ok();
  rig_.ResetLink();
  pending_.clear();
  if (reconnects_ > 0 || rig_.now_s() > 0) ++reconnects_;
  connected_ = true;
  return Status::Ok();
}

StatusOr<size_t> SimLinkTransport::Read(std::span<uint8_t> buffer, int timeout_ms) {
  if (!connected_) return Status::Error(name() + ": not connected");
  const double tick = rig_.options().tick_s;
  const double deadline = rig_.now_s() + std::max(0, timeout_ms) * 1e-3;
  while (pending_.empty()) {
    std::vector<uint8_t> out = rig_.TakeOutput();
    pending_.insert(pending_.end(), out.begin(), out.end());
    if (rig_.TakeDisconnect()) {
      connected_ = false;
      pending_.clear();
      return Status::Error(name() + ": the simulated rig dropped the connection");
    }
    if (!pending_.empty() || rig_.now_s() >= deadline - 1e-12) break;
    // Jump straight to the next arrival when it is known, in whole ticks, but never past the deadline.
    const double next = rig_.NextOutputInS();
    double step = std::isfinite(next) ? std::max(tick, std::ceil(next / tick - 1e-9) * tick) : tick;
    step = std::min(step, std::max(tick, deadline - rig_.now_s()));
    rig_.Advance(step);
  }
  const size_t n = std::min(buffer.size(), pending_.size());
  std::copy_n(pending_.begin(), n, buffer.begin());
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(n));
  return n;
}

Status SimLinkTransport::Write(std::span<const uint8_t> bytes, int /*timeout_ms*/) {
  if (!connected_) return Status::Error(name() + ": not connected");
  rig_.Receive(bytes);
  return Status::Ok();
}

}  // namespace nacre::sim
