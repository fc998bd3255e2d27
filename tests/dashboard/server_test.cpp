// The dashboard server's pieces that need no browser: the --dashboard address, the Host header check
// against DNS rebinding, and the event log's order and late readers (tests/dashboard/dashboard_test.sh
// runs the whole page in a browser during a scan).
#include "apps/nacre/dashboard/server.h"

#include <gtest/gtest.h>

#include <thread>

namespace nacre::dashboard {
namespace {

using std::chrono::milliseconds;

TEST(ParseListenAddressTest, HostDefaultsToLoopback) {
  auto a = ParseListenAddress("8080");
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a->host, "127.0.0.1");
  EXPECT_EQ(a->port, 8080);
  a = ParseListenAddress("0.0.0.0:0");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "0.0.0.0");
  EXPECT_EQ(a->port, 0);
  a = ParseListenAddress("[::1]:9000");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "::1");
  EXPECT_EQ(a->port, 9000);
}

TEST(ParseListenAddressTest, BadAddressesNameTheValue) {
  for (const char* bad : {"", "x", ":80", "host:", "host:65536", "host:-1", "host:8o", "::1:80", "[::1]",
                          "[::1]80", "[nothost]:80", "80000000000"}) {
    auto a = ParseListenAddress(bad);
    ASSERT_FALSE(a.ok()) << bad;
    EXPECT_NE(a.status().message().find(std::string("'") + bad + "'"), std::string::npos)
        << a.status().message();
  }
}

TEST(HostHeaderTest, LoopbackNamesAndLiteralsPassForeignNamesDoNot) {
  EXPECT_TRUE(HostHeaderAllowed("127.0.0.1:8080", "127.0.0.1", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("localhost:8080", "127.0.0.1", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("LocalHost", "127.0.0.1", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("[::1]:8080", "127.0.0.1", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("192.168.1.7:8080", "0.0.0.0", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("box:8080", "0.0.0.0", 8080, "box"));
  EXPECT_TRUE(HostHeaderAllowed("rig.lab:8080", "rig.lab", 8080, "box"));
  // A rebinding attack's own name, with or without the port; the right name on another port; junk.
  EXPECT_FALSE(HostHeaderAllowed("evil.example:8080", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("evil.example", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("localhost.evil.example", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("127.0.0.1:8081", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed(":8080", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("[evil]:8080", "127.0.0.1", 8080, "box"));
  EXPECT_FALSE(HostHeaderAllowed("localhost:80:80", "127.0.0.1", 80, "box"));
  EXPECT_FALSE(HostHeaderAllowed("localhost:", "127.0.0.1", 8080, "box"));
}

std::vector<std::string> Types(const std::vector<EventLog::Event>& events) {
  std::vector<std::string> t;
  for (const auto& e : events) t.push_back(e.type + "=" + *e.json);
  return t;
}

TEST(EventLogTest, AppendedEventsInOrderThenTheLatestOfEachSlot) {
  EventLog log;
  log.Append("sample", "1");
  log.Replace("status", "\"a\"");
  log.Append("sample", "2");
  log.Replace("status", "\"b\"");
  EventLog::Cursor early;
  EXPECT_EQ(Types(log.Next(&early, milliseconds(0))),
            (std::vector<std::string>{"sample=1", "sample=2", "status=\"b\""}));
  // Nothing new: the wait times out empty.
  EXPECT_TRUE(log.Next(&early, milliseconds(10)).empty());
  log.Append("sample", "3");
  log.Replace("end", "{}");
  EXPECT_EQ(Types(log.Next(&early, milliseconds(0))), (std::vector<std::string>{"sample=3", "end={}"}));
  // A reader that comes late gets everything, the slots at their latest.
  EventLog::Cursor late;
  EXPECT_EQ(Types(log.Next(&late, milliseconds(0))),
            (std::vector<std::string>{"sample=1", "sample=2", "sample=3", "status=\"b\"", "end={}"}));
  EXPECT_EQ(log.SnapshotJson(),
            "[\n{\"type\":\"sample\",\"data\":1},\n{\"type\":\"sample\",\"data\":2},\n{\"type\":\"sample\","
            "\"data\":3},"
            "\n{\"type\":\"status\",\"data\":\"b\"},\n{\"type\":\"end\",\"data\":{}}\n]\n");
}

TEST(EventLogTest, BatchesAreBoundedAndSlotsWaitForTheEventsBeforeThem) {
  EventLog log;
  for (int i = 0; i < 5; ++i) log.Append("sample", std::to_string(i));
  log.Replace("fit_model", "4");
  EventLog::Cursor c;
  EXPECT_EQ(Types(log.Next(&c, milliseconds(0), 3)),
            (std::vector<std::string>{"sample=0", "sample=1", "sample=2"}));
  EXPECT_EQ(Types(log.Next(&c, milliseconds(0), 3)),
            (std::vector<std::string>{"sample=3", "sample=4", "fit_model=4"}));
}

TEST(EventLogTest, AWaitingReaderWakesOnPublishAndOnWake) {
  EventLog log;
  EventLog::Cursor c;
  std::thread publisher([&] {
    std::this_thread::sleep_for(milliseconds(50));
    log.Append("sample", "1");
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Types(log.Next(&c, milliseconds(10000))), (std::vector<std::string>{"sample=1"}));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(5000));
  publisher.join();
  std::thread stopper([&] {
    std::this_thread::sleep_for(milliseconds(50));
    log.Wake();
  });
  EXPECT_TRUE(log.Next(&c, milliseconds(10000)).empty());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(5000));
  stopper.join();
}

}  // namespace
}  // namespace nacre::dashboard
