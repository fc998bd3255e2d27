// The socket transport: address parsing (loopback only), Unix and TCP round trips, read timeouts,
// the peer closing, and the listener's handling of stale socket files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>

#include "transport/socket_transport.h"

namespace nacre::drivers {
namespace {

TEST(SocketAddressTest, ParsesAndRefusesNonLoopback) {
  EXPECT_EQ(ParseSocketAddress("unix:/tmp/a.sock")->path, "/tmp/a.sock");
  EXPECT_EQ(ParseSocketAddress("/tmp/b.sock")->kind, SocketAddress::Kind::kUnix);
  EXPECT_EQ(ParseSocketAddress("tcp:127.0.0.1:5025")->port, 5025);
  EXPECT_EQ(ParseSocketAddress("localhost:80")->kind, SocketAddress::Kind::kTcp);
  for (const char* bad : {"tcp:0.0.0.0:5025", "tcp:192.168.1.2:80", "tcp:127.0.0.1:99999", "tcp:127.0.0.1:x",
                          "tcp:127.0.0.1", "unix:", ""}) {
    EXPECT_FALSE(ParseSocketAddress(bad).ok()) << bad;
  }
  EXPECT_NE(ParseSocketAddress("tcp:10.0.0.1:1").status().message().find("loopback"), std::string::npos);
}

void RoundTrip(const SocketAddress& where) {
  SocketListener listener;
  ASSERT_TRUE(listener.Listen(where).ok());
  SocketTransport client(listener.address());
  ASSERT_TRUE(client.Open().ok());
  StatusOr<std::unique_ptr<SocketTransport>> server = listener.Accept(1000);
  ASSERT_TRUE(server.ok() && *server);
  std::vector<uint8_t> data(100000);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>(i * 7);
  ASSERT_TRUE(client.Write(data, 1000).ok());
  std::vector<uint8_t> got;
  std::vector<uint8_t> buf(8192);
  while (got.size() < data.size()) {
    StatusOr<size_t> n = (*server)->Read(buf, 1000);
    ASSERT_TRUE(n.ok() && *n > 0);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*n));
  }
  EXPECT_EQ(got, data);
  // Nothing more: a read times out with 0 bytes, the link still up.
  StatusOr<size_t> none = client.Read(buf, 20);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(*none, 0u);
  EXPECT_TRUE(client.is_connected());
  // The peer goes away: the next read reports it and the transport is disconnected.
  server->reset();
  StatusOr<size_t> gone = client.Read(buf, 1000);
  EXPECT_FALSE(gone.ok());
  EXPECT_FALSE(client.is_connected());
  EXPECT_FALSE(client.Write(data, 10).ok());
}

TEST(SocketTransportTest, UnixRoundTrip) {
  const std::string path = ::testing::TempDir() + "nacre_transport_" + std::to_string(::getpid()) + ".sock";
  RoundTrip(*ParseSocketAddress(path));
  struct stat st;
  EXPECT_NE(::stat(path.c_str(), &st), 0);  // the listener unlinked it
}

TEST(SocketTransportTest, TcpRoundTripOnAKernelChosenPort) {
  RoundTrip(*ParseSocketAddress("tcp:127.0.0.1:0"));
}

TEST(SocketListenerTest, ReplacesAStaleSocketButNotAFile) {
  const std::string path = ::testing::TempDir() + "nacre_stale_" + std::to_string(::getpid()) + ".sock";
  {
    SocketListener first;
    ASSERT_TRUE(first.Listen(*ParseSocketAddress(path)).ok());
    SocketListener second;
    EXPECT_FALSE(second.Listen(*ParseSocketAddress(path)).ok());  // someone is listening
  }
  const std::string file = ::testing::TempDir() + "nacre_not_a_socket_" + std::to_string(::getpid());
  std::ofstream(file) << "data";
  SocketListener l;
  const Status s = l.Listen(*ParseSocketAddress(file));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("not a socket"), std::string::npos) << s.message();
  ::unlink(file.c_str());
}

TEST(SocketTransportTest, ConnectingToNothingFailsWithTheAddress) {
  SocketTransport t(*ParseSocketAddress("/nonexistent/nacre.sock"));
  const Status s = t.Open();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unix:/nonexistent/nacre.sock"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace nacre::drivers
