// `nacre rig`: manual control of a rig over any transport (socket, serial port, USB; transport_options.h):
// identify, home, move, lamp, measure, status, clear-faults. See docs/commands/rig.md.
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <memory>

#include "apps/nacre/cli.h"
#include "apps/nacre/transport_options.h"
#include "base/csv.h"
#include "drivers/rig.h"
#include "firmware-host/protocol/units.h"

namespace nacre::cli {
namespace {

struct RigArgs {
  TransportArgs transport;
  int timeout_ms = 200;
  std::vector<double> pose;  // move
  double integration_ms = 100;
  int averages = 1;
  bool dark = false;
  bool lamp_first = false;
  std::string lamp_state;
};

// Rig errors (refused commands, faults, timeouts) are failures of the operation: one line naming the error,
// exit status 1 (not reported as an internal error, which they are not).
void RigFail(const Status& s) {
  if (s.ok()) return;
  std::cout.flush();
  std::cerr << "nacre rig: " << s.message() << std::endl;
  std::exit(kExitInternal);
}

std::unique_ptr<drivers::Transport> OpenOrFail(const RigArgs& a) {
  return OpenTransportOrFail(a.transport, "rig");
}

std::unique_ptr<drivers::Rig> ConnectOrFail(drivers::Transport& t, const RigArgs& a) {
  drivers::RigOptions options;
  options.client.response_timeout_ms = a.timeout_ms;
  options.watchdog_ms =
      proto::kWatchdogMaxMs;  // manual use: the host may be idle for minutes between commands
  auto rig = std::make_unique<drivers::Rig>(t, options);
  RigFail(rig->Connect());
  return rig;
}

void PrintStatus(const proto::StatusResponse& s) {
  std::cout << "uptime_s: " << proto::SecondsFromUs(s.uptime_us) << "\n";
  std::cout << "position_deg:";
  for (int32_t v : s.position.mdeg) std::cout << " " << proto::DegFromMdeg(v);
  std::cout << "\nhomed_mask: " << static_cast<int>(s.homed_mask)
            << "\nmotion: " << proto::ToString(s.motion_state)
            << "\nmeasurement: " << proto::ToString(s.measurement_state)
            << "\nlamp: " << proto::ToString(s.lamp_state) << "\nshutter_open: " << (s.shutter_open ? 1 : 0)
            << "\nfaults: " << drivers::DescribeFaults(s.faults) << "\ntemperatures_c:";
  for (int32_t t : s.temperature_mc) std::cout << " " << proto::CelsiusFromMilliCelsius(t);
  std::cout << "\nrx_frames: " << s.rx_frames << "\nrx_errors: " << s.rx_errors
            << "\nduplicates: " << s.duplicates << std::endl;
}

void Setup(CLI::App& app) {
  auto a = std::make_shared<RigArgs>();
  CLI::App* rig =
      app.add_subcommand("rig", "Control a rig by hand: identify, home, move, lamp, measure, status");
  AddTransportOptions(rig, &a->transport);
  rig->add_option("--timeout-ms", a->timeout_ms,
                  "The longest an attempt waits for its answer (default 200; the wait follows the link's "
                  "round trip, down to 10 ms)")
      ->check(NumberIn(1, 600000));
  rig->require_subcommand(1);

  rig->add_subcommand("identify", "Print the rig's identity, configuration and wavelength range")
      ->callback([a] {
        auto t = OpenOrFail(*a);
        auto r = ConnectOrFail(*t, *a);
        const drivers::RigInfo& i = r->info();
        std::cout << "model: " << i.model << "\nserial: " << i.serial << "\nfirmware: " << i.fw_major << "."
                  << i.fw_minor << "." << i.fw_patch << "\nhardware_revision: " << i.hw_revision
                  << "\nprotocol: " << i.protocol_version << "\npixels: " << i.wavelengths_nm.size();
        if (!i.wavelengths_nm.empty()) {
          std::cout << "\nwavelengths_nm: " << i.wavelengths_nm.front() << " .. " << i.wavelengths_nm.back();
        }
        std::cout << "\nintegration_ms: " << i.config.min_integration_us * 1e-3 << " .. "
                  << i.config.max_integration_us * 1e-3 << "\nmax_averages: " << i.config.max_averages
                  << std::endl;
      });
  rig->add_subcommand("home", "Home all axes (waits until done)")->callback([a] {
    auto t = OpenOrFail(*a);
    auto r = ConnectOrFail(*t, *a);
    RigFail(r->Home());
    std::cout << "homed" << std::endl;
  });
  CLI::App* move =
      rig->add_subcommand("move", "Move to THETA_I PHI_I THETA_O PHI_O (degrees; waits until there)");
  move->add_option("angles", a->pose, "theta_i phi_i theta_o phi_o in degrees")->expected(4)->required();
  move->callback([a] {
    auto t = OpenOrFail(*a);
    auto r = ConnectOrFail(*t, *a);
    const Geometry target{{a->pose[0], a->pose[1]}, {a->pose[2], a->pose[3]}};
    FailIfError(r->CheckTarget(target).WithContext("move"));  // bad input, not a failure of the rig
    RigFail(r->MoveTo(target));
    std::cout << "at " << a->pose[0] << " " << a->pose[1] << " " << a->pose[2] << " " << a->pose[3]
              << std::endl;
  });
  CLI::App* lamp = rig->add_subcommand("lamp", "Switch the lamp on (waits for its warm-up) or off");
  lamp->add_option("state", a->lamp_state, "on or off")->required()->check(CLI::IsMember({"on", "off"}));
  lamp->callback([a] {
    auto t = OpenOrFail(*a);
    auto r = ConnectOrFail(*t, *a);
    RigFail(r->SetLamp(a->lamp_state == "on"));
    std::cout << "lamp " << a->lamp_state << std::endl;
  });
  CLI::App* measure =
      rig->add_subcommand("measure", "Take a spectrum at the current position; CSV nm,counts on stdout");
  measure->add_option("--integration-ms", a->integration_ms, "Integration time per scan (default 100)")
      ->check(NumberIn(0, kInf, Ends::kOpenBelow));
  measure->add_option("--averages", a->averages, "Scans averaged (default 1)")->check(NumberIn(1, 65535));
  measure->add_flag("--dark", a->dark, "Keep the shutter closed (dark spectrum)");
  measure->add_flag("--lamp", a->lamp_first, "Switch the lamp on and wait for its warm-up first");
  measure->callback([a] {
    auto t = OpenOrFail(*a);
    auto r = ConnectOrFail(*t, *a);
    FailIfError(r->CheckMeasure(a->integration_ms, a->averages).WithContext("measure"));
    if (a->lamp_first) RigFail(r->SetLamp(true));
    StatusOr<drivers::Spectrum> s = r->Measure(a->integration_ms, a->averages, a->dark);
    RigFail(s.ok() ? Status::Ok() : s.status());
    std::cout << "# nacre rig measure: integration_ms=" << s->integration_ms << " averages=" << s->averages
              << " dark=" << (s->dark ? 1 : 0) << " saturated_pixels=" << s->saturated_pixels
              << " spectrometer_temp_c=" << s->spectrometer_temp_c << "\n";
    WriteCsvHeader(std::cout, {"nm", "counts"});
    for (size_t p = 0; p < s->counts.size(); ++p)
      WriteCsvRow(std::cout, {s->wavelengths_nm[p], s->counts[p]});
    std::cout.flush();
  });
  rig->add_subcommand("status",
                      "Print the rig's status (position, lamp, faults, temperatures, link counters)")
      ->callback([a] {
        auto t = OpenOrFail(*a);
        auto r = ConnectOrFail(*t, *a);
        StatusOr<proto::StatusResponse> s = r->GetStatus();
        RigFail(s.ok() ? Status::Ok() : s.status());
        PrintStatus(*s);
      });
  rig->add_subcommand("clear-faults", "Clear latched faults whose cause has gone")->callback([a] {
    auto t = OpenOrFail(*a);
    auto r = ConnectOrFail(*t, *a);
    StatusOr<uint32_t> left = r->ClearFaults();
    RigFail(left.ok() ? Status::Ok() : left.status());
    std::cout << "faults still active: " << drivers::DescribeFaults(*left) << std::endl;
  });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
