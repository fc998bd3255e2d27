// SimLinkTransport: a drivers::Transport straight into an in-process SimRig, with no thread and no clock:
// a Read() that waits advances the rig's simulated time (by at most the timeout, tick by tick, until bytes
// for the host arrive). The whole host-and-rig system then runs deterministically in one thread, which is
// what the fault-injection tests and the benchmark need. A disconnect fault makes the transport report the
// link gone; Open() reconnects (a new connection: in-flight bytes are lost).
#pragma once

#include <cstdint>
#include <vector>

#include "sim/rig.h"
#include "transport/transport.h"

namespace nacre::sim {

class SimLinkTransport final : public drivers::Transport {
 public:
  explicit SimLinkTransport(SimRig& rig) : rig_(rig) {}

  Status Open() override;
  void Close() override { connected_ = false; }
  bool is_connected() const override { return connected_; }
  StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) override;
  Status Write(std::span<const uint8_t> bytes, int timeout_ms) override;
  std::string name() const override { return "sim:in-process"; }
  int64_t NowUs() const override { return static_cast<int64_t>(rig_.now_s() * 1e6); }

  uint64_t reconnects() const { return reconnects_; }

 private:
  SimRig& rig_;
  bool connected_ = false;
  uint64_t reconnects_ = 0;
  std::vector<uint8_t> pending_;  // output taken from the rig but not yet read
};

}  // namespace nacre::sim
