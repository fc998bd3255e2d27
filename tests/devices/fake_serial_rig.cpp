#include "tests/devices/fake_serial_rig.h"

#include <poll.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <umockdev.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace nacre::testing {

struct FakeSerialRig::Impl {
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  int master_fd = -1;  // ours (the pty behind the device node)
  std::string node_link;
  bool ioctl_attached = false;
  std::mutex io_mu;  // held by the pump while it uses master_fd, and by Unplug / Plug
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
    : impl_(new Impl), endpoint_(std::move(endpoint)), serial_(std::move(serial)) {
  impl_->testbed = umockdev_testbed_new();
  impl_->handler = umockdev_ioctl_base_new();
  g_signal_connect(impl_->handler, "handle-ioctl", G_CALLBACK(&Impl::OnIoctl), impl_.get());
  Add();
  pump_ = std::thread([this] { Pump(); });
}

void FakeSerialRig::Add() {
  // A USB device, its CDC-ACM interface, and the tty class device under it (as the kernel lays them out);
  // libserialport reads busnum, devnum, idVendor, idProduct, manufacturer, product and serial from the
  // USB device, found through the tty's "device" link.
  const std::string record =
      "P: /devices/pci0000:00/usb1/1-3/1-3:1.0/tty/ttyACM0\n"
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
      "A: serial=" +
      serial_ + "\\n\n";
  GError* error = nullptr;
  if (!umockdev_testbed_add_from_string(impl_->testbed, record.c_str(), &error)) {
    std::fprintf(stderr, "FakeSerialRig: %s\n", error ? error->message : "add_from_string failed");
    std::abort();
  }
  // The device node: our own pty (umockdev would make one for a "N:" line, but keeps its master open
  // for the testbed's lifetime, so the port could never go away). The node is a link to the pty's slave
  // side; closing the master hangs the slave up, which is what the host sees when the device leaves.
  int slave_fd = -1;
  char slave_name[256] = {};
  if (::openpty(&impl_->master_fd, &slave_fd, slave_name, nullptr, nullptr) != 0) {
    std::fprintf(stderr, "FakeSerialRig: openpty: %s\n", std::strerror(errno));
    std::abort();
  }
  ::close(slave_fd);
  impl_->node_link = std::string(umockdev_testbed_get_root_dir(impl_->testbed)) + devnode_;
  ::mkdir((std::string(umockdev_testbed_get_root_dir(impl_->testbed)) + "/dev").c_str(), 0755);
  ::unlink(impl_->node_link.c_str());
  if (::symlink(slave_name, impl_->node_link.c_str()) != 0) {
    std::fprintf(stderr, "FakeSerialRig: linking %s: %s\n", impl_->node_link.c_str(), std::strerror(errno));
    std::abort();
  }
  if (!impl_->ioctl_attached) {
    umockdev_testbed_attach_ioctl(impl_->testbed, devnode_.c_str(), impl_->handler, nullptr);
    impl_->ioctl_attached = true;
  }
  // Raw mode on the master side, so the line discipline passes bytes through unchanged.
  termios t;
  if (tcgetattr(impl_->master_fd, &t) == 0) {
    cfmakeraw(&t);
    tcsetattr(impl_->master_fd, TCSANOW, &t);
  }
  plugged_ = true;
}

void FakeSerialRig::Unplug() {
  std::lock_guard<std::mutex> lock(impl_->io_mu);
  if (!plugged_) return;
  plugged_ = false;
  umockdev_testbed_uevent(impl_->testbed, "/sys/devices/pci0000:00/usb1/1-3", "remove");
  // Child first: removing a parent leaves the children's /sys/class links behind.
  for (const char* path : {"/sys/devices/pci0000:00/usb1/1-3/1-3:1.0/tty/ttyACM0",
                           "/sys/devices/pci0000:00/usb1/1-3/1-3:1.0", "/sys/devices/pci0000:00/usb1/1-3"})
    umockdev_testbed_remove_device(impl_->testbed, path);
  // A real system keeps /sys/class/tty when its last USB port leaves (the console and built-in UARTs).
  const std::string root = umockdev_testbed_get_root_dir(impl_->testbed);
  ::mkdir((root + "/sys/class").c_str(), 0755);
  ::mkdir((root + "/sys/class/tty").c_str(), 0755);
  ::unlink(impl_->node_link.c_str());
  ::close(impl_->master_fd);  // the host's descriptor is hung up: its reads and writes fail with EIO
  impl_->master_fd = -1;
}

void FakeSerialRig::Plug() {
  std::lock_guard<std::mutex> lock(impl_->io_mu);
  if (plugged_) return;
  Add();
  umockdev_testbed_uevent(impl_->testbed, "/sys/devices/pci0000:00/usb1/1-3", "add");
}

FakeSerialRig::~FakeSerialRig() {
  stop_ = true;
  if (pump_.joinable()) pump_.join();
  if (impl_->master_fd >= 0) ::close(impl_->master_fd);
  g_clear_object(&impl_->testbed);
  g_clear_object(&impl_->handler);
}

void FakeSerialRig::Pump() {
  std::vector<uint8_t> buf(4096);
  while (!stop_) {
    std::unique_lock<std::mutex> lock(impl_->io_mu);
    if (!plugged_) {
      lock.unlock();
      ::usleep(1000);
      continue;
    }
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
      if (w > 0)
        off += static_cast<size_t>(w);
      else if (errno == EAGAIN)
        ::usleep(500);
      else
        break;  // EIO: the port is not open on the host side; what a device sends then is lost
    }
  }
}

}  // namespace nacre::testing
