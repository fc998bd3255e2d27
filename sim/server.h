// The simulated rig's server loop, the body of `nacre sim`: listens on a Unix socket or loopback TCP port,
// serves one host connection at a time, and steps a SimRig in simulated time = wall time x speed-up.
// Bytes from the host go to the rig whatever they are (the firmware's decoder copes); a disconnect fault
// closes the connection, after which the next host may connect. Returns when *stop becomes true (set from
// a SIGTERM/SIGINT handler), closing the listener (which unlinks a Unix socket's path).
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "base/status.h"
#include "sim/rig.h"
#include "transport/socket_transport.h"

namespace nacre::sim {

struct ServerOptions {
  double speedup = 1;       // simulated seconds per wall-clock second
  double max_step_s = 1.0;  // at most this much simulated time per loop pass (bounds jitter)
  std::function<void(const std::string&)> log;  // one line per event (connections, faults); may be empty
  // Polled once per loop pass with the rig; lets the caller act on out-of-band requests (sample swap).
  std::function<void(SimRig&)> on_tick;
};

// The simulated time a loop pass advances the rig by, for `wall_s` of wall time since the last pass.
// Normally wall_s x speedup (at most max_step_s). While the rig renders an exposure's signal
// (SimHal::SignalPending) time runs at a tenth of the wall clock at most, and for no more than 50 ms
// per render (*render_spent_s, reset when no render runs): the firmware's 1 ms ticks then go on
// answering the host every 10 ms of wall time, and the exposure it waits for never reaches its
// spectrometer deadline (exposure + 100 ms). A render longer than 0.5 s stops time for the rest.
double SimulatedStepS(double wall_s, bool rendering, const ServerOptions& options, double* render_spent_s);

// Listens on an already bound listener and runs until *stop.
Status RunServer(SimRig& rig, drivers::SocketListener& listener, const ServerOptions& options,
                 const std::atomic<bool>& stop);

}  // namespace nacre::sim
