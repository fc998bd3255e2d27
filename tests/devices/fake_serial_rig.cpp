#include "tests/devices/fake_serial_rig.h"

#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <umockdev.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace nacre::testing {

struct FakeSerialRig::Impl {
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  int master_fd = -1;
  int modem_bits = TIOCM_DTR | TIOCM_RTS | TIOCM_CTS | TIOCM_DSR;

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self_ptr) {
    auto* self = static_cast<Impl*>(self_ptr);
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    switch (request) {
      case TIOCMGET: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(int), nullptr);
        *reinterpret_cast<int*>(d->data) = self->modem_bits;
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case TIOCMBIS:
      case TIOCMBIC:
      case TIOCMSET: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(int), nullptr);
        const int bits = *reinterpret_cast<int*>(d->data);
        umockdev_ioctl_data_unref(d);
        if (request == TIOCMBIS) self->modem_bits |= bits;
        if (request == TIOCMBIC) self->modem_bits &= ~bits;
        if (request == TIOCMSET) self->modem_bits = bits;
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      default: {
        // Everything else is a real tty ioctl: run it on the pty.
        gint err = 0;
        const gint res = umockdev_ioctl_client_execute(client, &err, nullptr);
        umockdev_ioctl_client_complete(client, res, err);
        return TRUE;
      }
    }
  }
};

FakeSerialRig::FakeSerialRig(std::shared_ptr<DeviceEndpoint> endpoint, std::string serial)
    : impl_(new Impl), endpoint_(std::move(endpoint)) {
  impl_->testbed = umockdev_testbed_new();
  impl_->handler = umockdev_ioctl_base_new();
  g_signal_connect(impl_->handler, "handle-ioctl", G_CALLBACK(&Impl::OnIoctl), impl_.get());
  // A USB device, its CDC-ACM interface, and the tty class device under it (as the kernel lays them out);
  // libserialport reads busnum, devnum, idVendor, idProduct, manufacturer, product and serial from the
  // USB device, found through the tty's "device" link.
  const std::string record =
      "P: /devices/pci0000:00/usb1/1-3/1-3:1.0/tty/ttyACM0\n"
      "N: ttyACM0\n"
      "E: SUBSYSTEM=tty\n"
      "E: DEVNAME=/dev/ttyACM0\n"
      "L: device=../../../1-3:1.0\n"
      "\n"
      "P: /devices/pci0000:00/usb1/1-3/1-3:1.0\n"
      "E: SUBSYSTEM=usb\n"
      "E: DEVTYPE=usb_interface\n"
      "E: DRIVER=cdc_acm\n"
      "A: bInterfaceNumber=00\\n\n"
      "A: bInterfaceClass=02\\n\n"
      "\n"
      "P: /devices/pci0000:00/usb1/1-3\n"
      "E: SUBSYSTEM=usb\n"
      "E: DEVTYPE=usb_device\n"
      "A: busnum=1\\n\n"
      "A: devnum=3\\n\n"
      "A: idVendor=1209\\n\n"
      "A: idProduct=0001\\n\n"
      "A: manufacturer=Nacre\\n\n"
      "A: product=Nacre gonioreflectometer\\n\n"
      "A: serial=" + serial + "\\n\n";
  GError* error = nullptr;
  if (!umockdev_testbed_add_from_string(impl_->testbed, record.c_str(), &error)) {
    std::fprintf(stderr, "FakeSerialRig: %s\n", error ? error->message : "add_from_string failed");
    std::abort();
  }
  umockdev_testbed_attach_ioctl(impl_->testbed, devnode_.c_str(), impl_->handler, nullptr);
  impl_->master_fd = umockdev_testbed_get_dev_fd(impl_->testbed, devnode_.c_str());
  if (impl_->master_fd < 0) {
    std::fprintf(stderr, "FakeSerialRig: no pty behind %s\n", devnode_.c_str());
    std::abort();
  }
  // Raw mode on the master side, so the line discipline passes bytes through unchanged.
  termios t;
  if (tcgetattr(impl_->master_fd, &t) == 0) {
    cfmakeraw(&t);
    tcsetattr(impl_->master_fd, TCSANOW, &t);
  }
  pump_ = std::thread([this] { Pump(); });
}

FakeSerialRig::~FakeSerialRig() {
  stop_ = true;
  if (pump_.joinable()) pump_.join();
  g_clear_object(&impl_->testbed);  // closes the master fd
  g_clear_object(&impl_->handler);
}

void FakeSerialRig::Pump() {
  std::vector<uint8_t> buf(4096);
  while (!stop_) {
    pollfd p{impl_->master_fd, POLLIN, 0};
    const int r = ::poll(&p, 1, 2);
    if (r > 0 && (p.revents & POLLIN)) {
      const ssize_t n = ::read(impl_->master_fd, buf.data(), buf.size());
      if (n > 0) {
        endpoint_->FromHost({buf.data(), static_cast<size_t>(n)});
        from_host_ += static_cast<size_t>(n);
      }
      // EIO / POLLHUP until the host side has opened the port: keep waiting, as a device would.
    }
    if (r > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN)) ::usleep(1000);
    std::vector<uint8_t> out = endpoint_->ToHost();
    size_t off = 0;
    while (off < out.size() && !stop_) {
      const ssize_t w = ::write(impl_->master_fd, out.data() + off, out.size() - off);
      if (w > 0) off += static_cast<size_t>(w);
      else if (errno == EAGAIN || errno == EIO) ::usleep(500);
      else break;
    }
  }
}

}  // namespace nacre::testing
