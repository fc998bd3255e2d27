#include "apps/nacre/dashboard/server.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

namespace nacre::dashboard {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool IsIpLiteral(const std::string& name) {
  unsigned char buf[16];
  return inet_pton(AF_INET, name.c_str(), buf) == 1 || inet_pton(AF_INET6, name.c_str(), buf) == 1;
}

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The port of "[HOST:]PORT", or -1.
int ParsePort(const std::string& s) {
  if (!AllDigits(s) || s.size() > 5) return -1;
  const int p = std::stoi(s);
  return p <= 65535 ? p : -1;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void PlainError(httplib::Response& res, int status, const std::string& why) {
  res.status = status;
  res.set_header("Connection", "close");
  res.set_content(why + "\n", "text/plain; charset=utf-8");
}

}  // namespace

void EventLog::Append(std::string type, std::string json) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    log_.push_back({std::move(type), std::make_shared<const std::string>(std::move(json))});
  }
  changed_.notify_all();
}

void EventLog::Replace(const std::string& type, std::string json) {
  auto value = std::make_shared<const std::string>(std::move(json));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = std::find_if(slots_.begin(), slots_.end(), [&](const Slot& s) { return s.type == type; });
    if (it == slots_.end()) {
      slots_.push_back({type, 1, std::move(value)});
    } else {
      it->version++;
      it->json = std::move(value);
    }
  }
  changed_.notify_all();
}

bool EventLog::HasNewLocked(const Cursor& c) const {
  if (c.next < log_.size() || c.slot_versions.size() < slots_.size()) return true;
  for (size_t i = 0; i < slots_.size(); ++i)
    if (c.slot_versions[i] != slots_[i].version) return true;
  return false;
}

std::vector<EventLog::Event> EventLog::Next(Cursor* c, std::chrono::milliseconds timeout, size_t max_events) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return woken_ || HasNewLocked(*c); });
  std::vector<Event> out;
  if (woken_) return out;
  const size_t end = std::min(log_.size(), c->next + max_events);
  out.insert(out.end(), log_.begin() + static_cast<std::ptrdiff_t>(c->next),
             log_.begin() + static_cast<std::ptrdiff_t>(end));
  c->next = end;
  if (c->next < log_.size()) return out;  // the slots follow the appended events they refer to
  c->slot_versions.resize(slots_.size(), 0);
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (c->slot_versions[i] == slots_[i].version) continue;
    c->slot_versions[i] = slots_[i].version;
    out.push_back({slots_[i].type, slots_[i].json});
  }
  return out;
}

std::string EventLog::SnapshotJson() const {
  std::vector<Event> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    all = log_;
    for (const Slot& s : slots_) all.push_back({s.type, s.json});
  }
  std::string out = "[";
  for (size_t i = 0; i < all.size(); ++i) {
    out += (i ? ",\n" : "\n");
    out += "{\"type\":\"" + all[i].type + "\",\"data\":" + *all[i].json + "}";
  }
  out += "\n]\n";
  return out;
}

void EventLog::Wake() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    woken_ = true;
  }
  changed_.notify_all();
}

const char* DebianChartJsPath() { return NACRE_CHART_JS; }

StatusOr<ListenAddress> ParseListenAddress(const std::string& spec, const std::string& option) {
  const Status bad = Status::Error(option + " '" + spec +
                                   "': expected [HOST:]PORT with PORT in 0..65535 (0: any free "
                                   "port), e.g. 8080, 127.0.0.1:8080 or [::1]:8080");
  ListenAddress a;
  std::string port = spec;
  if (!spec.empty() && spec[0] == '[') {
    const size_t close = spec.find(']');
    if (close == std::string::npos || close + 1 >= spec.size() || spec[close + 1] != ':') return bad;
    a.host = spec.substr(1, close - 1);
    port = spec.substr(close + 2);
    unsigned char buf[16];
    if (inet_pton(AF_INET6, a.host.c_str(), buf) != 1) return bad;
  } else if (const size_t colon = spec.rfind(':'); colon != std::string::npos) {
    a.host = spec.substr(0, colon);
    port = spec.substr(colon + 1);
    if (a.host.empty() || a.host.find(':') != std::string::npos) return bad;
  }
  a.port = ParsePort(port);
  if (a.port < 0) return bad;
  return a;
}

