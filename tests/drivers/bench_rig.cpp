// bench_rig: the host's cost per spectrum and the rig's sample rate with zero motion time.
//   1. Host overhead per sample: wall-clock time of Rig::Measure over the in-process link minus the time
//      spent inside the simulator (the transport calls), i.e. framing, retries logic, decoding, reassembly.
//   2. Samples per second (simulated time) for back-to-back spectra at one position with the shortest
//      integration, for each link rate, against the limit set by the bytes one spectrum puts on the link.
// Usage: bench_rig [samples=200]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "drivers/rig.h"
#include "sim/rig.h"
#include "sim/sim_link.h"
#include "tests/bench_timing.h"

namespace nacre {
namespace {

using Clock = std::chrono::steady_clock;

// Counts the wall time spent inside the wrapped transport (the simulator's work).
class TimedTransport final : public drivers::Transport {
 public:
  explicit TimedTransport(drivers::Transport& inner) : inner_(inner) {}
  Status Open() override { return inner_.Open(); }
  void Close() override { inner_.Close(); }
  bool is_connected() const override { return inner_.is_connected(); }
  StatusOr<size_t> Read(std::span<uint8_t> b, int t) override {
    const auto t0 = Clock::now();
    StatusOr<size_t> r = inner_.Read(b, t);
    inside_s += std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
  }
  Status Write(std::span<const uint8_t> b, int t) override {
    const auto t0 = Clock::now();
    Status s = inner_.Write(b, t);
    inside_s += std::chrono::duration<double>(Clock::now() - t0).count();
    return s;
  }
  std::string name() const override { return inner_.name(); }
  double inside_s = 0;

 private:
  drivers::Transport& inner_;
};

using nacre::bench::Median;

int Run(int samples) {
  std::printf(
      "| link | shutter | link rate (B/s) | bytes per spectrum (to host) | link limit (spectra/s) | measured "
      "(spectra/s, simulated) | host overhead per spectrum (us, median) |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|\n");
  for (const bool hold_open : {false, true})
    for (const char* link_name : {"unlimited", "usb-fs", "uart-1m", "uart-921600"}) {
      sim::RigOptions o;
      o.link_bytes_per_s = *sim::LinkRateFromName(link_name);
      sim::SimRig rig(o);
      sim::SimLinkTransport link(rig);
      TimedTransport timed(link);
      drivers::Rig host(timed);
      if (!host.Connect().ok() || !host.Home().ok() || !host.SetLamp(true).ok()) {
        std::fprintf(stderr, "bring-up failed\n");
        return 1;
      }
      const double min_ms = host.info().config.min_integration_us * 1e-3;
      // Held open, the firmware skips its shutter travel time before each measurement.
      if (hold_open && !host.SetShutter(true).ok()) return 1;
      (void)host.Measure(min_ms, 1);  // warm
      std::vector<double> overhead_us;
      const uint64_t bytes0 = rig.link_stats().to_host_bytes;
      const double t0 = rig.now_s();
      for (int i = 0; i < samples; ++i) {
        const double inside0 = timed.inside_s;
        const auto w0 = Clock::now();
        StatusOr<drivers::Spectrum> s = host.Measure(min_ms, 1);
        const double wall = std::chrono::duration<double>(Clock::now() - w0).count();
        if (!s.ok()) {
          std::fprintf(stderr, "measure failed: %s\n", s.status().message().c_str());
          return 1;
        }
        overhead_us.push_back((wall - (timed.inside_s - inside0)) * 1e6);
      }
      const double sim_s = rig.now_s() - t0;
      const double bytes = static_cast<double>(rig.link_stats().to_host_bytes - bytes0) / samples;
      const double rate = o.link_bytes_per_s;
      std::printf("| %s | %s | %.0f | %.0f | %s | %.1f | %.1f |\n", link_name,
                  hold_open ? "held open" : "per measurement", rate, bytes,
                  rate > 0 ? std::to_string(static_cast<int>(rate / bytes)).c_str() : "-", samples / sim_s,
                  Median(overhead_us));
    }
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) { return nacre::Run(argc > 1 ? std::atoi(argv[1]) : 200); }
