#include "drivers/serial/serial_transport.h"

#include <libserialport.h>
#include <poll.h>
#include <sys/file.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace nacre::drivers {
namespace {

std::string LastError() {
  char* msg = sp_last_error_message();
  std::string s = msg ? msg : "unknown error";
  sp_free_error_message(msg);
  return s;
}

std::string Describe(sp_return rc) {
  switch (rc) {
    case SP_ERR_ARG:
      return "invalid argument (SP_ERR_ARG)";
    case SP_ERR_FAIL:
      return LastError() + " (SP_ERR_FAIL)";
    case SP_ERR_SUPP:
      return "not supported (SP_ERR_SUPP)";
    case SP_ERR_MEM:
      return "out of memory (SP_ERR_MEM)";
    default:
      return "ok";
  }
}

std::string OrEmpty(const char* s) { return s ? s : ""; }

SerialPortInfo InfoOf(sp_port* p) {
  SerialPortInfo info;
  info.name = OrEmpty(sp_get_port_name(p));
  info.description = OrEmpty(sp_get_port_description(p));
  info.usb = sp_get_port_transport(p) == SP_TRANSPORT_USB;
  if (info.usb) {
    int vid = 0, pid = 0;
    if (sp_get_port_usb_vid_pid(p, &vid, &pid) == SP_OK) {
      info.vid = static_cast<uint16_t>(vid);
      info.pid = static_cast<uint16_t>(pid);
    }
    info.serial = OrEmpty(sp_get_port_usb_serial(p));
    info.manufacturer = OrEmpty(sp_get_port_usb_manufacturer(p));
    info.product = OrEmpty(sp_get_port_usb_product(p));
  }
  return info;
}

// A tty whose device has gone (a USB CDC-ACM or USB-serial adapter unplugged) is hung up: reads return end
// of file, which libserialport's blocking read takes for "no byte yet" until its timeout, and writes fail.
// poll() reports the hang-up.
bool HungUp(sp_port* port) {
  int fd = -1;
  if (sp_get_port_handle(port, &fd) != SP_OK || fd < 0) return false;
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
}

}  // namespace

std::string ToString(FlowControl f) {
  switch (f) {
    case FlowControl::kNone:
      return "none";
    case FlowControl::kRtsCts:
      return "rtscts";
    case FlowControl::kXonXoff:
      return "xonxoff";
  }
  return "none";
}

StatusOr<FlowControl> FlowControlFromString(const std::string& s) {
  if (s == "none") return FlowControl::kNone;
  if (s == "rtscts") return FlowControl::kRtsCts;
  if (s == "xonxoff") return FlowControl::kXonXoff;
  return Status::Error("flow control '" + s + "': expected none, rtscts or xonxoff");
}

StatusOr<SerialOptions> ParseSerialOptions(const std::string& text) {
  SerialOptions o;
  size_t start = 0;
  int field = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string tok =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const std::string where =
        "serial settings '" + text + "': field " + std::to_string(field + 1) + " '" + tok + "'";
    if (field == 0) {
      if (tok.empty() || tok.find_first_not_of("0123456789") != std::string::npos || tok.size() > 8)
        return Status::Error(where + ": expected a baud rate (a whole number)");
      o.baud = std::stoi(tok);
      if (o.baud < 50) return Status::Error(where + ": expected a baud rate of at least 50");
    } else if (tok.size() == 3 && tok[0] >= '5' && tok[0] <= '8' && std::strchr("NEO", tok[1]) &&
               (tok[2] == '1' || tok[2] == '2')) {
      o.data_bits = tok[0] - '0';
      o.parity = tok[1];
      o.stop_bits = tok[2] - '0';
    } else {
      auto f = FlowControlFromString(tok);
      if (!f.ok())
        return Status::Error(where + ": expected framing like 8N1 or flow control none|rtscts|xonxoff");
      o.flow = *f;
    }
    ++field;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return o;
}

StatusOr<std::vector<SerialPortInfo>> ListSerialPorts() {
  sp_port** ports = nullptr;
  const sp_return rc = sp_list_ports(&ports);
  if (rc != SP_OK) return Status::Error("serial: listing ports: " + Describe(rc));
  std::vector<SerialPortInfo> out;
  for (size_t i = 0; ports[i]; ++i) out.push_back(InfoOf(ports[i]));
  sp_free_port_list(ports);
  return out;
}

struct SerialTransport::Impl {
  std::string requested;
  std::string resolved;
  SerialOptions options;
  sp_port* port = nullptr;
  bool connected = false;

  Status Fail(const std::string& what, sp_return rc) {
    if (rc == SP_ERR_FAIL) connected = false;
    return Status::Error("serial " + (resolved.empty() ? requested : resolved) + ": " + what + ": " +
                         Describe(rc));
  }

  Status Resolve() {
    const std::string prefix = "serial:";
    if (requested.rfind(prefix, 0) != 0) {
      resolved = requested;
      return Status::Ok();
    }
    const std::string want = requested.substr(prefix.size());
    NACRE_ASSIGN_OR_RETURN(auto ports, ListSerialPorts());
    for (const auto& p : ports) {
      if (p.usb && p.serial == want) {
        resolved = p.name;
        return Status::Ok();
      }
    }
    return Status::Error("serial: no USB serial port with serial number '" + want + "' (" +
                         std::to_string(ports.size()) + " ports present; `nacre rig ports` lists them)");
  }

  void ClosePort() {
    if (port) {
      sp_close(port);
      sp_free_port(port);
      port = nullptr;
    }
    connected = false;
  }
};

