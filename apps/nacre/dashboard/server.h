// The live dashboard's web server (docs/dashboard.md): a read-only page and its event stream (server-sent
// events) on cpp-httplib, on threads of its own. The producer (the scan, the on-line fit) only publishes
// into an EventLog, which takes a mutex for as long as a vector push or a pointer swap lasts; each
// browser reads the log at its own pace from the server's threads, so a slow or stalled browser delays
// nothing but its own stream (and is dropped when a write has waited 5 s).
//
// What the server enforces: it listens where it is told (the caller defaults to loopback); a request
// whose Host header does not name this server gets 403 (DNS rebinding); only GET and HEAD are served,
// and POST where an extra route takes it (any other method: 405); bodies over max_body (1 KiB) get 413,
// header lines over 8 KiB and malformed requests 400 (cpp-httplib's parser); at most 8 event streams at a
// time (the next gets 503), so that the page and its script can always be served.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/status.h"

namespace httplib {
class Server;
}

namespace nacre::dashboard {

// The events the page is sent. Two kinds: appended ones, which every browser receives in full and in
// order, including one that connects late (a sample, a refit's parameters), and slots, of which only the
// latest value counts (the rig's status, the current fit's spectra, the end). The log grows with the
// appended events only (one per sample and one per refit): its size is bounded by the scan's plan.
// Thread-safe.
class EventLog {
 public:
  struct Event {
    std::string type;
    std::shared_ptr<const std::string> json;  // one line of JSON
  };
  // Where one reader is: appended events seen, and the version of each slot it has.
  struct Cursor {
    size_t next = 0;
    std::vector<uint64_t> slot_versions;
  };

  void Append(std::string type, std::string json);
  void Replace(const std::string& type, std::string json);
  // Events the cursor has not seen, appended ones first (in order, at most max_events), then the slots
  // that changed, waiting up to `timeout` for one. Empty after the timeout, or once Wake() was called.
  std::vector<Event> Next(Cursor* cursor, std::chrono::milliseconds timeout, size_t max_events = 256);
  // Every event, as a JSON array of {"type": ..., "data": ...}: what a new reader would be sent.
  std::string SnapshotJson() const;
  // Wakes every waiting reader (the server is stopping).
  void Wake();

 private:
  struct Slot {
    std::string type;
    uint64_t version = 0;
    std::shared_ptr<const std::string> json;
  };
  bool HasNewLocked(const Cursor& c) const;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Event> log_;
  std::vector<Slot> slots_;
  bool woken_ = false;
};

// Where to listen: from --dashboard [HOST:]PORT.
struct ListenAddress {
  std::string host = "127.0.0.1";  // without brackets for IPv6
  int port = 0;                    // 0: any free port
};
// Parses "[HOST:]PORT" ("8080", "0.0.0.0:8080", "localhost:0", "[::1]:8080"); the host defaults to
// 127.0.0.1. The error names the option, the value and what was expected.
StatusOr<ListenAddress> ParseListenAddress(const std::string& spec,
                                           const std::string& option = "--dashboard");

// Whether a request's Host header names this server: "name" or "name:port" with the port this server
// listens on, the name being localhost, an IP address literal (a DNS rebinding attack needs a name of
// the attacker's, never a literal), the host it was told to listen on, or this machine's host name.
// Names compare case-insensitively.
bool HostHeaderAllowed(const std::string& header, const std::string& listen_host, int port,
                       const std::string& machine_name);

// Where Debian's libjs-chart.js installs Chart.js (its UMD build, which the page loads from /chart.js).
const char* DebianChartJsPath();

// An answer of an extra route.
struct Reply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
};
// A route beyond the dashboard's own (the paint studio's, docs/studio.md). GET routes get an empty body;
// POST routes get the request body, at most ServerOptions::max_body bytes, declared by Content-Length and
// of type application/json (a cross-site form cannot send that without a CORS preflight, which gets
// 405), from a page of this server (an Origin header, when there is one, must be this server's).
struct Route {
  std::string method;  // "GET" or "POST"
  std::string path;
  std::function<Reply(const std::string& body)> handler;
};

struct ServerOptions {
  ListenAddress listen;
  std::string name = "dashboard";             // in the messages
  std::string listen_option = "--dashboard";  // the option that gave the address, in the messages
  std::string page_html;                      // the page at /
  std::string page_js;                        // its script, at /page.js
  std::string chart_js_path;                  // served at /chart.js when readable; empty: none
  int max_streams = 8;
  // The largest request body: a declared larger one gets 413. Only POST routes read one.
  size_t max_body = 1024;
  std::vector<Route> routes;
};

class Server {
 public:
  // Binds (an error names the address when it cannot) and starts serving on its own threads.
  static StatusOr<std::unique_ptr<Server>> Start(ServerOptions options, std::shared_ptr<EventLog> log);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const { return port_; }
  std::string Url() const;  // http://HOST:PORT/
  bool has_chart_js() const { return !chart_js_.empty(); }
  // Ends every stream and stops serving; waits for the server's threads (a write in progress to a
  // stalled browser times out within 5 s).
  void Stop();

 private:
  Server(ServerOptions options, std::shared_ptr<EventLog> log);
  void Routes();

  ServerOptions options_;
  std::shared_ptr<EventLog> log_;
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  std::string chart_js_;
  std::string machine_name_;
  int port_ = 0;
  std::atomic<int> streams_{0};
  std::atomic<bool> stopping_{false};
};

}  // namespace nacre::dashboard
