#include "sim/server.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <vector>

#include "firmware-host/protocol/errors.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"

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
  // Hosts that connect while another is served: each is answered, to its first request, with Error busy
  // (detail kBusyLinkInUse, docs/protocol.md) and then closed; one that says nothing for 2 s is closed.
  struct Refused {
    std::unique_ptr<drivers::SocketTransport> conn;
    proto::FrameDecoder decoder;
    std::chrono::steady_clock::time_point since;
  };
  std::vector<Refused> refused;
  auto refuse_others = [&] {
    StatusOr<std::unique_ptr<drivers::SocketTransport>> extra = listener.Accept(0);
    if (extra.ok() && *extra) {
      log("refused a second host: one is connected");
      refused.push_back({std::move(*extra), proto::FrameDecoder{}, Clock::now()});
    }
    for (auto it = refused.begin(); it != refused.end();) {
      bool done = Clock::now() - it->since > std::chrono::seconds(2);
      StatusOr<size_t> n = it->conn->Read(buffer, 0);
      if (!n.ok()) done = true;
      for (size_t i = 0; !done && i < *n; ++i) {
        proto::FrameDecoder::Result r;
        if (!it->decoder.Push(buffer[i], &r) || r.error != proto::ErrorCode::kOk) continue;
        std::array<uint8_t, proto::kMaxEncodedFrame> tx;
        const size_t len =
            proto::EncodeError(r.frame.header, proto::ErrorCode::kBusy, proto::kBusyLinkInUse, tx);
        (void)it->conn->Write(std::span<const uint8_t>(tx.data(), len), 100);
        done = true;
      }
      it = done ? refused.erase(it) : it + 1;
    }
  };
  while (!stop.load()) {
    if (options.on_tick) options.on_tick(rig);
    if (conn || !refused.empty()) refuse_others();
    if (!conn) {
      NACRE_ASSIGN_OR_RETURN(std::unique_ptr<drivers::SocketTransport> accepted, listener.Accept(2));
      if (accepted) {
        conn = std::move(accepted);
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
