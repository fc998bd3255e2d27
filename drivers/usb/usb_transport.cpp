#include "drivers/usb/usb_transport.h"

#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

namespace nacre::drivers {
namespace {

std::string Hex4(uint16_t v) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04x", v);
  return buf;
}

// "LIBUSB_ERROR_TIMEOUT (Operation timed out)"
std::string ErrorText(int rc) {
  return std::string(libusb_error_name(rc)) + " (" + libusb_strerror(static_cast<libusb_error>(rc)) + ")";
}

bool IsGone(int rc) { return rc == LIBUSB_ERROR_NO_DEVICE || rc == LIBUSB_ERROR_IO; }

std::string ReadString(libusb_device_handle* h, uint8_t index) {
  if (index == 0) return "";
  unsigned char buf[128];
  const int n = libusb_get_string_descriptor_ascii(h, index, buf, sizeof buf);
  return n > 0 ? std::string(reinterpret_cast<char*>(buf), static_cast<size_t>(n)) : "";
}

}  // namespace

StatusOr<UsbDeviceId> ParseUsbDeviceId(const std::string& text) {
  UsbDeviceId id;
  const size_t c1 = text.find(':');
  if (c1 == std::string::npos)
    return Status::Error("--usb '" + text + "': expected VID:PID[:SERIAL] with hexadecimal VID and PID");
  const size_t c2 = text.find(':', c1 + 1);
  auto hex = [&](const std::string& s, const char* what, uint16_t* out) -> Status {
    if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
      return Status::Error("--usb '" + text + "': " + what + " '" + s + "' is not 1 to 4 hexadecimal digits");
    *out = static_cast<uint16_t>(std::stoul(s, nullptr, 16));
    return Status::Ok();
  };
  NACRE_RETURN_IF_ERROR(hex(text.substr(0, c1), "VID", &id.vid));
  NACRE_RETURN_IF_ERROR(
      hex(text.substr(c1 + 1, c2 == std::string::npos ? std::string::npos : c2 - c1 - 1), "PID", &id.pid));
  if (c2 != std::string::npos) {
    id.serial = text.substr(c2 + 1);
    if (id.serial.empty())
      return Status::Error("--usb '" + text + "': empty serial number after the second ':'");
  }
  return id;
}

StatusOr<std::vector<UsbDeviceInfo>> ListUsbDevices(uint16_t vid, uint16_t pid) {
  libusb_context* ctx = nullptr;
  int rc = libusb_init(&ctx);
  if (rc != 0) return Status::Error("usb: initialising libusb: " + ErrorText(rc));
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor d;
    if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
    if (d.idVendor != vid || (pid != 0 && d.idProduct != pid)) continue;
    UsbDeviceInfo info;
    info.vid = d.idVendor;
    info.pid = d.idProduct;
    info.bus = libusb_get_bus_number(list[i]);
    info.address = libusb_get_device_address(list[i]);
    libusb_device_handle* h = nullptr;
    if (libusb_open(list[i], &h) == 0) {
      info.serial = ReadString(h, d.iSerialNumber);
      info.manufacturer = ReadString(h, d.iManufacturer);
      info.product = ReadString(h, d.iProduct);
      libusb_close(h);
    }
    out.push_back(info);
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  if (n < 0) return Status::Error("usb: listing devices: " + ErrorText(static_cast<int>(n)));
  return out;
}

struct UsbTransport::Impl {
  UsbDeviceId id;
  UsbOptions options;
  libusb_context* ctx = nullptr;
  libusb_device_handle* handle = nullptr;
  libusb_hotplug_callback_handle hotplug = 0;
  bool hotplug_registered = false;
  uint8_t ep_in = 0, ep_out = 0;
  uint16_t in_packet = 64;
  bool connected = false;
  int arrivals = 0, removals = 0;
  std::vector<uint8_t> pending;  // IN bytes received beyond what a Read asked for

  std::string Label() const {
    return "usb " + Hex4(id.vid) + ":" + Hex4(id.pid) + (id.serial.empty() ? "" : " " + id.serial);
  }
  Status Fail(const std::string& what, int rc) {
    if (IsGone(rc)) connected = false;
    return Status::Error(Label() + ": " + what + ": " + ErrorText(rc));
  }

