#include "tests/devices/fake_usb_rig.h"

// <sys/ioctl.h> before <linux/usbdevice_fs.h>, or the USBDEVFS_* request macros do not compile.
#include <linux/usbdevice_fs.h>
#include <sys/ioctl.h>
#include <umockdev.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <list>

namespace nacre::testing {
namespace {

// Device (18) + configuration (9) + interface (9) + two bulk endpoints (7 + 7), as a real device returns
// them; USB 2.0 spec tables 9-8, 9-10, 9-12, 9-13.
constexpr const char* kDescriptorsHex =
    "120100020000004009120100000101020301"  // bcdUSB 2.00, ep0 64, VID 1209 PID 0001, bcdDevice 1.00, strings
                                            // 1,2,3
    "090220000101008032"                    // wTotalLength 32, 1 interface, config 1, bus powered 100 mA
    "0904000002ff000000"                    // interface 0, 2 endpoints, vendor class 0xff
    "07050102400000"                        // EP 0x01 OUT bulk 64
    "07058102400000";                       // EP 0x81 IN bulk 64

std::vector<uint8_t> StringDescriptor(const std::string& s) {
  std::vector<uint8_t> d{static_cast<uint8_t>(2 + 2 * s.size()), 3};
  for (char c : s) {
    d.push_back(static_cast<uint8_t>(c));
    d.push_back(0);
  }
  return d;
}

}  // namespace

struct FakeUsbRig::Impl {
  std::shared_ptr<DeviceEndpoint> endpoint;
  std::string serial;
  int address = 2;
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::string devnode, syspath;
  mutable std::mutex mu;
  std::list<UMockdevIoctlData*> pending_in;  // submitted IN URBs, oldest first (we hold a ref)
  std::list<UMockdevIoctlData*> completed;   // URBs ready to be reaped (we hold a ref)
  size_t out_bytes = 0, in_bytes = 0, discarded = 0;
  bool gone = false;
  bool attached = false;

  static usbdevfs_urb* Urb(UMockdevIoctlData* d) { return reinterpret_cast<usbdevfs_urb*>(d->data); }

  // Control transfers: the standard GET_DESCRIPTOR(string) requests libusb makes for the serial number;
  // anything else stalls (-EPIPE), as a real device does for an unknown request.
  void CompleteControl(UMockdevIoctlData* urb_data) {
    usbdevfs_urb* urb = Urb(urb_data);
    auto* buf = static_cast<uint8_t*>(urb->buffer);
    const uint8_t request_type = buf[0], request = buf[1];
    const uint16_t value = static_cast<uint16_t>(buf[2] | (buf[3] << 8));
    const uint16_t length = static_cast<uint16_t>(buf[6] | (buf[7] << 8));
    std::vector<uint8_t> reply;
    if (request_type == 0x80 && request == 6 && (value >> 8) == 3) {
      const int index = value & 0xff;
      if (index == 0)
        reply = {4, 3, 0x09, 0x04};  // LANGID en-US
      else if (index == 1)
        reply = StringDescriptor("Nacre");
      else if (index == 2)
        reply = StringDescriptor("Nacre gonioreflectometer");
      else if (index == 3)
        reply = StringDescriptor(serial);
    }
    if (reply.empty()) {
      urb->status = -EPIPE;
      urb->actual_length = 0;
    } else {
      const size_t n = std::min<size_t>({reply.size(), length, static_cast<size_t>(urb->buffer_length) - 8});
      std::memcpy(buf + 8, reply.data(), n);
      urb->status = 0;
      urb->actual_length = static_cast<int>(n);
    }
    completed.push_back(urb_data);
  }