bool HostHeaderAllowed(const std::string& header, const std::string& listen_host, int port,
                       const std::string& machine_name) {
  std::string name, rest;
  if (!header.empty() && header[0] == '[') {
    const size_t close = header.find(']');
    if (close == std::string::npos) return false;
    name = header.substr(1, close - 1);
    rest = header.substr(close + 1);
    unsigned char buf[16];
    if (inet_pton(AF_INET6, name.c_str(), buf) != 1) return false;
  } else {
    const size_t colon = header.find(':');
    name = header.substr(0, colon);
    rest = colon == std::string::npos ? "" : header.substr(colon);
  }
  if (!rest.empty() && (rest[0] != ':' || ParsePort(rest.substr(1)) != port)) return false;
  name = Lower(name);
  if (name.empty()) return false;
  return name == "localhost" || IsIpLiteral(name) || name == Lower(listen_host) ||
         (!machine_name.empty() && name == Lower(machine_name));
}

Server::Server(ServerOptions options, std::shared_ptr<EventLog> log)
    : options_(std::move(options)), log_(std::move(log)), http_(std::make_unique<httplib::Server>()) {
  if (!options_.chart_js_path.empty()) chart_js_ = ReadFile(options_.chart_js_path);
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) == 0) machine_name_ = host;
}

Server::~Server() { Stop(); }

std::string Server::Url() const {
  const std::string& h = options_.listen.host;
  const bool v6 = h.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + h + "]" : h) + ":" + std::to_string(port_) + "/";
}

StatusOr<std::unique_ptr<Server>> Server::Start(ServerOptions options, std::shared_ptr<EventLog> log) {
  std::unique_ptr<Server> s(new Server(std::move(options), std::move(log)));
  s->Routes();
  const ListenAddress& a = s->options_.listen;
  const std::string where =
      s->options_.listen_option + ": cannot listen on " + a.host + " port " + std::to_string(a.port);
  if (a.port == 0) {
    s->port_ = s->http_->bind_to_any_port(a.host);
    if (s->port_ <= 0) return Status::Error(where + " (is the host an address of this machine?)");
  } else {
    if (!s->http_->bind_to_port(a.host, a.port))
      return Status::Error(where + " (in use, or not an address of this machine)");
    s->port_ = a.port;
  }
  httplib::Server* http = s->http_.get();
  s->thread_ = std::thread([http] { http->listen_after_bind(); });
  return s;
}

void Server::Stop() {
  if (stopping_.exchange(true)) return;
  log_->Wake();
  http_->stop();
  if (thread_.joinable()) thread_.join();
}

