// `nacre sim`: runs the simulated gonioreflectometer (devices, firmware and sample) as its own process,
// reachable over a Unix socket or a loopback TCP port. See docs/commands/sim.md.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "apps/nacre/cli.h"
#include "base/text_file.h"
#include "base/threads.h"
#include "drivers/scan/plan.h"
#include "model/core/brdf_cache.h"
#include "model/fast/fast_model.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "sim/faults.h"
#include "sim/rig.h"
#include "sim/server.h"
#include "transport/socket_transport.h"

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
  // --model full
  double target_rel_error = 0.01;
  std::string cache_dir;  // empty: $XDG_CACHE_HOME/nacre/full-model, else ~/.cache/nacre/full-model
  bool no_cache = false;
  bool prefill_astm = false;
  std::string prefill_plan;
  int threads = 0;
};

// The full model's cache entries are evaluated on a grid of this step (model/core/brdf_cache.h): the
// simulated arms stop up to about 0.01° from the commanded angle (backlash and the position loop's dead
// band, sim/devices.h), so the geometries of a scan measured again, and those of --prefill-*, land on the
// same grid points. Moving a geometry by half a step, 0.025°, changes the example paints' BRDF by at most
// 0.3 % (docs/rig.md), below the 1 % statistical error asked of the model.
constexpr double kFullModelSnapDeg = 0.05;

std::string DefaultCacheDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0') {
    return std::string(x) + "/nacre/full-model";
  }
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0')
    return std::string(h) + "/.cache/nacre/full-model";
  return ".nacre-cache/full-model";
}

// The full model as the rig measures it: Monte Carlo with explicit flakes, traced through the rig's
// source and detector cones, to the target relative error, behind the disk cache. Make(threads) builds it
// (its values do not depend on the thread count); the cache's identity, made once with the first model,
// holds everything the values depend on: the model's revision, its options, the aperture and the paint
// (its JSON re-serialised, so that spacing and key order do not matter).
class FullModelSample {
 public:
  FullModelSample(const SimArgs& a, const Paint& paint, const ApertureOptions& aperture)
      : a_(a), paint_(paint) {
    mc_.cone_half_angle_deg = aperture.detector_half_angle_deg;
    mc_.source_half_angle_deg = aperture.source_half_angle_deg;
    mc_.target_rel_error = a.target_rel_error;
    // The target, not a path count, ends a run: 1 % on the 1° detector cone takes about 1.6e8 paths for
    // the demo's pearl (docs/rig.md), beyond the model's default limit of 2^24.
    mc_.max_paths = 1ull << 34;
    mc_.progress = !a.quiet;
  }

  std::shared_ptr<const SpectralBrdf> Make(int threads) {
    MonteCarloOptions mc = mc_;
    mc.threads = threads;
    auto model = MakeFullModel(paint_, mc);
    if (!model.ok()) throw BadInput(a_.paint + ": " + model.status().message());
    std::shared_ptr<const SpectralBrdf> full(std::move(*model));
    if (a_.no_cache) return full;
    if (!cache_) cache_ = CacheOptions(full->wavelengths_nm());
    auto cached = DiskCachedBrdf::Create(full, *cache_);
    if (!cached.ok()) throw BadInput("--cache: " + cached.status().message());
    return std::shared_ptr<const SpectralBrdf>(std::move(*cached));
  }

 private:
  BrdfCacheOptions CacheOptions(const std::vector<double>& wavelengths_nm) const {
    std::ostringstream id;
    id.precision(17);
    id << "nacre full model, revision " << kFullModelRevision << "; explicit flakes, "
       << ToString(mc_.placement) << " placement; seed " << mc_.seed << "; target relative error "
       << mc_.target_rel_error << "; paths " << mc_.min_paths << ".." << mc_.max_paths << " in batches of "
       << mc_.paths_per_batch << " x " << mc_.batches_per_round << "; cell " << mc_.cell_um
       << " um; dispersion " << mc_.dispersion_tolerance << "; max events " << mc_.max_events
       << "; source cone " << mc_.source_half_angle_deg << " deg, detector cone " << mc_.cone_half_angle_deg
       << " deg; wavelengths";
    for (double nm : wavelengths_nm) id << ' ' << nm;
    const std::string text = ValueOrFail(ReadTextFile(a_.paint));
    id << "\npaint " << nlohmann::json::parse(text).dump();  // LoadPaint has parsed it already
    BrdfCacheOptions co;
    co.dir = a_.cache_dir.empty() ? DefaultCacheDir() : a_.cache_dir;
    co.identity = id.str();
    co.snap_deg = kFullModelSnapDeg;
    return co;
  }

  const SimArgs& a_;
  const Paint& paint_;
  MonteCarloOptions mc_;
  std::optional<BrdfCacheOptions> cache_;
};

// Computes (or reads from the cache) the sample at a plan's geometries before the rig listens: one Monte
// Carlo run per incidence serves all of its detector positions, where asking one geometry at a time,
// as the scan does, costs a run each.
void Prefill(const SpectralBrdf& sample, const scan::ScanPlan& plan, bool quiet) {
  std::vector<SpectralBrdf::Query> queries;
  for (const Geometry& g : plan.geometries) {
    const Vector3 wi = DirectionFromDeg(g.in), wo = DirectionFromDeg(g.out);
    if (wi.z() > 0 && wo.z() > 0) queries.push_back({wi, wo});
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> f(queries.size() * sample.wavelengths_nm().size());
  sample.EvalBatch(queries, f, {});
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!quiet) {
    std::cerr << "\nnacre sim: " << plan.name << ": the full model at " << queries.size() << " geometries in "
              << s << " s" << std::endl;
  }
}

