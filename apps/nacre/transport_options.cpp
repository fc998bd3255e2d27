#include "apps/nacre/transport_options.h"

#include "apps/nacre/cli.h"
#include "drivers/serial/serial_transport.h"
#include "drivers/usb/usb_transport.h"
#include "transport/socket_transport.h"

namespace nacre::cli {

void AddTransportOptions(CLI::App* sub, TransportArgs* a) {
  sub->add_option("--sim-socket", a->sim_socket, "The simulated rig's Unix socket (nacre sim --socket PATH)");
  sub->add_option("--tcp", a->tcp, "The simulated rig on loopback TCP, 127.0.0.1:PORT");
  sub->add_option("--port", a->port, "Serial port: a device name (/dev/ttyACM0) or serial:SERIALNUMBER");
  sub->add_option("--serial-settings", a->serial_settings, "BAUD[,8N1][,none|rtscts|xonxoff] for --port")
      ->capture_default_str();
  sub->add_option("--usb", a->usb, "USB rig: VID:PID[:SERIAL] in hexadecimal, e.g. 1209:0001:SIM-00001");
}

std::unique_ptr<drivers::Transport> OpenTransportOrFail(const TransportArgs& a, const std::string& command) {
  const int given = !a.sim_socket.empty() + !a.tcp.empty() + !a.port.empty() + !a.usb.empty();
  if (given != 1)
    throw BadInput(command +
                   ": give exactly one of --sim-socket PATH, --tcp 127.0.0.1:PORT, --port NAME or "
                   "--usb VID:PID[:SERIAL]");
  std::unique_ptr<drivers::Transport> t;
  if (!a.usb.empty()) {
    t = std::make_unique<drivers::UsbTransport>(ValueOrFail(drivers::ParseUsbDeviceId(a.usb)));
  } else if (!a.port.empty()) {
    t = std::make_unique<drivers::SerialTransport>(
        a.port, ValueOrFail(drivers::ParseSerialOptions(a.serial_settings)));
  } else {
    t = std::make_unique<drivers::SocketTransport>(ValueOrFail(
        drivers::ParseSocketAddress(a.sim_socket.empty() ? "tcp:" + a.tcp : "unix:" + a.sim_socket)));
  }
  // Nothing listening, no such device: the address given is wrong (or the rig is off), which is bad input,
  // not an internal failure of the tool.
  const Status s = t->Open();
  if (!s.ok()) {
    const std::string at = !a.sim_socket.empty() ? a.sim_socket
                           : !a.tcp.empty()      ? a.tcp
                           : !a.port.empty()     ? a.port
                                                 : a.usb;
    throw BadInput(command + ": cannot reach the rig at " + at + ": " + s.message());
  }
  return t;
}

}  // namespace nacre::cli
