// bench_transports: spectra per second through the real USB backend (UsbTransport, libusb) and the real
// serial backend (SerialTransport, libserialport) with zero motion time, against the link limit.
//
// The simulated rig (firmware and all) runs behind umockdev fakes (FakeUsbRig, FakeSerialRig) in real time
// (speed-up 1, after a fast bring-up), its link modelled at the line's byte rate. At one position, with the
// shutter held open, the host takes back-to-back spectra at the shortest integration time (Rig::Measure,
// 1 scan). The link limit is the line's byte rate divided by the bytes one spectrum puts on it, counted as
// framed on the wire:
//   - USB 2.0 full speed, bulk: at most 19 transactions of 64 bytes per 1 ms frame, 1 216 000 B/s (USB 2.0
//     specification, table 5-9), shared by both directions (the bus is half duplex): limit = rate /
//     (bytes to host + bytes to device) per spectrum;
//   - UART: baud / (1 start + data + parity + stop bits) bytes per second in each direction (full duplex):
//     limit = rate / bytes to host per spectrum.
// umockdev stands in for the kernel and the bus: the figures are the host's real library paths plus the
// modelled line, not a measurement of a real cable.
//
// Usage: bench_transports [spectra_per_run=100] [runs=5]   (re-executes itself under umockdev's preload)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "drivers/rig.h"
#include "drivers/serial/serial_transport.h"
#include "drivers/usb/usb_transport.h"
#include "tests/bench_timing.h"
#include "tests/devices/fake_serial_rig.h"
#include "tests/devices/fake_usb_rig.h"
#include "tests/devices/sim_endpoint.h"
#include "tests/devices/umockdev_env.h"