void Server::Routes() {
  httplib::Server& h = *http_;
  // Few threads and short timeouts: a browser that stops reading is dropped after 5 s of a blocked write,
  // one that sends nothing after 5 s.
  h.new_task_queue = [n = options_.max_streams] {
    return new httplib::ThreadPool(static_cast<size_t>(n) + 4);
  };
  h.set_read_timeout(5, 0);
  h.set_write_timeout(5, 0);
  h.set_keep_alive_timeout(5);
  h.set_payload_max_length(options_.max_body);
  bool posts = false;
  for (const Route& r : options_.routes) posts = posts || r.method == "POST";
  h.set_pre_routing_handler([this, posts](const httplib::Request& req, httplib::Response& res) {
    const std::string& name = options_.name;
    if (req.get_header_value_count("Host") != 1) {
      PlainError(res, 400, "exactly one Host header expected");
      return httplib::Server::HandlerResponse::Handled;
    }
    const std::string host = req.get_header_value("Host");
    if (!HostHeaderAllowed(host, options_.listen.host, port_, machine_name_)) {
      PlainError(res, 403, "Host header '" + host + "' does not name this " + name);
      return httplib::Server::HandlerResponse::Handled;
    }
    // Bodies are read only by POST routes, up to max_body, and only when declared by Content-Length: a
    // declared one over the limit is refused, a chunked one too.
    if (req.has_header("Transfer-Encoding")) {
      PlainError(res, 400,
                 posts ? "the " + name + " takes no chunked request body"
                       : "the " + name + " takes no request body");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Content-Length") &&
        req.get_header_value<uint64_t>("Content-Length") > static_cast<uint64_t>(options_.max_body)) {
      PlainError(res, 413, "request body too large");
      return httplib::Server::HandlerResponse::Handled;
    }
    const bool post = posts && req.method == "POST";
    if (req.method != "GET" && req.method != "HEAD" && !post) {
      res.set_header("Allow", posts ? "GET, HEAD, POST" : "GET, HEAD");
      PlainError(res, 405,
                 posts ? "the " + name + " does not serve " + req.method
                       : "the " + name + " is read-only: " + req.method + " is not served");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (post) {
      // Against cross-site requests: only this server's page may post, and only JSON.
      const std::string type = req.get_header_value("Content-Type");
      if (type.rfind("application/json", 0) != 0) {
        PlainError(res, 415, "POST takes Content-Type: application/json");
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.has_header("Origin") && req.get_header_value("Origin") != "http://" + host) {
        PlainError(res, 403, "Origin '" + req.get_header_value("Origin") + "' is not this " + name);
        return httplib::Server::HandlerResponse::Handled;
      }
      if (!req.has_header("Content-Length")) {
        PlainError(res, 411, "POST needs a Content-Length");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // Every answer: not to be framed, sniffed or cached, and no script or connection from elsewhere.
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("X-Frame-Options", "DENY");
    res.set_header("Cache-Control", "no-store");
    res.set_header("Content-Security-Policy",
                   "default-src 'none'; script-src 'self'; style-src 'unsafe-inline'; "
                   "img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'");
    return httplib::Server::HandlerResponse::Unhandled;
  });
  h.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.body.empty()) res.set_content(std::to_string(res.status) + "\n", "text/plain; charset=utf-8");
  });
  h.Get("/", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(options_.page_html, "text/html; charset=utf-8");
  });
  h.Get("/page.js", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(options_.page_js, "text/javascript; charset=utf-8");
  });
  h.Get("/chart.js", [this](const httplib::Request&, httplib::Response& res) {
    if (chart_js_.empty()) {
      PlainError(res, 404, "Chart.js is not installed (Debian's libjs-chart.js; scripts/setup installs it)");
      return;
    }
    res.set_content(chart_js_, "text/javascript; charset=utf-8");
  });
  h.Get("/state.json", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(log_->SnapshotJson(), "application/json");
  });
  for (const Route& r : options_.routes) {
    auto handler = [f = r.handler](const httplib::Request& req, httplib::Response& res) {
      const Reply reply = f(req.body);
      res.status = reply.status;
      if (reply.status >= 400) res.set_header("Connection", "close");
      res.set_content(reply.body, reply.content_type);
    };
    if (r.method == "POST") {
      h.Post(r.path, handler);
    } else {
      h.Get(r.path, handler);
    }
  }
  h.Get("/events", [this](const httplib::Request&, httplib::Response& res) {
    if (streams_.fetch_add(1) >= options_.max_streams) {
      streams_--;
      PlainError(res, 503, "too many dashboard pages open at once");
      return;
    }
    auto cursor = std::make_shared<EventLog::Cursor>();
    auto quiet_since =
        std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, cursor, quiet_since](size_t, httplib::DataSink& sink) {
          if (stopping_) return false;
          std::string out;
          for (const EventLog::Event& e : log_->Next(cursor.get(), std::chrono::milliseconds(1000)))
            out += "event: " + e.type + "\ndata: " + *e.json + "\n\n";
          const auto now = std::chrono::steady_clock::now();
          if (out.empty() && now - *quiet_since > std::chrono::seconds(15)) out = ": still here\n\n";
          if (out.empty()) return true;
          *quiet_since = now;
          return sink.write(out.data(), out.size());
        },
        [this](bool) { streams_--; });
  });
}

}  // namespace nacre::dashboard