  static int LIBUSB_CALL OnHotplug(libusb_context*, libusb_device*, libusb_hotplug_event event, void* user) {
    auto* self = static_cast<Impl*>(user);
    if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) self->arrivals++;
    if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT) {
      self->removals++;
      self->connected = false;  // every later transfer fails until Open() again
    }
    return 0;
  }

  Status Init() {
    if (ctx) return Status::Ok();
    const int rc = libusb_init(&ctx);
    if (rc != 0) {
      ctx = nullptr;
      return Fail("initialising libusb", rc);
    }
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
      const int hp = libusb_hotplug_register_callback(
          ctx,
          static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                            LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
          LIBUSB_HOTPLUG_NO_FLAGS, id.vid, id.pid, LIBUSB_HOTPLUG_MATCH_ANY, &Impl::OnHotplug, this,
          &hotplug);
      hotplug_registered = hp == 0;
    }
    return Status::Ok();
  }

  // The matching device (referenced), or nullptr with *why set.
  libusb_device* Find(std::string* why) {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0) {
      *why = "listing devices: " + ErrorText(static_cast<int>(n));
      return nullptr;
    }
    libusb_device* found = nullptr;
    int candidates = 0;
    for (ssize_t i = 0; i < n && !found; ++i) {
      libusb_device_descriptor d;
      if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
      if (d.idVendor != id.vid || d.idProduct != id.pid) continue;
      ++candidates;
      if (id.serial.empty()) {
        found = libusb_ref_device(list[i]);
        break;
      }
      libusb_device_handle* h = nullptr;
      if (libusb_open(list[i], &h) != 0) continue;
      if (ReadString(h, d.iSerialNumber) == id.serial) found = libusb_ref_device(list[i]);
      libusb_close(h);
    }
    libusb_free_device_list(list, 1);
    if (!found)
      *why = candidates == 0 ? "no device with this VID:PID is connected"
                             : std::to_string(candidates) +
                                   " device(s) with this VID:PID, none with serial '" + id.serial + "'";
    return found;
  }

  Status FindEndpoints(libusb_device* dev) {
    libusb_config_descriptor* config = nullptr;
    int rc = libusb_get_active_config_descriptor(dev, &config);
    if (rc != 0) return Fail("reading the configuration descriptor", rc);
    ep_in = ep_out = 0;
    for (int i = 0; i < config->bNumInterfaces; ++i) {
      const libusb_interface& itf = config->interface[i];
      for (int a = 0; a < itf.num_altsetting; ++a) {
        const libusb_interface_descriptor& alt = itf.altsetting[a];
        if (alt.bInterfaceNumber != options.interface_number) continue;
        for (int e = 0; e < alt.bNumEndpoints; ++e) {
          const libusb_endpoint_descriptor& ep = alt.endpoint[e];
          if ((ep.bmAttributes & 0x3) != LIBUSB_TRANSFER_TYPE_BULK) continue;
          if (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) {
            ep_in = ep.bEndpointAddress;
            in_packet = std::max<uint16_t>(ep.wMaxPacketSize, 8);
          } else {
            ep_out = ep.bEndpointAddress;
          }
        }
      }
    }
    libusb_free_config_descriptor(config);
    if (!ep_in || !ep_out)
      return Status::Error(Label() + ": interface " + std::to_string(options.interface_number) +
                           " has no bulk IN and OUT endpoint pair; is this a Nacre rig?");
    return Status::Ok();
  }

  void CloseHandle() {
    if (handle) {
      libusb_release_interface(handle, options.interface_number);
      libusb_close(handle);
      handle = nullptr;
    }
    connected = false;
    pending.clear();
  }
};

UsbTransport::UsbTransport(UsbDeviceId id, UsbOptions options) : impl_(new Impl) {
  impl_->id = std::move(id);
  impl_->options = options;
}

UsbTransport::~UsbTransport() {
  Close();
  if (impl_->ctx) {
    if (impl_->hotplug_registered) libusb_hotplug_deregister_callback(impl_->ctx, impl_->hotplug);
    libusb_exit(impl_->ctx);
  }
}

Status UsbTransport::Open() {
  Impl& m = *impl_;
  m.CloseHandle();
  NACRE_RETURN_IF_ERROR(m.Init());
  std::string why;
  libusb_device* dev = m.Find(&why);
  if (!dev) return Status::Error(m.Label() + ": " + why);
  int rc = libusb_open(dev, &m.handle);
  if (rc != 0) {
    libusb_unref_device(dev);
    m.handle = nullptr;
    if (rc == LIBUSB_ERROR_ACCESS)
      return Status::Error(m.Label() + ": opening the device: " + ErrorText(rc) +
                           "; install the udev rule in docs/rig.md to give your user access");
    return m.Fail("opening the device", rc);
  }
  Status ep = m.FindEndpoints(dev);
  libusb_unref_device(dev);
  if (!ep.ok()) {
    m.CloseHandle();
    return ep;
  }
  libusb_set_auto_detach_kernel_driver(m.handle,
                                       1);  // LIBUSB_ERROR_NOT_SUPPORTED is fine: no driver to detach
  rc = libusb_claim_interface(m.handle, m.options.interface_number);
  if (rc != 0) {
    Status s = m.Fail("claiming interface " + std::to_string(m.options.interface_number) +
                          (rc == LIBUSB_ERROR_BUSY ? " (another program has it)" : ""),
                      rc);
    m.CloseHandle();
    return s;
  }
  m.connected = true;
  return Status::Ok();
}