  // Moves device bytes (left over first, then new ones) into pending IN URBs, oldest first.
  void FillIn() {
    if (pending_in.empty()) return;
    std::vector<uint8_t> fresh = endpoint->ToHost();
    carry.insert(carry.end(), fresh.begin(), fresh.end());
    while (!pending_in.empty() && !carry.empty()) {
      UMockdevIoctlData* d = pending_in.front();
      usbdevfs_urb* urb = Urb(d);
      const size_t n = std::min<size_t>(carry.size(), static_cast<size_t>(urb->buffer_length));
      std::copy(carry.begin(), carry.begin() + static_cast<long>(n), static_cast<uint8_t*>(urb->buffer));
      carry.erase(carry.begin(), carry.begin() + static_cast<long>(n));
      urb->actual_length = static_cast<int>(n);
      urb->status = 0;
      in_bytes += n;
      pending_in.pop_front();
      completed.push_back(d);
    }
  }
  std::deque<uint8_t> carry;  // device bytes not yet given to an URB

  gboolean Handle(UMockdevIoctlClient* client) {
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    std::lock_guard<std::mutex> lock(mu);
    if (gone && request != USBDEVFS_REAPURBNDELAY && request != USBDEVFS_REAPURB &&
        request != USBDEVFS_DISCARDURB) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return TRUE;
    }
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        *reinterpret_cast<guint32*>(d->data) = USBDEVFS_CAP_BULK_CONTINUATION |
                                               USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                               USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
      case USBDEVFS_SETINTERFACE:
      case USBDEVFS_SETCONFIGURATION:
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      case USBDEVFS_DISCONNECT_CLAIM:  // claim, detaching a kernel driver if one were bound: none is
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_DISCONNECT:
      case USBDEVFS_CONNECT:
      case USBDEVFS_IOCTL:  // no kernel driver to detach
        umockdev_ioctl_client_complete(client, -1, ENODATA);
        return TRUE;
      case USBDEVFS_SUBMITURB: {
        UMockdevIoctlData* urb_data = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
        usbdevfs_urb* urb = Urb(urb_data);
        UMockdevIoctlData* buffer = umockdev_ioctl_data_resolve(
            urb_data, offsetof(usbdevfs_urb, buffer), static_cast<gsize>(urb->buffer_length), nullptr);
        if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
          CompleteControl(urb_data);
        } else if (urb->type == USBDEVFS_URB_TYPE_BULK && urb->endpoint == 0x01) {
          endpoint->FromHost(
              {static_cast<const uint8_t*>(urb->buffer), static_cast<size_t>(urb->buffer_length)});
          out_bytes += static_cast<size_t>(urb->buffer_length);
          urb->actual_length = urb->buffer_length;
          urb->status = 0;
          completed.push_back(urb_data);
        } else if (urb->type == USBDEVFS_URB_TYPE_BULK && urb->endpoint == 0x81) {
          pending_in.push_back(urb_data);
        } else {
          if (buffer) umockdev_ioctl_data_unref(buffer);
          umockdev_ioctl_data_unref(urb_data);
          umockdev_ioctl_client_complete(client, -1, EINVAL);
          return TRUE;
        }
        if (buffer) umockdev_ioctl_data_unref(buffer);  // the URB (its parent) keeps it
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: {
        if (!gone) FillIn();
        if (gone && completed.empty()) {
          // After an unplug, outstanding URBs come back as failed, then reaping reports the device gone.
          if (!pending_in.empty()) {
            UMockdevIoctlData* d = pending_in.front();
            pending_in.pop_front();
            Urb(d)->status = -ENODEV;
            Urb(d)->actual_length = 0;
            completed.push_back(d);
          } else {
            umockdev_ioctl_client_complete(client, -1, ENODEV);
            return TRUE;
          }
        }
        if (completed.empty()) {
          umockdev_ioctl_client_complete(client, -1, EAGAIN);
          return TRUE;
        }
        UMockdevIoctlData* d = completed.front();
        completed.pop_front();
        UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
        umockdev_ioctl_data_set_ptr(ptr, 0, d);
        umockdev_ioctl_data_unref(ptr);
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_DISCARDURB: {
        const gulong addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
        for (auto it = pending_in.begin(); it != pending_in.end(); ++it) {
          if ((*it)->client_addr == addr) {
            Urb(*it)->status = -ENOENT;
            Urb(*it)->actual_length = 0;
            completed.push_back(*it);
            pending_in.erase(it);
            ++discarded;
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
          }
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return TRUE;
      }
      default:
        return FALSE;  // let umockdev answer (or fail) it
    }
  }

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<Impl*>(self)->Handle(client);
  }