namespace nacre {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kUsbFullSpeedBulkBytesPerS = 19 * 64 * 1000.0;  // USB 2.0 spec, table 5-9

struct Row {
  std::string transport, line;
  double line_bytes_per_s = 0;
  bool shared_bus = false;
  double bytes_to_host = 0, bytes_to_device = 0;  // per spectrum
  double limit = 0;                               // spectra/s
  std::vector<double> rates;                      // spectra/s, one per run
};

// Brings the rig up fast, then measures `runs` runs of `n` spectra in real time.
bool Measure(drivers::Transport& transport, testing::SimEndpoint& device, int n, int runs, Row* row) {
  if (Status s = transport.Open(); !s.ok()) {
    std::fprintf(stderr, "%s: %s\n", row->transport.c_str(), s.message().c_str());
    return false;
  }
  drivers::RigOptions ro;
  ro.watchdog_ms = 600000;  // the bring-up runs at 400x: 5 s of simulated quiet would be 12 ms
  drivers::Rig rig(transport, ro);
  Status s = rig.Connect();
  if (s.ok()) s = rig.Home();
  if (s.ok()) s = rig.SetLamp(true);
  if (s.ok()) s = rig.SetShutter(true);  // held open: no shutter travel before each spectrum
  if (!s.ok()) {
    std::fprintf(stderr, "%s: bring-up: %s\n", row->transport.c_str(), s.message().c_str());
    return false;
  }
  device.set_speedup(1);
  const double min_ms = rig.info().config.min_integration_us * 1e-3;
  for (int i = 0; i < 5; ++i) (void)rig.Measure(min_ms, 1);  // warm
  auto stats = [&device] { return device.WithRig([](sim::SimRig& r) { return r.link_stats(); }); };
  const sim::SimRig::LinkStats before = stats();
  for (int r = 0; r < runs; ++r) {
    const auto t0 = Clock::now();
    for (int i = 0; i < n; ++i) {
      StatusOr<drivers::Spectrum> sp = rig.Measure(min_ms, 1);
      if (!sp.ok()) {
        std::fprintf(stderr, "%s: measure: %s\n", row->transport.c_str(), sp.status().message().c_str());
        return false;
      }
    }
    row->rates.push_back(n / std::chrono::duration<double>(Clock::now() - t0).count());
  }
  const sim::SimRig::LinkStats after = stats();
  const double total = static_cast<double>(n) * runs;
  row->bytes_to_host = static_cast<double>(after.to_host_bytes - before.to_host_bytes) / total;
  row->bytes_to_device = static_cast<double>(after.to_device_bytes - before.to_device_bytes) / total;
  const double per_spectrum =
      row->shared_bus ? row->bytes_to_host + row->bytes_to_device : row->bytes_to_host;
  row->limit = row->line_bytes_per_s / per_spectrum;
  const auto& cs = rig.client().stats();
  if (cs.retries || cs.bad_frames || cs.reconnects)
    std::fprintf(stderr, "%s: %llu retries, %llu bad frames, %llu reconnects (expected none)\n",
                 row->transport.c_str(), static_cast<unsigned long long>(cs.retries),
                 static_cast<unsigned long long>(cs.bad_frames),
                 static_cast<unsigned long long>(cs.reconnects));
  return true;
}

sim::RigOptions RigAt(double line_bytes_per_s) {
  sim::RigOptions o;
  o.link_bytes_per_s = line_bytes_per_s;
  o.seed = 3;
  return o;
}

int Run(int n, int runs) {
  std::vector<Row> rows;
  {
    Row row;
    row.transport = "usb (libusb)";
    row.line = "USB 2.0 full-speed bulk";
    row.line_bytes_per_s = kUsbFullSpeedBulkBytesPerS;
    row.shared_bus = true;
    auto device = std::make_shared<testing::SimEndpoint>(RigAt(row.line_bytes_per_s), 400);
    testing::FakeUsbRig usb(device, "SIM-00001");
    drivers::UsbTransport t({drivers::kRigUsbVid, drivers::kRigUsbPid, "SIM-00001"});
    if (!Measure(t, *device, n, runs, &row)) return 1;
    rows.push_back(row);
  }
  for (const int baud : {1000000, 921600}) {
    Row row;
    row.transport = "serial (libserialport)";
    row.line = "UART " + std::to_string(baud) + " baud 8N1";
    row.line_bytes_per_s = baud / 10.0;
    auto device = std::make_shared<testing::SimEndpoint>(RigAt(row.line_bytes_per_s), 400);
    testing::FakeSerialRig serial(device, "SIM-00002");
    drivers::SerialTransport t("serial:SIM-00002", {baud, 8, 'N', 1, drivers::FlowControl::kNone});
    if (!Measure(t, *device, n, runs, &row)) return 1;
    rows.push_back(row);
  }
  std::printf("%d runs of %d spectra each (shortest integration, 1 scan, shutter held open, no motion)\n\n",
              runs, n);
  std::printf(
      "| transport | line | line rate (B/s) | bytes per spectrum (to host + to device) | link limit "
      "(spectra/s) | "
      "measured (spectra/s, median [min, max]) | ratio to limit |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const double med = nacre::bench::Median(r.rates);
    std::printf("| %s | %s | %.0f | %.0f + %.0f | %.1f | %.1f [%.1f, %.1f] | %.2f |\n", r.transport.c_str(),
                r.line.c_str(), r.line_bytes_per_s, r.bytes_to_host, r.bytes_to_device, r.limit, med,
                *std::min_element(r.rates.begin(), r.rates.end()),
                *std::max_element(r.rates.begin(), r.rates.end()), med / r.limit);
  }
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) {
  nacre::testing::ReexecUnderUmockdev(argc, argv);
  const int n = argc > 1 ? std::atoi(argv[1]) : 100;
  const int runs = argc > 2 ? std::atoi(argv[2]) : 5;
  if (n < 1 || runs < 1) {
    std::fprintf(stderr, "usage: bench_transports [spectra_per_run>=1] [runs>=1]\n");
    return 2;
  }
  return nacre::Run(n, runs);
}