void UsbTransport::Close() { impl_->CloseHandle(); }

bool UsbTransport::is_connected() const { return impl_->connected && impl_->handle != nullptr; }

StatusOr<size_t> UsbTransport::Read(std::span<uint8_t> buffer, int timeout_ms) {
  Impl& m = *impl_;
  if (!is_connected()) return Status::Error(m.Label() + ": not connected");
  if (!m.pending.empty()) {
    const size_t n = std::min(buffer.size(), m.pending.size());
    std::memcpy(buffer.data(), m.pending.data(), n);
    m.pending.erase(m.pending.begin(), m.pending.begin() + static_cast<long>(n));
    return n;
  }
  // Ask for whole packets (a smaller request could overflow on a full packet).
  std::vector<uint8_t> chunk(
      std::max<size_t>(m.in_packet, (buffer.size() + m.in_packet - 1) / m.in_packet * m.in_packet));
  int transferred = 0;
  const int rc = libusb_bulk_transfer(m.handle, m.ep_in, chunk.data(), static_cast<int>(chunk.size()),
                                      &transferred, static_cast<unsigned>(std::max(1, timeout_ms)));
  if (rc != 0 && rc != LIBUSB_ERROR_TIMEOUT) {
    return m.Fail("bulk IN (endpoint 0x" + Hex4(m.ep_in).substr(2) + ")", rc);
  }
  if (transferred < 0 || static_cast<size_t>(transferred) > chunk.size())
    return Status::Error(m.Label() + ": bulk IN reported " + std::to_string(transferred) + " bytes for a " +
                         std::to_string(chunk.size()) + "-byte buffer");
  const size_t got = static_cast<size_t>(transferred);
  const size_t n = std::min(buffer.size(), got);
  std::memcpy(buffer.data(), chunk.data(), n);
  m.pending.assign(chunk.begin() + static_cast<long>(n), chunk.begin() + static_cast<long>(got));
  return n;
}

Status UsbTransport::Write(std::span<const uint8_t> bytes, int timeout_ms) {
  Impl& m = *impl_;
  if (!is_connected()) return Status::Error(m.Label() + ": not connected");
  size_t sent = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(std::max(1, timeout_ms));
  while (sent < bytes.size()) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return Status::Error(m.Label() + ": bulk OUT: timed out after " + std::to_string(sent) + " of " +
                           std::to_string(bytes.size()) + " bytes");
    int transferred = 0;
    const int rc = libusb_bulk_transfer(m.handle, m.ep_out, const_cast<uint8_t*>(bytes.data() + sent),
                                        static_cast<int>(bytes.size() - sent), &transferred,
                                        static_cast<unsigned>(left.count()));
    if (transferred < 0 || static_cast<size_t>(transferred) > bytes.size() - sent)
      return Status::Error(m.Label() + ": bulk OUT reported " + std::to_string(transferred) +
                           " bytes transferred");
    sent += static_cast<size_t>(transferred);
    if (rc == LIBUSB_ERROR_TIMEOUT) continue;
    if (rc != 0) return m.Fail("bulk OUT of " + std::to_string(bytes.size()) + " bytes", rc);
  }
  return Status::Ok();
}

std::string UsbTransport::name() const { return impl_->Label(); }

bool UsbTransport::WaitForDevice(int timeout_ms) {
  Impl& m = *impl_;
  if (!m.Init().ok()) return false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  do {
    std::string why;
    if (libusb_device* dev = m.Find(&why)) {
      libusb_unref_device(dev);
      return true;
    }
    if (m.hotplug_registered) {
      timeval tv{0, 20000};
      libusb_handle_events_timeout_completed(m.ctx, &tv, nullptr);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  } while (std::chrono::steady_clock::now() < deadline);
  return false;
}

int UsbTransport::arrivals() const { return impl_->arrivals; }
int UsbTransport::removals() const { return impl_->removals; }
bool UsbTransport::hotplug_supported() const { return impl_->hotplug_registered; }

}  // namespace nacre::drivers
