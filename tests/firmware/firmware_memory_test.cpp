// Proves the firmware's embedded discipline: no heap after start-up. The test binary replaces the global
// operator new/delete (and, outside the sanitizers, malloc/calloc/realloc) with counting versions, and counts
// only while the firmware itself runs (Start, OnBytesReceived, Step); the host side of the test may allocate
// freely in between. A whole session is driven: identify, config, homing, moves, refusals, measurements
// (light, dark, saturated), retries, garbage, faults and the watchdog with its park.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "firmware-host/firmware/firmware.h"
#include "tests/firmware/test_hal.h"
#include "tests/sanitized.h"

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void Count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

// GCC 12 sees free() on memory from (our own, malloc-based) operator new and warns; the pair is consistent.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t n) {
  Count();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  Count();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  Count();
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  Count();
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

// malloc itself: glibc's __libc_* entry points let the test wrap it; the sanitizers own malloc, so there
// only operator new is counted.
#if !defined(NACRE_SANITIZED) && defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  Count();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  Count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  Count();
  return __libc_realloc(p, n);
}
}
constexpr bool kMallocCounted = true;
#else
constexpr bool kMallocCounted = false;
#endif

namespace nacre::fw::testing {
namespace {

using proto::Pose;

// A HAL wrapper whose Transmit does not allocate (the test HAL's output vectors are reserved up front), so
// every allocation counted belongs to the firmware.
class CountingRig {
 public:
  CountingRig() : rig_() {}
  TestRig& rig() { return rig_; }

  template <typename M>
  void Request(const M& m) {
    std::array<uint8_t, proto::kMaxEncodedFrame> buf;
    const size_t n = proto::EncodeRequest(m, seq_++, buf);
    last_.assign(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    Feed(last_);
  }
  void Feed(const std::vector<uint8_t>& bytes) {
    g_counting = true;
    rig_.fw().OnBytesReceived(Link::kUsb, bytes);
    g_counting = false;
    Drain();
  }
  void Retry() { Feed(last_); }
  // Steps time with counting on around each Step only.
  void Advance(uint64_t duration_us, uint64_t tick_us = 1000) {
    const uint64_t end = now_ + duration_us;
    uint64_t next_ping = now_ + 1000000;
    while (now_ < end) {
      now_ += tick_us;
      rig_.hal().now_us = now_;
      g_counting = true;
      rig_.fw().Step(now_);
      g_counting = false;
      if (now_ >= next_ping && keep_alive) {
        Request(proto::PingRequest{1});
        next_ping = now_ + 1000000;
      }
      Drain();
    }
  }
  bool keep_alive = true;

 private:
  void Drain() {
    for (int l = 0; l < 2; ++l) rig_.hal().output(static_cast<Link>(l)).clear();  // keeps capacity
  }
  TestRig rig_;
  uint16_t seq_ = 1;
  uint64_t now_ = 0;
  std::vector<uint8_t> last_;
};

TEST(Memory, NoHeapAfterStartUp) {
  // The counter works (else the test could not fail).
  // (Direct calls of ::operator new may not be elided, unlike new-expressions.)
  g_counting = true;
  void* volatile p = ::operator new(16);
  g_counting = false;
  ::operator delete(p);
  ASSERT_GE(g_allocations.exchange(0), 1);  // 2 when malloc is counted too
  if (kMallocCounted) {
    g_counting = true;
    void* volatile m = std::malloc(16);
    g_counting = false;
    std::free(m);
    ASSERT_GE(g_allocations.exchange(0), 1);
  }

  auto c = std::make_unique<CountingRig>();  // construction and Start happen here (Start at t = 0)
  g_allocations = 0;

  c->Request(proto::IdentifyRequest{});
  c->Request(proto::GetConfigRequest{});
  c->Request(proto::GetWavelengthsRequest{0, 255});
  c->Request(proto::HomeRequest{});
  c->Advance(120000000, 2000);
  ASSERT_TRUE(c->rig().fw().all_homed());
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(45, 0, 30, 180);
  c->Request(mv);
  c->Retry();
  c->Advance(10000000);
  mv.target = Pose::FromDeg(45, 0, 44, 2);  // in the zone: refused
  c->Request(mv);
  mv.target = Pose::FromDeg(45, 0, 30, -90);  // path checked, allowed
  c->Request(mv);
  c->Advance(2000000);
  c->Request(proto::StopRequest{});
  c->Advance(3000000);
  c->Request(proto::SetLampRequest{true});
  c->Advance(61000000, 5000);
  c->Request(proto::MeasureRequest{10000, 8, false});
  c->Advance(500000);
  c->Request(proto::MeasureRequest{30000, 2, false});  // saturates
  c->Advance(500000);
  c->Request(proto::MeasureRequest{10000, 4, true});
  c->Advance(500000);
  c->Feed({0x12, 0x34, 0x00, 0x07, 0x00});  // garbage
  c->rig().hal().stall_[2] = true;
  c->Advance(10000);
  c->rig().hal().stall_[2] = false;
  c->Request(proto::ClearFaultsRequest{});
  c->Request(proto::GetStatusRequest{});
  c->keep_alive = false;  // silence: watchdog, park
  c->Advance(20000000);
  EXPECT_TRUE(c->rig().fw().faults() & proto::fault::kWatchdog);
  EXPECT_EQ(c->rig().fw().Status().position, c->rig().config().park);

  EXPECT_EQ(g_allocations.load(), 0) << "the firmware allocated after start-up"
                                     << (kMallocCounted
                                             ? " (operator new and malloc counted)"
                                             : " (operator new counted; malloc owned by the sanitizer)");
  std::printf("sizeof(Firmware) = %zu bytes, all of the firmware's memory; malloc counted: %s\n",
              sizeof(Firmware), kMallocCounted ? "yes" : "no");
}

}  // namespace
}  // namespace nacre::fw::testing
