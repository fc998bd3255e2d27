#include "sim/server.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

namespace nacre::sim {

double SimulatedStepS(double wall_s, bool rendering, const ServerOptions& options, double* render_spent_s) {
  constexpr double kRenderSpeedup = 0.1, kRenderBudgetS = 0.05;
  if (!rendering) {
    *render_spent_s = 0;
    return wall_s * options.speedup;
  }
  const double step = std::clamp(
      std::min(wall_s * std::min(options.speedup, kRenderSpeedup), kRenderBudgetS - *render_spent_s), 0.0,
      options.max_step_s);
  *render_spent_s += step;
  return step;
}

Status RunServer(SimRig& rig, drivers::SocketListener& listener, const ServerOptions& options,
                 const std::atomic<bool>& stop) {
  NACRE_CHECK_GT(options.speedup, 0);
  auto log = [&](const std::string& line) {
    if (options.log) options.log(line);
  };
  using Clock = std::chrono::steady_clock;
  Clock::time_point last = Clock::now();
  double debt_s = 0;  // simulated time owed to the rig
  double render_spent_s = 0;
  rig.hal().SetHoldExposureWhileRendering(true);  // keep answering while a sample renders (sim/rig.h)
  auto advance_time = [&] {
    const Clock::time_point now = Clock::now();
    const bool rendering = rig.hal().SignalPending();
    if (rendering) debt_s = 0;  // no catching up afterwards on the time held back
    debt_s += SimulatedStepS(std::chrono::duration<double>(now - last).count(), rendering, options,
                             &render_spent_s);
    last = now;
    const double step = std::min(debt_s, options.max_step_s);
    rig.Advance(step);
    debt_s = std::min(debt_s - step, options.max_step_s);  // if the CPU cannot keep up, time slows down
  };
  std::unique_ptr<drivers::SocketTransport> conn;
  std::vector<uint8_t> buffer(4096);
  while (!stop.load()) {
    if (options.on_tick) options.on_tick(rig);
    if (!conn) {
      StatusOr<std::unique_ptr<drivers::SocketTransport>> accepted = listener.Accept(2);
      if (!accepted.ok()) return accepted.status();
      if (*accepted) {
        conn = std::move(*accepted);
        rig.ResetLink();
        log("host connected on " + listener.address().ToString());
      }
      advance_time();
      rig.TakeOutput();  // nobody to hear it
      continue;
    }
    // Wait briefly for host bytes; 1 ms keeps the rig's answers prompt at any speed-up.
    StatusOr<size_t> n = conn->Read(buffer, 1);
    if (!n.ok()) {
      log("host disconnected (" + n.status().message() + ")");
      conn.reset();
      continue;
    }
    if (*n > 0) rig.Receive(std::span<const uint8_t>(buffer.data(), *n));
    advance_time();
    const std::vector<uint8_t> out = rig.TakeOutput();
    if (!out.empty()) {
      const Status s = conn->Write(out, 1000);
      if (!s.ok()) {
        log("host disconnected (" + s.message() + ")");
        conn.reset();
        continue;
      }
    }
    if (rig.TakeDisconnect()) {
      log("fault injection: dropping the host connection at t = " + std::to_string(rig.now_s()) + " s");
      conn.reset();
    }
  }
  conn.reset();
  listener.Close();
  return Status::Ok();
}

}  // namespace nacre::sim
