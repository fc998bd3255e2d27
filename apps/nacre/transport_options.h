// The command line's way to reach a rig, shared by the commands that talk to one (`nacre scan`,
// `nacre rig`): exactly one of
//   --sim-socket PATH            the simulated rig's Unix socket (`nacre sim --socket PATH`)
//   --tcp 127.0.0.1:PORT         the simulated rig on loopback TCP
//   --port NAME|serial:SERIAL    a serial port by name, or a USB serial device by its serial number
//   --usb VID:PID[:SERIAL]       the rig's USB vendor interface (e.g. 1209:0001:SIM-00001)
// with --serial-settings BAUD[,8N1][,none|rtscts|xonxoff] for --port.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "transport/transport.h"

namespace nacre::cli {

struct TransportArgs {
  std::string sim_socket;
  std::string tcp;
  std::string port;
  std::string serial_settings = "1000000,8N1,none";
  std::string usb;
};

void AddTransportOptions(CLI::App* sub, TransportArgs* args);
// Opens the chosen transport; bad option values and an unreachable rig ("cannot reach the rig at ADDRESS")
// are BadInput (exit 2).
std::unique_ptr<drivers::Transport> OpenTransportOrFail(const TransportArgs& args,
                                                        const std::string& command);

}  // namespace nacre::cli
