// Ties the protocol model's constants (firmware-host/protocol/link.pml, the lines marked "code") to the
// code's, and checks the timing assumption behind its clock: a working host is never silent for as long as
// the watchdog.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "drivers/client.h"
#include "drivers/rig.h"
#include "drivers/scan/scanner.h"
#include "firmware-host/firmware/config.h"
#include "firmware-host/firmware/firmware.h"
#include "firmware-host/protocol/frame.h"

namespace nacre {
namespace {

// The model's "#define NAME value /* code: ... */" lines.
std::map<std::string, long> CodeConstants() {
  std::ifstream in(NACRE_PROTOCOL_MODEL);
  EXPECT_TRUE(in) << NACRE_PROTOCOL_MODEL;
  std::map<std::string, long> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("#define ", 0) != 0 || line.find("/* code:") == std::string::npos) continue;
    std::istringstream words(line.substr(8));
    std::string name;
    long value = 0;
    words >> name >> value;
    out[name] = value;
  }
  return out;
}

TEST(ProtocolModelTest, ConstantsAreTheCodes) {
  const std::map<std::string, long> model = CodeConstants();
  ASSERT_EQ(model.size(), 4u) << "the model's constants marked 'code' changed: update this test";
  EXPECT_EQ(model.at("REPLAY_SLOTS"), fw::Firmware::kReplaySlots);
  EXPECT_EQ(model.at("ATTEMPTS"), drivers::ClientOptions{}.attempts);
  EXPECT_EQ(model.at("SCAN_ATTEMPTS"), scan::ScanOptions{}.attempts);
  EXPECT_EQ(model.at("SEQ_SPACE"), 1L << (8 * sizeof(proto::FrameHeader{}.seq)));
}

// The model's clock runs only while the host is silent: a working host sends a frame at least every
// response timeout (a retry) or poll period (the heartbeat while it waits), both far inside the default
// watchdog. (A watchdog set near its 200 ms minimum is not covered: a host waiting out one 200 ms response
// timeout may trip it.)
TEST(ProtocolModelTest, WorkingHostNeverSilentForTheWatchdog) {
  const fw::RigConfig config = fw::DefaultRigConfig();
  const drivers::RigOptions rig;
  EXPECT_LT(4 * rig.client.response_timeout_ms, static_cast<int>(config.watchdog_timeout_ms));
  EXPECT_LT(4 * rig.poll_ms, static_cast<int>(config.watchdog_timeout_ms));
}

}  // namespace
}  // namespace nacre