SerialTransport::SerialTransport(std::string port, SerialOptions options) : impl_(new Impl) {
  impl_->requested = std::move(port);
  impl_->options = options;
}

SerialTransport::~SerialTransport() { Close(); }

Status SerialTransport::Open() {
  Impl& m = *impl_;
  m.ClosePort();
  NACRE_RETURN_IF_ERROR(m.Resolve());
  sp_return rc = sp_get_port_by_name(m.resolved.c_str(), &m.port);
  if (rc != SP_OK) {
    m.port = nullptr;
    return m.Fail("looking up the port", rc);
  }
  rc = sp_open(m.port, SP_MODE_READ_WRITE);
  if (rc != SP_OK) {
    Status s = m.Fail("opening", rc);
    m.ClosePort();
    return s;
  }
  // One host at a time, as the rig's USB interface (claimed) and the simulator's socket (refused) allow:
  // two programs writing to one port would interleave their frames and each take the other's answers.
  // An advisory lock, held while the port is open and dropped by the kernel if the program dies; other
  // programs that lock ports the same way (flock) are kept out too.
  int fd = -1;
  if (sp_get_port_handle(m.port, &fd) == SP_OK && fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    m.ClosePort();
    return Status::Error(
        "serial " + m.resolved + ": in use by another program (" +
        (err == EWOULDBLOCK ? std::string("another nacre scan or rig?") : std::strerror(err)) +
        "); one host at a time");
  }
  sp_parity parity = m.options.parity == 'E'   ? SP_PARITY_EVEN
                     : m.options.parity == 'O' ? SP_PARITY_ODD
                                               : SP_PARITY_NONE;
  sp_flowcontrol flow = m.options.flow == FlowControl::kRtsCts    ? SP_FLOWCONTROL_RTSCTS
                        : m.options.flow == FlowControl::kXonXoff ? SP_FLOWCONTROL_XONXOFF
                                                                  : SP_FLOWCONTROL_NONE;
  struct Step {
    const char* what;
    sp_return rc;
  };
  const Step steps[] = {
      {"setting the baud rate", sp_set_baudrate(m.port, m.options.baud)},
      {"setting the data bits", sp_set_bits(m.port, m.options.data_bits)},
      {"setting the parity", sp_set_parity(m.port, parity)},
      {"setting the stop bits", sp_set_stopbits(m.port, m.options.stop_bits)},
      {"setting flow control", sp_set_flowcontrol(m.port, flow)},
  };
  for (const Step& s : steps) {
    if (s.rc != SP_OK) {
      Status st = m.Fail(s.what, s.rc);
      m.ClosePort();
      return st;
    }
  }
  int baud_back = 0;
  sp_port_config* config = nullptr;
  if (sp_new_config(&config) == SP_OK) {
    if (sp_get_config(m.port, config) == SP_OK) sp_get_config_baudrate(config, &baud_back);
    sp_free_config(config);
  }
  if (baud_back != 0 && baud_back != m.options.baud) {
    m.ClosePort();
    return Status::Error("serial " + m.resolved + ": the port accepted " + std::to_string(baud_back) +
                         " baud instead of the requested " + std::to_string(m.options.baud));
  }
  sp_flush(m.port, SP_BUF_BOTH);  // stale bytes from before this connection are not ours
  m.connected = true;
  return Status::Ok();
}

void SerialTransport::Close() { impl_->ClosePort(); }

bool SerialTransport::is_connected() const { return impl_->connected && impl_->port != nullptr; }

StatusOr<size_t> SerialTransport::Read(std::span<uint8_t> buffer, int timeout_ms) {
  Impl& m = *impl_;
  if (!is_connected()) return Status::Error("serial " + m.resolved + ": not connected");
  if (buffer.empty()) return size_t{0};
  // Waits for the first byte (up to the timeout), then takes what is already there.
  // libserialport returns byte counts in its enum type; hold them as int (an sp_return variable with a
  // count in it is not a valid enumerator).
  auto hung_up = [&m]() -> Status {
    m.connected = false;
    return Status::Error("serial " + m.resolved +
                         ": reading: the port hung up (its device was unplugged or reset)");
  };
  if (HungUp(m.port)) return hung_up();
  const int n = sp_blocking_read_next(m.port, buffer.data(), buffer.size(),
                                      static_cast<unsigned>(std::max(1, timeout_ms)));
  if (n < 0) return m.Fail("reading", static_cast<sp_return>(n));
  if (n == 0 && HungUp(m.port)) return hung_up();
  return static_cast<size_t>(n);
}

Status SerialTransport::Write(std::span<const uint8_t> bytes, int timeout_ms) {
  Impl& m = *impl_;
  if (!is_connected()) return Status::Error("serial " + m.resolved + ": not connected");
  const int n =
      sp_blocking_write(m.port, bytes.data(), bytes.size(), static_cast<unsigned>(std::max(1, timeout_ms)));
  if (n < 0) return m.Fail("writing " + std::to_string(bytes.size()) + " bytes", static_cast<sp_return>(n));
  if (static_cast<size_t>(n) != bytes.size())
    return Status::Error("serial " + m.resolved + ": writing: timed out after " + std::to_string(n) + " of " +
                         std::to_string(bytes.size()) + " bytes");
  return Status::Ok();
}

std::string SerialTransport::name() const {
  return "serial:" + (impl_->resolved.empty() ? impl_->requested : impl_->resolved);
}

const std::string& SerialTransport::resolved_name() const { return impl_->resolved; }

}  // namespace nacre::drivers