  void Add() {
    const std::string addr = std::to_string(address);
    char num[8];
    std::snprintf(num, sizeof num, "%03d", address);
    devnode = std::string("/dev/bus/usb/001/") + num;
    if (!attached) {  // one handler for the node's lifetime, across unplug and replug
      umockdev_testbed_attach_ioctl(testbed, devnode.c_str(), handler, nullptr);
      attached = true;
    }
    const std::string record = std::string("P: /devices/pci0000:00/usb1/1-") + addr +
                               "\n"
                               "N: bus/usb/001/" +
                               num +
                               "\n"
                               "E: SUBSYSTEM=usb\n"
                               "E: DEVTYPE=usb_device\n"
                               "E: DRIVER=usb\n"
                               "E: BUSNUM=001\n"
                               "E: DEVNUM=" +
                               num +
                               "\n"
                               "E: DEVNAME=" +
                               devnode +
                               "\n"
                               "E: ID_SERIAL_SHORT=" +
                               serial +
                               "\n"
                               "A: busnum=1\\n\n"
                               "A: devnum=" +
                               addr +
                               "\\n\n"
                               "A: speed=12\\n\n"
                               "A: bConfigurationValue=1\\n\n"
                               "A: idVendor=1209\\n\n"
                               "A: idProduct=0001\\n\n"
                               "A: serial=" +
                               serial +
                               "\\n\n"
                               "H: descriptors=" +
                               kDescriptorsHex + "\n";
    GError* error = nullptr;
    if (!umockdev_testbed_add_from_string(testbed, record.c_str(), &error)) {
      std::fprintf(stderr, "FakeUsbRig: %s\n", error ? error->message : "add_from_string failed");
      std::abort();
    }
    syspath = "/sys/devices/pci0000:00/usb1/1-" + addr;
  }
};

FakeUsbRig::FakeUsbRig(std::shared_ptr<DeviceEndpoint> endpoint, std::string serial, int address)
    : impl_(new Impl) {
  impl_->endpoint = std::move(endpoint);
  impl_->serial = std::move(serial);
  impl_->address = address;
  impl_->testbed = umockdev_testbed_new();
  impl_->handler = umockdev_ioctl_base_new();
  g_signal_connect(impl_->handler, "handle-ioctl", G_CALLBACK(&Impl::OnIoctl), impl_.get());
  Plug();
}

FakeUsbRig::~FakeUsbRig() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (auto* d : impl_->pending_in) umockdev_ioctl_data_unref(d);
    for (auto* d : impl_->completed) umockdev_ioctl_data_unref(d);
    impl_->pending_in.clear();
    impl_->completed.clear();
  }
  g_clear_object(&impl_->testbed);
  g_clear_object(&impl_->handler);
}

void FakeUsbRig::Unplug() {
  if (!plugged_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->gone = true;
  }
  umockdev_testbed_uevent(impl_->testbed, impl_->syspath.c_str(), "remove");
  umockdev_testbed_remove_device(impl_->testbed, impl_->syspath.c_str());
  plugged_ = false;
}

void FakeUsbRig::Plug() {
  if (plugged_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->gone = false;
    impl_->carry.clear();
  }
  impl_->Add();
  umockdev_testbed_uevent(impl_->testbed, impl_->syspath.c_str(), "add");
  plugged_ = true;
}

size_t FakeUsbRig::out_bytes() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->out_bytes;
}
size_t FakeUsbRig::in_bytes() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->in_bytes;
}
size_t FakeUsbRig::discarded_urbs() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->discarded;
}

}  // namespace nacre::testing
