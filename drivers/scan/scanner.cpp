#include "drivers/scan/scanner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <future>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/spectra/bands.h"
#include "model/spectra/spectrum.h"

namespace nacre::scan {
namespace {

double AspecularDeg(const Geometry& g) {
  const Vector3 mirror = MirrorAboutZ(DirectionFromDeg(g.in));
  return Degrees(std::acos(std::clamp(mirror.dot(DirectionFromDeg(g.out)), -1.0, 1.0)));
}

double NowUnix() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

std::vector<double> OutputGrid(const ScanOptions& o) {
  return WavelengthGrid::Uniform(o.first_nm, o.last_nm, o.band_nm).nm();
}

Status Rebin(const std::vector<double>& nm, const std::vector<double>& f, const std::vector<double>& u,
             const std::vector<double>& centres, double band_nm, std::vector<double>* f_out,
             std::vector<double>* u_out) {
  f_out->assign(centres.size(), 0.0);
  u_out->assign(centres.size(), 0.0);
  for (size_t k = 0; k < centres.size(); ++k) {
    double sum = 0, var = 0;
    int n = 0;
    for (size_t p : PixelsInBand(nm, centres[k], band_nm)) {  // the bands the sidecar declares
      if (std::isfinite(u[p])) {
        sum += f[p];
        var += u[p] * u[p];
        ++n;
      }
    }
    if (n == 0) {
      std::ostringstream os;
      os << "no usable spectrometer pixel within " << band_nm / 2 << " nm of " << centres[k] << " nm";
      return Status::Error(os.str());
    }
    (*f_out)[k] = sum / n;
    (*u_out)[k] = std::sqrt(var) / n;
  }
  return Status::Ok();
}

std::string ScanSummary::Report() const {
  std::ostringstream os;
  os << "scan: " << planned << " planned, " << measured << " measured now, " << already_done
     << " already recorded, " << failed.size() << " failed\n";
  for (const auto& f : failed) os << "  failed: geometry " << f.plan_index << ": " << f.reason << "\n";
  os << "recovered: " << retried_geometries << " geometries retried, " << faults_cleared
     << " faults cleared, " << rehomes << " re-homings, " << link.reconnects << " reconnects, "
     << link.retries << " request retries, " << link.bad_frames << " corrupted frames rejected, "
     << link.lost_events << " lost events noticed\n";
  if (link.srtt_ms > 0) {
    os << "link: round trip " << link.srtt_ms << " ms (variation " << link.rttvar_ms
       << " ms), an answer awaited " << link.timeout_ms << " ms before a retry\n";
  }
  os << "HDR at " << hdr_samples << " geometries; travel " << travel_ratio << " x the plan's own order; "
     << elapsed_s << " s";
  return os.str();
}

Scanner::Scanner(drivers::Rig& rig, SampleStore& store, ScanOptions options)
    : rig_(rig), store_(store), options_(std::move(options)) {
  grid_ = OutputGrid(options_);
}

void Scanner::Log(const std::string& line) const {
  if (options_.log) options_.log(line);
}

Status Scanner::Prepare() {
  if (!options_.mount_reference) return Status::Error("scan: no way to put the white tile in the beam");
  // Faults latched before this scan are cleared first, each named in the log: a rig left without a host
  // for longer than its watchdog (5 s; 5 ms of a rig simulated 1000x faster) reports `watchdog` from then
  // on, and a previous scan killed mid-way leaves the same.
  NACRE_ASSIGN_OR_RETURN(proto::StatusResponse st, rig_.GetStatus());
  if (st.faults != 0) {
    bool fatal = false;
    NACRE_RETURN_IF_ERROR(Recover(Status::Error("faults reported before the scan began"), &fatal));
  }
  Log("homing");
  NACRE_RETURN_IF_ERROR(rig_.Home());
  Log("lamp on, waiting for it to settle");
  NACRE_RETURN_IF_ERROR(rig_.SetLamp(true, true));
  NACRE_RETURN_IF_ERROR(options_.mount_reference(true));
  const std::vector<double>& px = rig_.info().wavelengths_nm;
  std::vector<double> tile;
  if (options_.tile_reflectance.size() <= 1) {
    tile.assign(px.size(), options_.tile_reflectance.empty() ? 0.98 : options_.tile_reflectance[0]);
  } else if (options_.tile_reflectance.size() == grid_.size()) {
    tile = Resample(grid_, options_.tile_reflectance, px);
  } else {
    return Status::Error(
        "scan: the tile reflectance has " + std::to_string(options_.tile_reflectance.size()) +
        " values; expected 1 or one per output wavelength (" + std::to_string(grid_.size()) + ")");
  }
  Log("white reference");
  StatusOr<drivers::WhiteReference> w =
      rig_.TakeWhiteReference(options_.white_geometry, options_.settings, tile);
  const Status back = options_.mount_reference(false);
  if (!w.ok()) return w.status().WithContext("white reference");
  NACRE_RETURN_IF_ERROR(back);
  white_ = *w;
  nlohmann::json info = {{"integration_ms", white_.white.integration_ms},
                         {"averages", white_.white.averages},
                         {"theta_i", options_.white_geometry.in.theta_deg},
                         {"theta_o", options_.white_geometry.out.theta_deg},
                         {"spectrometer_temp_c", white_.white.spectrometer_temp_c}};
  NACRE_RETURN_IF_ERROR(store_.AddReference("white", white_.white.counts, info.dump()));
  NACRE_RETURN_IF_ERROR(store_.AddReference("white_dark", white_.dark.counts, info.dump()));
  return Status::Ok();
}

StatusOr<drivers::BrdfMeasurement> Scanner::Exposure(const Geometry& g, double integration_ms,
                                                     drivers::Spectrum* raw) {
  NACRE_ASSIGN_OR_RETURN(drivers::Spectrum s, rig_.Measure(integration_ms, options_.settings.averages));
  NACRE_ASSIGN_OR_RETURN(drivers::Spectrum d,
                         rig_.Measure(integration_ms, options_.settings.averages, /*dark=*/true));
  s.geometry = g;
  *raw = s;
  return rig_.Correct(s, d, white_);
}

StatusOr<SampleRecord> Scanner::MeasureGeometry(size_t index, const Geometry& g, bool* used_hdr) {
  *used_hdr = false;
  NACRE_RETURN_IF_ERROR(rig_.MoveTo(g));  // detours around the collision zone (rig.h)
  const auto& config = rig_.info().config;
  const double saturation = config.saturation_counts;
  const double t_min = config.min_integration_us * 1e-3;
  const double t_max = std::min(options_.max_integration_ms, config.max_integration_us * 1e-3);
  auto peak_fraction = [&](const drivers::Spectrum& s) {
    return *std::max_element(s.counts.begin(), s.counts.end()) / saturation;
  };

  // Automatic integration time: shorten while anything saturates, then lengthen toward the target.
  double t = std::clamp(options_.settings.integration_ms, t_min, t_max);
  drivers::Spectrum raw;
  StatusOr<drivers::BrdfMeasurement> m = Exposure(g, t, &raw);
  for (int step = 0; m.ok() && raw.saturated_pixels > 0; ++step) {
    if (t <= t_min || step > 12)
      return Status::Error("saturated at the shortest integration time (" + std::to_string(t_min) + " ms)");
    t = std::max(t_min, t / 4);
    m = Exposure(g, t, &raw);
  }
  for (int step = 0; m.ok() && step < 3; ++step) {
    const double p = peak_fraction(raw);
    if (p >= 0.5 * options_.target_peak_fraction || t >= t_max) break;
    const double t_new = std::min(t_max, t * options_.target_peak_fraction / std::max(p, 1e-4));
    if (t_new <= t * 1.05) break;
    drivers::Spectrum raw_new;
    NACRE_ASSIGN_OR_RETURN(auto m_new, Exposure(g, t_new, &raw_new));
    if (raw_new.saturated_pixels > 0) break;  // the shorter exposure stands
    t = t_new;
    m = std::move(m_new);
    raw = raw_new;
  }
  if (!m.ok()) return m.status();

  // HDR: longer exposures for the weak pixels; each pixel takes the inverse-variance mean of the
  // exposures in which it is not saturated (counts below 95% of full scale).
  std::vector<drivers::BrdfMeasurement> exposures{*m};
  std::vector<drivers::Spectrum> raws{raw};
  double weakest = std::numeric_limits<double>::infinity(), strongest = 0;
  for (double f : m->f) {
    weakest = std::min(weakest, std::abs(f));
    strongest = std::max(strongest, std::abs(f));
  }
  const bool wide = strongest > 0 && weakest < options_.hdr_dynamic_range * strongest;
  if (wide || AspecularDeg(g) < options_.hdr_aspecular_deg) {
    double th = t;
    for (int e = 1; e < options_.hdr_max_exposures && th * options_.hdr_factor <= t_max; ++e) {
      th *= options_.hdr_factor;
      drivers::Spectrum r;
      NACRE_ASSIGN_OR_RETURN(auto mh, Exposure(g, th, &r));
      exposures.push_back(mh);
      raws.push_back(r);
    }
    *used_hdr = exposures.size() > 1;
  }
  const size_t np = m->f.size();
  std::vector<double> f(np), u(np);
  for (size_t p = 0; p < np; ++p) {
    double wsum = 0, fsum = 0;
    for (size_t e = 0; e < exposures.size(); ++e) {
      const bool saturated = raws[e].counts[p] >= 0.95 * saturation;
      const double up = exposures[e].u[p];
      if (saturated || !(up > 0) || !std::isfinite(up)) continue;
      wsum += 1 / (up * up);
      fsum += exposures[e].f[p] / (up * up);
    }
    if (wsum > 0) {
      f[p] = fsum / wsum;
      u[p] = 1 / std::sqrt(wsum);
    } else {  // unreachable after the saturation loop above, kept as a guard
      f[p] = exposures[0].f[p];
      u[p] = std::numeric_limits<double>::infinity();
    }
  }

  SampleRecord rec;
  rec.plan_index = index;
  rec.geometry = g;
  NACRE_RETURN_IF_ERROR(Rebin(m->wavelengths_nm, f, u, grid_, options_.band_nm, &rec.f, &rec.u));
  rec.t_unix = NowUnix();
  nlohmann::json exp = nlohmann::json::array();
  for (const auto& r : raws)
    exp.push_back({{"integration_ms", r.integration_ms},
                   {"averages", r.averages},
                   {"peak_fraction", peak_fraction(r)},
                   {"saturated_pixels", r.saturated_pixels}});
  rec.info_json = nlohmann::json{{"exposures", exp}, {"spectrometer_temp_c", raw.spectrometer_temp_c}}.dump();
  return rec;
}

Status Scanner::Recover(const Status& failure, bool* fatal) {
  *fatal = false;
  Log("recovering from: " + failure.message());
  StatusOr<proto::StatusResponse> st = rig_.GetStatus();
  if (!st.ok()) return st.status().WithContext("after '" + failure.message() + "', reading the status");
  if (st->faults == 0) {
    // The host gave up on an operation the rig may still be doing (a request that went unanswered through
    // all its attempts while a measurement ran): stop it, or the next attempt is refused as busy, and so is
    // every geometry after it until the measurement ends on its own.
    if (st->measurement_state != proto::MeasurementState::kIdle ||
        st->motion_state != proto::MotionState::kIdle) {
      Log("stopping what the rig was still doing");
      NACRE_RETURN_IF_ERROR(rig_.Abort());
    }
    return Status::Ok();
  }
  const uint32_t faults = st->faults;
  Log("clearing the rig's faults: " + drivers::DescribeFaults(faults));
  constexpr uint32_t kFatal =
      proto::fault::kLampFailure | proto::fault::kOverTemperature | proto::fault::kSpectrometer;
  // Hold where the arms are (re-syncing the setpoints to the encoders after a stall), then clear. A
  // driver's stall flag drops on the controller's next tick, so the clear is retried for a short while.
  NACRE_RETURN_IF_ERROR(rig_.Abort());
  uint32_t remaining = faults;
  for (int i = 0; i < 20; ++i) {
    NACRE_ASSIGN_OR_RETURN(uint32_t r, rig_.ClearFaults());
    remaining = r;
    if ((remaining & ~kFatal) == 0) break;
    StatusOr<proto::StatusResponse> wait = rig_.GetStatus();  // lets the device run its control loop
    if (!wait.ok()) return wait.status();
  }
  summary_.faults_cleared++;
  if (remaining & kFatal) {
    *fatal = true;
    return Status::Error("cannot continue: " + drivers::DescribeFaults(remaining) +
                         " is still active; fix it and resume the scan with --resume");
  }
  if (remaining != 0)
    return Status::Error("faults still active after clearing: " + drivers::DescribeFaults(remaining));
  if (faults & (0xFFu | proto::fault::kHomingFailed | proto::fault::kFollowingError)) {
    Log("re-homing after " + drivers::DescribeFaults(faults));
    summary_.rehomes++;
    NACRE_RETURN_IF_ERROR(rig_.Home());
  }
  return Status::Ok();
}

StatusOr<ScanSummary> Scanner::Run() {
  const auto start = std::chrono::steady_clock::now();
  const ScanPlan& plan = store_.plan();
  summary_ = ScanSummary{};
  summary_.planned = plan.geometries.size();
  const std::set<size_t> done = store_.CompletedIndices();
  summary_.already_done = done.size();

  // The remaining geometries, in travel-time order. Ordered before the references are taken, so that
  // they are fresh when the first sample is measured (a 10,000-geometry plan takes half a minute to
  // order: at a rig simulated 1000x faster, nine hours of lamp drift), and on a worker thread while
  // this one keeps the link alive, or the rig's watchdog parks it meanwhile.
  ScanPlan todo{plan.name, {}};
  std::vector<size_t> todo_index;
  for (size_t i = 0; i < plan.geometries.size(); ++i) {
    if (done.count(i)) continue;
    todo.geometries.push_back(plan.geometries[i]);
    todo_index.push_back(i);
  }
  std::vector<size_t> order(todo.geometries.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (options_.order_for_travel && !todo.geometries.empty()) {
    RigKinematics k;
    const auto& cfg = rig_.info().config;
    AxisKinematics* axes[4] = {&k.source_zenith, &k.source_azimuth, &k.detector_zenith, &k.detector_azimuth};
    for (int a = 0; a < 4; ++a) {
      if (cfg.axes[static_cast<size_t>(a)].max_speed_mdeg_s > 0) {
        axes[a]->max_speed_deg_s = cfg.axes[static_cast<size_t>(a)].max_speed_mdeg_s * 1e-3;
        axes[a]->max_accel_deg_s2 = cfg.axes[static_cast<size_t>(a)].accel_mdeg_s2 * 1e-3;
      }
    }
    if (cfg.min_separation_mdeg > 0) k.min_separation_deg = cfg.min_separation_mdeg * 1e-3;
    std::future<PlanOrder> ordering =
        std::async(std::launch::async, [&] { return OrderForTravel(todo, k, options_.white_geometry); });
    while (ordering.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
      const StatusOr<proto::StatusResponse> alive = rig_.GetStatus();
      if (!alive.ok()) {
        ordering.wait();
        return alive.status().WithContext("while ordering the plan");
      }
    }
    const PlanOrder po = ordering.get();
    order = po.order;
    summary_.travel_ratio = po.Ratio();
  }
  NACRE_RETURN_IF_ERROR(Prepare());
  const auto progress = [&] {
    if (!options_.on_progress) return;
    summary_.link = rig_.client().stats();
    summary_.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    options_.on_progress(summary_);
  };
  progress();

  for (size_t n = 0; n < order.size(); ++n) {
    const size_t index = todo_index[order[n]];
    const Geometry& g = plan.geometries[index];
    Status last;
    bool stored = false;
    for (int attempt = 1; attempt <= options_.attempts && !stored; ++attempt) {
      bool hdr = false;
      StatusOr<SampleRecord> rec = MeasureGeometry(index, g, &hdr);
      if (rec.ok()) {
        rec->attempts = attempt;
        NACRE_RETURN_IF_ERROR(store_.AddSample(*rec));  // a store that cannot write stops the scan
        stored = true;
        summary_.measured++;
        if (hdr) summary_.hdr_samples++;
        if (attempt > 1) summary_.retried_geometries++;
        if (options_.on_sample)
          options_.on_sample(*rec, summary_.already_done + summary_.measured, summary_.planned);
        break;
      }
      last = rec.status();
      bool fatal = false;
      const Status recovered = Recover(last, &fatal);
      if (!recovered.ok() && !fatal) {
        last = Status::Error(last.message() + "; recovery: " + recovered.message());
        continue;  // counts as a failed attempt
      }
      if (!recovered.ok()) {
        // The rig cannot go on (lamp dead, over-temperature): record and stop; the scan can be resumed.
        NACRE_RETURN_IF_ERROR(
            store_.AddFailure({index, last.message() + "; " + recovered.message(), NowUnix()}));
        summary_.failed.push_back({index, last.message() + "; " + recovered.message(), NowUnix()});
        summary_.link = rig_.client().stats();
        return Status::Error(recovered.message() + " (" +
                             std::to_string(summary_.already_done + summary_.measured) + " of " +
                             std::to_string(summary_.planned) + " geometries recorded)");
      }
    }
    if (!stored) {
      const FailureRecord f{
          index, last.message() + " (after " + std::to_string(options_.attempts) + " attempts)", NowUnix()};
      NACRE_RETURN_IF_ERROR(store_.AddFailure(f));
      summary_.failed.push_back(f);
      Log("geometry " + std::to_string(index) + " failed: " + f.reason);
    }
    progress();
  }
  summary_.link = rig_.client().stats();
  summary_.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary_;
}

}  // namespace nacre::scan
