// `nacre sim`: runs the simulated gonioreflectometer (devices, firmware and sample) as its own process,
// reachable over a Unix socket or a loopback TCP port. See docs/commands/sim.md.
#include <atomic>
#include <csignal>
#include <cstring>
#include <iostream>
#include <memory>
#include <optional>

#include "apps/nacre/cli.h"
#include "drivers/socket_transport.h"
#include "model/fast/fast_model.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "sim/faults.h"
#include "sim/rig.h"
#include "sim/server.h"

namespace nacre::cli {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_mount{-1};  // slot requested by SIGUSR1 (white tile) / SIGUSR2 (sample)

extern "C" void OnStopSignal(int) { g_stop.store(true); }
extern "C" void OnMountSignal(int sig) { g_mount.store(sig == SIGUSR1 ? 1 : 0); }

struct SimArgs {
  std::string paint;
  std::string model = "fast";
  std::string socket;
  std::string tcp;
  std::string link = "usb-fs";
  double speedup = 1;
  std::string faults;
  uint64_t seed = 1;
  bool white_sample = false;
  bool quiet = false;
};

void Run(const SimArgs& a) {
  if (a.socket.empty() == a.tcp.empty()) throw BadInput("sim: give exactly one of --socket PATH or --tcp 127.0.0.1:PORT");
  if (!(a.speedup > 0) || a.speedup > 1e5) throw BadInput("--speedup: " + std::to_string(a.speedup) + " is outside (0, 100000]");
  if (a.paint.empty() == !a.white_sample) {
    throw BadInput("sim: give --paint P.json, or --white to put a second white tile on the holder");
  }
  const drivers::SocketAddress address =
      ValueOrFail(drivers::ParseSocketAddress(a.socket.empty() ? "tcp:" + a.tcp : "unix:" + a.socket));
  sim::RigOptions options;
  options.faults = ValueOrFail(sim::ParseFaultSpec(a.faults));
  options.link_bytes_per_s = [&] {
    StatusOr<double> r = sim::LinkRateFromName(a.link);
    if (!r.ok()) throw BadInput("--link: " + r.status().message());
    return *r;
  }();
  options.seed = a.seed;
  std::string sample_name = "white tile";
  if (!a.paint.empty()) {
    const Paint paint = ValueOrFail(LoadPaint(a.paint));
    if (a.model == "fast") {
      StatusOr<std::unique_ptr<SpectralBrdf>> m = fast::MakeFastModel(paint, fast::FastModelOptions{});
      if (!m.ok()) throw BadInput(a.paint + ": " + m.status().message());
      options.sample = std::shared_ptr<const SpectralBrdf>(std::move(*m));
    } else if (a.model == "full") {
      auto m = MakeFullModel(paint);
      if (!m.ok()) throw BadInput(a.paint + ": " + m.status().message());
      options.sample = std::shared_ptr<const SpectralBrdf>(std::move(*m));
    } else {
      throw BadInput("--model: '" + a.model + "' (expected fast or full)");
    }
    sample_name = a.model + " model of " + (paint.name.empty() ? a.paint : paint.name);
  }
  sim::SimRig rig(options);
  drivers::SocketListener listener;
  const Status listening = listener.Listen(address);
  if (!listening.ok()) throw BadInput(listening.message());

  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sa.sa_handler = OnMountSignal;
  sigaction(SIGUSR1, &sa, nullptr);
  sigaction(SIGUSR2, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  std::cout << "nacre sim: listening on " << listener.address().ToString() << " (sample: " << sample_name
            << "; speed-up " << a.speedup << "x; link " << a.link << "; faults " << options.faults.ToString()
            << "; seed " << a.seed << ")" << std::endl;
  sim::ServerOptions server;
  server.speedup = a.speedup;
  if (!a.quiet) server.log = [](const std::string& line) { std::cerr << "nacre sim: " << line << std::endl; };
  server.on_tick = [&](sim::SimRig& r) {
    const int slot = g_mount.exchange(-1);
    if (slot < 0) return;
    r.hal().MountSlot(slot == 1 ? sim::HolderSlot::kWhiteTile : sim::HolderSlot::kSample);
    if (!a.quiet) std::cerr << "nacre sim: mounted the " << (slot == 1 ? "white tile" : "sample") << std::endl;
  };
  const Status s = sim::RunServer(rig, listener, server, g_stop);
  listener.Close();
  if (!s.ok()) throw InternalError(s.message());
  if (!a.quiet) std::cerr << "nacre sim: stopped at simulated t = " << rig.now_s() << " s" << std::endl;
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* sub = app.add_subcommand("sim", "Run the simulated rig (firmware, devices, sample) over a socket");
  sub->add_option("--paint", args->paint, "Paint composition (nacre.paint/1 JSON) to mount as the sample");
  sub->add_flag("--white", args->white_sample, "Mount a white tile as the sample (no paint)");
  sub->add_option("--model", args->model, "Paint model for the sample: fast (default) or full");
  sub->add_option("--socket", args->socket, "Listen on this Unix-domain socket path");
  sub->add_option("--tcp", args->tcp, "Listen on 127.0.0.1:PORT (loopback only)");
  sub->add_option("--speedup", args->speedup, "Simulated seconds per wall-clock second (default 1)");
  sub->add_option("--faults", args->faults, "Fault injection, e.g. corrupt=1e-3,drop=0.01,stall=theta_o:40");
  sub->add_option("--link", args->link, "Link byte-rate limit: usb-fs (default), uart-1m, uart-921600, unlimited");
  sub->add_option("--seed", args->seed, "Seed of the noise and fault generators (default 1)");
  sub->add_flag("--quiet", args->quiet, "Log nothing on stderr");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
