#include "apps/nacre/scan_dashboard.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <exception>
#include <iostream>
#include <thread>

#include "apps/nacre/cli.h"
#include "drivers/client.h"
#include "firmware-host/protocol/units.h"

namespace nacre::embedded {
extern const char* const dashboard_page_html;
extern const char* const dashboard_page_js;
}  // namespace nacre::embedded

namespace nacre::cli {
namespace {

nlohmann::json LabJson(const Lab& l) { return {l.L, l.a, l.b}; }

nlohmann::json GeometryJson(const Geometry& g) {
  return {{"theta_i", g.in.theta_deg},
          {"phi_i", g.in.phi_deg},
          {"theta_o", g.out.theta_deg},
          {"phi_o", g.out.phi_deg}};
}

nlohmann::json RigJson(const proto::StatusResponse& st) {
  nlohmann::json position = nlohmann::json::object(), temperatures = nlohmann::json::object();
  nlohmann::json homed = nlohmann::json::array(), moving = nlohmann::json::array();
  for (int i = 0; i < proto::kAxisCount; ++i) {
    const std::string axis(proto::ToString(static_cast<proto::Axis>(i)));
    position[axis] = st.position.mdeg[static_cast<size_t>(i)] * 1e-3;
    if (st.homed_mask & (1u << i)) homed.push_back(axis);
    if (st.moving_mask & (1u << i)) moving.push_back(axis);
  }
  for (int i = 0; i < proto::kTemperatureCount; ++i)
    temperatures[std::string(proto::ToString(static_cast<proto::TemperatureSensor>(i)))] =
        proto::CelsiusFromMilliCelsius(st.temperature_mc[static_cast<size_t>(i)]);
  return {{"motion", std::string(proto::ToString(st.motion_state))},
          {"measurement", std::string(proto::ToString(st.measurement_state))},
          {"position_deg", position},
          {"homed", homed},
          {"moving", moving},
          {"lamp", std::string(proto::ToString(st.lamp_state))},
          {"lamp_on_s", st.lamp_on_ms * 1e-3},
          {"shutter_open", st.shutter_open},
          {"faults", drivers::DescribeFaults(st.faults)},
          {"fault_mask", st.faults},
          {"temperatures_c", temperatures},
          {"watchdog_ms", st.watchdog_timeout_ms},
          {"uptime_s", static_cast<double>(st.uptime_us) * 1e-6}};
}

volatile std::sig_atomic_t g_linger_interrupted = 0;
extern "C" void OnLingerSignal(int) { g_linger_interrupted = 1; }

}  // namespace

nlohmann::json ScanSummaryJson(const scan::ScanSummary& s) {
  nlohmann::json failed = nlohmann::json::array();
  for (const auto& f : s.failed) failed.push_back({{"index", f.plan_index}, {"reason", f.reason}});
  return {{"planned", s.planned},
          {"measured", s.measured},
          {"already_recorded", s.already_done},
          {"failed", failed},
          {"retried_geometries", s.retried_geometries},
          {"faults_cleared", s.faults_cleared},
          {"rehomes", s.rehomes},
          {"reconnects", s.link.reconnects},
          {"request_retries", s.link.retries},
          {"round_trip_ms", s.link.srtt_ms},
          {"retry_timeout_ms", s.link.timeout_ms},
          {"corrupted_frames_rejected", s.link.bad_frames},
          {"hdr_geometries", s.hdr_samples},
          {"travel_ratio_vs_plan_order", s.travel_ratio}};
}

double AspecularDeg(const Geometry& g) {
  const Vector3 wi = DirectionFromDeg(g.in), wo = DirectionFromDeg(g.out), mirror = MirrorAboutZ(wi);
  const double angle = std::acos(std::clamp(wo.dot(mirror), -1.0, 1.0)) * 180 / kPi;
  return wo.dot(wi) < mirror.dot(wi) ? -angle : angle;
}

ScanDashboard::ScanDashboard(const std::string& listen) : log_(std::make_shared<dashboard::EventLog>()) {
  const StatusOr<dashboard::ListenAddress> address = dashboard::ParseListenAddress(listen);
  if (!address.ok()) throw BadInput(address.status().message());
  dashboard::ServerOptions o;
  o.listen = *address;
  o.page_html = embedded::dashboard_page_html;
  o.page_js = embedded::dashboard_page_js;
  o.chart_js_path = dashboard::DebianChartJsPath();
  StatusOr<std::unique_ptr<dashboard::Server>> server = dashboard::Server::Start(std::move(o), log_);
  if (!server.ok()) throw BadInput(server.status().message());
  server_ = std::move(server).value();
  status_["phase"] = "connecting";
  status_["chart_js"] = server_->has_chart_js();
  PublishStatus();
}

ScanDashboard::~ScanDashboard() {
  StopSphere(false);
  if (server_) server_->Stop();
}

void ScanDashboard::Begin(const scan::ScanPlan& plan, const std::vector<double>& nm,
                          const std::string& nominal, const std::vector<std::string>& fit_parameters,
                          const nlohmann::json& instrument) {
  log_->Append("scan", nlohmann::json{{"plan", plan.name},
                                      {"planned", plan.geometries.size()},
                                      {"wavelengths_nm", nm},
                                      {"nominal", nominal},
                                      {"fit_parameters", fit_parameters},
                                      {"instrument", instrument}}
                           .dump());
}

void ScanDashboard::Phase(const std::string& phase) {
  status_["phase"] = phase;
  PublishStatus();
}

void ScanDashboard::PublishStatus() { log_->Replace("status", status_.dump()); }

void ScanDashboard::Progress(const scan::ScanSummary& s, const StatusOr<proto::StatusResponse>& rig) {
  if (measuring_since_s_ < 0) measuring_since_s_ = s.elapsed_s;
  const size_t done = s.already_done + s.measured + s.failed.size();
  const size_t left = s.planned > done ? s.planned - done : 0;
  const size_t this_run = s.measured + s.failed.size();
  // Time left: the pace of this run's geometries so far (since the references) times those left.
  nlohmann::json eta = nullptr;
  if (this_run > 0)
    eta = (s.elapsed_s - measuring_since_s_) / static_cast<double>(this_run) * static_cast<double>(left);
  status_["phase"] = left > 0 ? "measuring" : "measured";
  status_["summary"] = ScanSummaryJson(s);
  status_["progress"] = {{"done", done}, {"elapsed_s", s.elapsed_s}, {"time_left_s", eta}};
  status_["rig"] = rig.ok() ? RigJson(*rig) : nlohmann::json{{"error", rig.status().message()}};
  PublishStatus();
}

void ScanDashboard::Sample(const scan::SampleRecord& rec, size_t done, size_t total, const SampleColour& c) {
  nlohmann::json j = {{"n", done},
                      {"total", total},
                      {"plan_index", rec.plan_index},
                      {"geometry", GeometryJson(rec.geometry)},
                      {"aspecular_deg", AspecularDeg(rec.geometry)},
                      {"attempts", rec.attempts},
                      {"f", rec.f},
                      {"u", rec.u},
                      {"lab", LabJson(c.measured)}};
  if (c.model) j["nominal"] = {{"f", c.f_model}, {"lab", LabJson(*c.model)}, {"dE00", c.delta_e00}};
  {
    std::lock_guard<std::mutex> lock(samples_mutex_);
    samples_.push_back({done, rec.f, rec.u});
  }
  log_->Append("sample", j.dump());
}

void ScanDashboard::EnableSphere(const std::string& nominal_paint_json) {
  auto view = SplitSphereView::Create(nominal_paint_json);
  if (!view.ok()) {
    std::cerr << "dashboard: no split sphere: " << view.status().message() << "\n";
    return;
  }
  sphere_ = std::move(view).value();
  sphere_thread_ = std::thread([this] {
    // Below the scan's priority, as the on-line fit's worker (Linux: nice is per thread).
    setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
    SphereLoop();
  });
}

void ScanDashboard::StopSphere(bool render_waiting) {
  {
    std::lock_guard<std::mutex> lock(sphere_mutex_);
    sphere_stop_ = true;
    sphere_render_waiting_ = render_waiting;
  }
  sphere_wake_.notify_one();
  if (sphere_thread_.joinable()) sphere_thread_.join();
}

namespace {

// RFC 4648 base64, for an image inside a JSON event.
std::string Base64(const std::string& bytes) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k) v = (v << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? kDigits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

}  // namespace

void ScanDashboard::Refit(size_t done, const FitReport* r, const std::string& status,
                          const std::string& fitted_paint_json) {
  nlohmann::json j = {{"n", done}, {"status", status}};
  if (status.rfind("sample not used", 0) == 0) {  // the fit holds every sample but that one
    std::lock_guard<std::mutex> lock(samples_mutex_);
    std::erase_if(samples_, [done](const Measured& m) { return m.n == done; });
  }
  if (!r) {
    log_->Append("refit", j.dump());
    return;
  }
  nlohmann::json params = nlohmann::json::array();
  for (const FittedParameter& p : r->parameters)
    params.push_back({{"path", p.path},
                      {"value", p.value},
                      {"u", p.uncertainty},
                      {"u_scaled", p.scaled_uncertainty},
                      {"at_bound", p.at_bound}});
  j["parameters"] = params;
  j["mean_dE00"] = r->mean_delta_e00;
  j["max_dE00"] = r->max_delta_e00;
  j["reduced_chi2"] = r->reduced_chi2;
  j["iterations"] = r->iterations;
  j["seconds"] = r->seconds;
  log_->Append("refit", j.dump());
  // The fit's model at each sample so far: the report gives (f_model - f) / u per wavelength.
  nlohmann::json at = nlohmann::json::array();
  {
    std::lock_guard<std::mutex> lock(samples_mutex_);
    for (size_t s = 0; s < r->geometries.size() && s < samples_.size(); ++s) {
      const GeometryResidual& g = r->geometries[s];
      const std::vector<double>& f = samples_[s].f;
      const std::vector<double>& u = samples_[s].u;
      std::vector<double> fm(f.size());
      for (size_t l = 0; l < f.size() && l < g.normalized.size(); ++l) fm[l] = f[l] + g.normalized[l] * u[l];
      at.push_back({{"f", fm}, {"lab", LabJson(g.model)}, {"dE00", g.delta_e00}});
    }
  }
  log_->Replace("fit_model", nlohmann::json{{"n", done}, {"samples", at}}.dump());
  if (sphere_ && !fitted_paint_json.empty()) {
    {
      std::lock_guard<std::mutex> lock(sphere_mutex_);
      sphere_waiting_ = SphereRequest{done, fitted_paint_json};  // replaces one not yet begun
    }
    sphere_wake_.notify_one();
  }
}

void ScanDashboard::SphereLoop() {
  for (;;) {
    SphereRequest request;
    {
      std::unique_lock<std::mutex> lock(sphere_mutex_);
      sphere_wake_.wait(lock, [this] { return sphere_stop_ || sphere_waiting_.has_value(); });
      if (!sphere_waiting_ || (sphere_stop_ && !sphere_render_waiting_)) return;
      request = std::move(*sphere_waiting_);
      sphere_waiting_.reset();
    }
    nlohmann::json j = {{"n", request.n}};
    try {
      StatusOr<std::string> png = sphere_->Png(request.fitted_paint_json);
      if (png.ok())
        j["png"] = Base64(*png);
      else
        j["error"] = png.status().message();
    } catch (const std::exception& e) {  // out of memory, say: this image fails, the next may not
      j["error"] = e.what();
    }
    log_->Replace("sphere", j.dump());
  }
}

void ScanDashboard::End(bool ok, const std::string& message, const nlohmann::json& summary) {
  StopSphere(true);
  status_["phase"] = ok ? "finished" : "stopped";
  PublishStatus();
  log_->Replace("end", nlohmann::json{{"ok", ok}, {"message", message}, {"summary", summary}}.dump());
}

void ScanDashboard::Linger(double seconds) {
  if (seconds > 0) {
    std::cerr << "dashboard: the scan has ended; its final state stays at " << Url() << " for " << seconds
              << " s (Ctrl-C ends it sooner)" << std::endl;
    g_linger_interrupted = 0;
    const auto old_int = std::signal(SIGINT, OnLingerSignal);
    const auto old_term = std::signal(SIGTERM, OnLingerSignal);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!g_linger_interrupted && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
  }
  server_->Stop();
}

}  // namespace nacre::cli