void Run(const SimArgs& a) {
  if (a.socket.empty() == a.tcp.empty())
    throw BadInput("sim: give exactly one of --socket PATH or --tcp 127.0.0.1:PORT");
  if (!(a.speedup > 0) || a.speedup > 1e5)
    throw BadInput("--speedup: " + std::to_string(a.speedup) + " is outside (0, 100000]");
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
    if (a.model != "full" &&
        (a.prefill_astm || !a.prefill_plan.empty() || !a.cache_dir.empty() || a.no_cache)) {
      throw BadInput("--prefill-astm, --prefill-plan, --cache and --no-cache go with --model full");
    }
    const Paint paint = ValueOrFail(LoadPaint(a.paint));
    if (a.model == "fast") {
      StatusOr<std::unique_ptr<SpectralBrdf>> m = fast::MakeFastModel(paint, fast::FastModelOptions{});
      if (!m.ok()) throw BadInput(a.paint + ": " + m.status().message());
      options.sample = std::shared_ptr<const SpectralBrdf>(std::move(*m));
    } else if (a.model == "full") {
      // Before listening the model may take every core; while serving it leaves one to the rig's loop,
      // which must keep answering the host's requests (200 ms each) during a run.
      if (a.no_cache && (a.prefill_astm || !a.prefill_plan.empty())) {
        throw BadInput("--prefill-astm and --prefill-plan keep their values in the cache; drop --no-cache");
      }
      const int hw = ThreadCount(0);
      FullModelSample full(a, paint, options.aperture);
      std::shared_ptr<const SpectralBrdf> prefill = full.Make(a.threads);
      if (a.prefill_astm) Prefill(*prefill, scan::AstmE2194Plan(), a.quiet);
      if (!a.prefill_plan.empty()) {
        StatusOr<scan::ScanPlan> plan = scan::LoadPlanFile(a.prefill_plan);
        if (!plan.ok()) throw BadInput("--prefill-plan: " + plan.status().message());
        Prefill(*prefill, *plan, a.quiet);
      }
      if (!a.quiet && !a.no_cache) {
        const auto c = static_cast<const DiskCachedBrdf&>(*prefill).counters();
        std::cerr << "nacre sim: full-model cache: " << c.hits << " read, " << c.misses << " computed"
                  << std::endl;
      }
      options.sample = full.Make(a.threads > 0 ? a.threads : std::max(1, hw - 1));
      options.sample_includes_aperture = true;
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
    if (!a.quiet)
      std::cerr << "nacre sim: mounted the " << (slot == 1 ? "white tile" : "sample") << std::endl;
  };
  const Status s = sim::RunServer(rig, listener, server, g_stop);
  listener.Close();
  if (!s.ok()) throw InternalError(s.message());
  if (!a.quiet) std::cerr << "nacre sim: stopped at simulated t = " << rig.now_s() << " s" << std::endl;
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* sub =
      app.add_subcommand("sim", "Run the simulated rig (firmware, devices, sample) over a socket");
  AddPaintOption(sub, &args->paint, "paint composition (nacre.paint/1 JSON) to mount as the sample");
  sub->add_flag("--white", args->white_sample, "Mount a white tile as the sample (no paint)");
  sub->add_option(
      "--model", args->model,
      "Paint model for the sample: fast (default) or full (Monte Carlo with explicit flakes, through "
      "the rig's aperture, kept in a cache on disk)");
  sub->add_option("--target-rel-error", args->target_rel_error,
                  "--model full: relative standard error of each geometry's value (default 0.01)")
      ->check(NumberIn(0, 0.5, Ends::kOpenBelow));
  sub->add_option("--cache", args->cache_dir,
                  "--model full: cache directory (default $XDG_CACHE_HOME/nacre/full-model or "
                  "~/.cache/nacre/full-model)");
  sub->add_flag("--no-cache", args->no_cache, "--model full: keep nothing on disk");
  sub->add_flag("--prefill-astm", args->prefill_astm,
                "--model full: compute the ASTM E2194 geometries before listening (one run for all six)");
  sub->add_option("--prefill-plan", args->prefill_plan,
                  "--model full: compute a plan's geometries (nacre.plan/1) before listening");
  AddThreadsOption(sub, &args->threads, "--model full: threads of the Monte Carlo model (0: all)");
  sub->add_option("--socket", args->socket, "Listen on this Unix-domain socket path");
  sub->add_option("--tcp", args->tcp, "Listen on 127.0.0.1:PORT (loopback only)");
  sub->add_option("--speedup", args->speedup, "Simulated seconds per wall-clock second (default 1)");
  sub->add_option("--faults", args->faults, "Fault injection, e.g. corrupt=1e-3,drop=0.01,stall=theta_o:40");
  sub->add_option("--link", args->link,
                  "Link byte-rate limit: usb-fs (default), uart-1m, uart-921600, unlimited");
  sub->add_option("--seed", args->seed, "Seed of the noise and fault generators (default 1)");
  sub->add_flag("--quiet", args->quiet, "Log nothing on stderr");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
