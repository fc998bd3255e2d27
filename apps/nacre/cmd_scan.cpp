// `nacre scan`: a measurement run on the rig (docs/commands/scan.md). Homes, takes the dark and white
// references, measures every planned geometry with automatic integration time and HDR, and writes the
// calibrated BRDF samples as they arrive: durably to an SQLite store beside the CSV (so a killed scan
// resumes with --resume, losing and repeating nothing), to SAMPLES.csv, and a JSON sidecar with the
// instrument's metadata. With --compare NOMINAL.json each sample is compared on arrival with the fast
// model of that composition (as the instrument sees it, through its aperture): a live table of measured
// vs model CIELAB and ΔE00. With --fit-start START.json --fit-free PATHS the composition is refitted after
// each sample, warm-started from the previous solution, on a worker thread: the sample is stored durably
// first, the measurement goes on while the refit runs, one line per sample shows the parameters
// converging (and SAMPLES-fit.csv logs them), and the fitted composition is written after each refit.
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <nlohmann/json.hpp>

#include "apps/nacre/cli.h"
#include "apps/nacre/fit_options.h"
#include "apps/nacre/transport_options.h"
#include "drivers/rig.h"
#include "drivers/scan/scanner.h"
#include "firmware-host/protocol/units.h"
#include "model/core/aperture.h"
#include "model/core/csv.h"
#include "model/fast/fast_model.h"
#include "model/fit/fitter.h"
#include "model/fit/samples.h"
#include "model/paint/paint.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::cli {
namespace {

struct ScanArgs {
  TransportArgs transport;
  std::string geometry_csv;
  bool astm = false;
  std::string plan_file;
  std::string out;
  std::string store;
  bool resume = false;
  bool no_order = false;
  double integration_ms = 50;
  int averages = 4;
  double tile_reflectance = 0.98;
  std::string compare_paint;
  std::string compare_out;
  std::string reference = "auto";
  double source_half_angle_deg = 0.5;
  double detector_half_angle_deg = 1.0;
  std::string illuminant = "D65";
  std::string observer = "10";
  bool quiet = false;
  uint32_t watchdog_ms = 0;
  // On-line refit.
  std::string fit_start;
  std::string fit_out, fit_log, fit_report;
  FitSolverArgs fit;
  FitModelArgs fit_model;
  double fit_grid_nm = 0;  // 0: the scan's wavelengths
  int fit_min_samples = 0;  // 0: as many as free parameters
  ScanArgs() {
    fit.max_iterations = 10;
    fit_model.threads = 1;
    fit_model.quadrature = 6;
    fit_model.aperture_rings = 0;
  }
};

std::string IsoTime() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

scan::ScanPlan PlanFrom(const ScanArgs& a) {
  const int given = !a.geometry_csv.empty() + a.astm + !a.plan_file.empty();
  if (given != 1) throw BadInput("scan: give exactly one of --geometry G.csv, --astm-e2194 or --plan PLAN.json");
  if (a.astm) return scan::AstmE2194Plan();
  if (!a.plan_file.empty()) return ValueOrFail(scan::LoadPlanFile(a.plan_file));
  const CsvTable t = ValueOrFail(ReadCsvFile(a.geometry_csv, {"theta_i", "phi_i", "theta_o", "phi_o"}));
  scan::ScanPlan p{"geometry-file", {}};
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const Geometry g{{row[t.Column("theta_i")], row[t.Column("phi_i")]}, {row[t.Column("theta_o")], row[t.Column("phi_o")]}};
    if (g.in.theta_deg < 0 || g.in.theta_deg >= 90 || g.out.theta_deg < 0 || g.out.theta_deg >= 90)
      throw BadInput(a.geometry_csv + ": row " + std::to_string(r + 1) + ": zenith angles must lie in [0, 90) degrees");
    p.geometries.push_back(g);
  }
  if (p.geometries.empty()) throw BadInput(a.geometry_csv + ": no geometries");
  return p;
}

// How the white tile gets into the beam: the rig's sample changer when it has one, else the operator.
std::function<Status(bool)> ReferenceMount(drivers::Rig& rig, const std::string& mode) {
  const bool changer = (rig.info().capabilities & proto::kCapSampleChanger) != 0;
  if (mode == "changer" || (mode == "auto" && changer)) {
    if (!changer) throw BadInput("scan: --reference changer, but the rig reports no sample changer");
    return [&rig](bool white) {
      return rig.SelectSlot(white ? proto::SampleSlot::kWhiteTile : proto::SampleSlot::kSample);
    };
  }
  if (mode != "prompt" && mode != "auto") throw BadInput("scan: --reference '" + mode + "': expected auto, changer or prompt");
  if (!::isatty(STDIN_FILENO))
    throw BadInput("scan: the rig has no sample changer and standard input is not a terminal to ask the operator; "
                   "run it interactively or use --reference changer on a rig that has one");
  return [](bool white) {
    std::cerr << (white ? "Put the white reference tile on the sample holder, then press Enter: "
                        : "Put the sample back on the holder, then press Enter: ")
              << std::flush;
    std::string line;
    if (!std::getline(std::cin, line)) return Status::Error("no answer from the operator");
    return Status::Ok();
  };
}

std::string FormatValue(double v) {
  if (!std::isfinite(v)) return "?";
  std::ostringstream s;
  s << std::setprecision(5) << v;
  return s.str();
}

// The on-line refit. The scan's callback (on the scan's thread) only queues each sample, which the store
// has already made durable; a worker thread owns the Fitter and, for each queued sample in order, adds it
// and refits warm-started from the previous solution, prints one line and logs it. A failing refit is
// reported and the next sample refits from the last good solution. Finish() waits for the queue to
// drain; Stop() (a scan that stopped) abandons what is queued after the refit in progress.
class OnlineFit {
 public:
  struct Paths {
    std::string out, log, report;
  };
  OnlineFit(std::unique_ptr<Fitter> fitter, Paths paths, size_t min_samples, std::mutex* print_mutex)
      : fitter_(std::move(fitter)), paths_(std::move(paths)), min_samples_(min_samples), print_(print_mutex) {
    log_.open(paths_.log, std::ios::trunc);
    if (!log_) throw BadInput(paths_.log + ": cannot open for writing");
    log_ << "n";
    for (const FreeParameter& p : fitter_->parameters())
      log_ << "," << p.path << ",u(" << p.path << "),u_scaled(" << p.path << ")";
    log_ << ",mean_dE00,max_dE00,reduced_chi2,iterations,model_evaluations,seconds,status\n";
    std::ostringstream head;
    head << "on-line fit of " << fitter_->parameters().size()
         << " parameter(s), refitted after each sample (value ± standard uncertainty x max(1, Birge ratio)):";
    for (size_t j = 0; j < fitter_->parameters().size(); ++j)
      head << (j ? ", " : " ") << "p" << j + 1 << " = " << fitter_->parameters()[j].path;
    if (min_samples_ > 1) head << "; the first refit after " << min_samples_ << " samples";
    Print(head.str());
    worker_ = std::thread([this] {
      // Below the scan's priority (Linux: nice is per thread, and the fast model's own threads inherit
      // it), so that the fit takes only the CPU the rig's I/O leaves.
      setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
      Loop();
    });
  }
  ~OnlineFit() { Stop(); }
  OnlineFit(const OnlineFit&) = delete;
  OnlineFit& operator=(const OnlineFit&) = delete;

  // Queues samples (more than one: the samples a resumed scan already had) for one refit.
  void Push(std::vector<BrdfSample> samples, size_t done, size_t total) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queue_.push_back({std::move(samples), done, total});
    }
    wake_.notify_one();
  }
  // Waits until every queued refit has run, then stops the worker. Returns the number of refits that failed.
  int Finish() {
    size_t queued = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queued = queue_.size() + (busy_ ? 1 : 0);
      finishing_ = true;
    }
    if (queued > 0) Print("on-line fit: " + std::to_string(queued) + " refit(s) still to run after the scan");
    wake_.notify_one();
    if (worker_.joinable()) worker_.join();
    return failures_;
  }
  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    if (worker_.joinable()) worker_.join();
  }
  int refits() const { return refits_; }

 private:
  struct Item {
    std::vector<BrdfSample> samples;
    size_t done = 0, total = 0;
  };

  void Print(const std::string& line) {
    std::lock_guard<std::mutex> lock(*print_);
    std::cout << line << std::endl;
  }

  void Loop() {
    for (;;) {
      Item item;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this] { return stop_ || finishing_ || !queue_.empty(); });
        if (stop_ || queue_.empty()) return;
        item = std::move(queue_.front());
        queue_.pop_front();
        busy_ = true;
      }
      try {
        RefitOne(item);
      } catch (const std::exception& e) {
        failures_++;
        Print("fit " + std::to_string(item.done) + ": refit failed: " + e.what());
      }
      std::lock_guard<std::mutex> lock(mutex_);
      busy_ = false;
    }
  }

  void RefitOne(const Item& item) {
    const std::string n = std::to_string(item.done) + "/" + std::to_string(item.total);
    for (const BrdfSample& b : item.samples) {
      const Status added = fitter_->AddSample(b);
      if (!added.ok()) {
        failures_++;
        Print("fit " + n + ": sample not used by the fit: " + added.message());
        Log(item.done, nullptr, "sample not used: " + added.message());
        return;
      }
    }
    if (fitter_->num_samples() < min_samples_) {
      Print("fit " + n + " | waiting for " + std::to_string(min_samples_) + " samples before the first refit");
      Log(item.done, nullptr, "waiting");
      return;
    }
    StatusOr<FitReport> r = fitter_->Refit();
    if (!r.ok()) {
      failures_++;
      Print("fit " + n + ": refit failed (" + r.status().message() + "); the next sample refits from the last solution");
      Log(item.done, nullptr, "failed: " + r.status().message());
      return;
    }
    refits_++;
    std::ostringstream line;
    line << "fit " << std::setw(9) << n << " |";
    for (size_t j = 0; j < r->parameters.size(); ++j) {
      const FittedParameter& p = r->parameters[j];
      line << " p" << j + 1 << " " << FormatValue(p.value) << " ± " << FormatValue(p.scaled_uncertainty)
           << (p.at_bound ? " (at bound)" : "") << " |";
    }
    line << " mean dE00 " << std::fixed << std::setprecision(3) << r->mean_delta_e00 << " | " << r->iterations
         << " it, " << r->model_evaluations << " ev, " << std::setprecision(1) << r->seconds << " s";
    Print(line.str());
    Log(item.done, &*r, r->converged ? "converged" : "not converged: " + r->termination);
    WriteAtomically(paths_.out, fitter_->FittedPaintJson());
    if (!paths_.report.empty()) WriteAtomically(paths_.report, FitReportJson(*r));
  }

  void Log(size_t done, const FitReport* r, std::string status) {
    for (char& c : status)
      if (c == ',' || c == '\n' || c == '"') c = ';';
    log_ << done;
    const size_t np = fitter_->parameters().size();
    for (size_t j = 0; j < np; ++j) {
      if (r) {
        log_ << "," << FormatDouble(r->parameters[j].value) << ","
             << (std::isfinite(r->parameters[j].uncertainty) ? FormatDouble(r->parameters[j].uncertainty) : "nan") << ","
             << (std::isfinite(r->parameters[j].scaled_uncertainty) ? FormatDouble(r->parameters[j].scaled_uncertainty)
                                                                     : "nan");
      } else {
        log_ << ",,,";
      }
    }
    if (r) {
      log_ << "," << FormatDouble(r->mean_delta_e00) << "," << FormatDouble(r->max_delta_e00) << ","
           << (std::isfinite(r->reduced_chi2) ? FormatDouble(r->reduced_chi2) : "nan") << "," << r->iterations << ","
           << r->model_evaluations << "," << FormatDouble(r->seconds);
    } else {
      log_ << ",,,,,,";
    }
    log_ << "," << status << std::endl;
  }

  void WriteAtomically(const std::string& path, const std::string& text) {
    const std::string tmp = path + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << text;
      out.close();
      if (!out) {
        Print("fit: cannot write " + tmp);
        return;
      }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) Print("fit: cannot rename " + tmp + " to " + path + ": " + ec.message());
  }

  std::unique_ptr<Fitter> fitter_;
  Paths paths_;
  size_t min_samples_ = 1;
  std::mutex* print_;
  std::ofstream log_;
  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Item> queue_;
  bool stop_ = false, finishing_ = false, busy_ = false;
  int failures_ = 0;  // touched by the worker only until it is joined
  int refits_ = 0;
};

BrdfSample ToBrdfSample(const scan::SampleRecord& rec) { return BrdfSample{rec.geometry, rec.f, rec.u}; }

void Run(const ScanArgs& a) {
  const scan::ScanPlan plan = PlanFrom(a);
  if (a.out.empty()) throw BadInput("scan: --out SAMPLES.csv is required");
  if (a.integration_ms <= 0) throw BadInput("scan: --integration-ms must be > 0");
  if (a.averages < 1 || a.averages > 1000) throw BadInput("scan: --averages must be in [1, 1000]");
  if (!(a.tile_reflectance > 0 && a.tile_reflectance <= 1)) throw BadInput("scan: --tile-reflectance must be in (0, 1]");
  const std::filesystem::path out(a.out);
  const std::string store_path = a.store.empty() ? (out.parent_path() / (out.stem().string() + ".db")).string() : a.store;
  const std::string sidecar = (out.parent_path() / (out.stem().string() + ".json")).string();
  const std::string compare_out =
      a.compare_out.empty() ? (out.parent_path() / (out.stem().string() + "-compare.csv")).string() : a.compare_out;

  // The nominal model, built before touching the rig so that a bad composition fails fast.
  const Illuminant illuminant = ValueOrFail(IlluminantFromString(a.illuminant));
  const Observer observer = ValueOrFail(ObserverFromString(a.observer));
  scan::ScanOptions options;
  const WavelengthGrid grid = WavelengthGrid::Uniform(options.first_nm, options.last_nm, options.band_nm);
  const Colorimetry colour = ValueOrFail(Colorimetry::Create(grid, illuminant, observer));
  std::shared_ptr<const SpectralBrdf> model;
  if (!a.compare_paint.empty()) {
    const Paint paint = ValueOrFail(LoadPaint(a.compare_paint));
    fast::FastModelOptions fo;
    fo.wavelengths = grid;
    std::shared_ptr<const SpectralBrdf> inner = ValueOrFail(fast::MakeFastModel(paint, fo));
    ApertureOptions ap;
    ap.source_half_angle_deg = a.source_half_angle_deg;
    ap.detector_half_angle_deg = a.detector_half_angle_deg;
    model = std::make_shared<ApertureAveragedBrdf>(inner, ap);
  }

  // The on-line fit's start, parameters and fitter, also before the rig.
  std::unique_ptr<Fitter> fitter;
  OnlineFit::Paths fit_paths;
  if (a.fit_start.empty() != a.fit.free.empty())
    throw BadInput("scan: the on-line fit needs both --fit-start START.json and --fit-free PATHS");
  if (!a.fit_start.empty()) {
    if (!(a.fit_grid_nm == 0 || (a.fit_grid_nm >= 1 && a.fit_grid_nm <= 100)))
      throw BadInput("scan: --fit-grid " + FormatDouble(a.fit_grid_nm) + ": expected 0 (the scan's) or a step in [1, 100] nm");
    const FitStart start = LoadFitStart(a.fit_start, a.fit);
    FitOptions fo = MakeFitOptions(a.fit);
    fo.illuminant = illuminant;
    fo.observer = observer;
    fo.aperture.rings = a.fit_model.aperture_rings;
    fo.aperture.source_half_angle_deg = a.source_half_angle_deg;
    fo.aperture.detector_half_angle_deg = a.detector_half_angle_deg;
    const WavelengthGrid model_grid =
        a.fit_grid_nm > 0 ? WavelengthGrid::Uniform(options.first_nm, options.last_nm, a.fit_grid_nm) : grid;
    ModelFactory factory = FastFitFactory(a.fit_model, model_grid, start.paint, plan.geometries, &fo);  // sets fo.refresh
    auto f = Fitter::Create(start.paint_json, start.parameters, std::move(factory), fo);
    if (!f.ok()) throw BadInput(a.fit_start + ": " + f.status().message());
    fitter = std::move(f).value();
    SampleSet empty;
    empty.wavelengths_nm = grid.nm();
    empty.metadata.source_half_angle_deg = a.source_half_angle_deg;
    empty.metadata.detector_half_angle_deg = a.detector_half_angle_deg;
    const Status set = fitter->SetSamples(std::move(empty));
    if (!set.ok()) throw InternalError("scan: on-line fit: " + set.message());
    const std::string stem = (out.parent_path() / out.stem()).string();
    fit_paths.out = a.fit_out.empty() ? stem + "-fitted.json" : a.fit_out;
    fit_paths.log = a.fit_log.empty() ? stem + "-fit.csv" : a.fit_log;
    fit_paths.report = a.fit_report;
  }

  // A store to resume is opened (and held for writing) before the rig is reached, so that a second scan
  // of the same store is refused at once, not after it has queued for the rig; a new one is created once
  // the rig answers, so that an unreachable rig leaves no empty store behind.
  std::unique_ptr<scan::SampleStore> store;
  if (a.resume) store = ValueOrFail(scan::SampleStore::OpenForResume(store_path, plan, grid.nm()));

  auto transport = OpenTransportOrFail(a.transport, "scan");
  drivers::RigOptions ro;
  ro.watchdog_ms = a.watchdog_ms;
  drivers::Rig rig(*transport, ro);
  const Status connected = rig.Connect();
  if (!connected.ok()) throw InternalError("scan: " + connected.message());
  if (a.watchdog_ms == 0) {
    // The rig's watchdog counts its own time. A simulated rig run N times faster than real time would
    // see this host's pauses N times longer and park; so its watchdog is scaled by the measured rate of
    // its clock (up to the protocol's 600 s). A real rig runs at 1 and keeps its default.
    const StatusOr<double> rate = rig.MeasureClockRate();
    if (!rate.ok()) throw InternalError("scan: " + rate.status().message());
    if (*rate > 1.5) {
      const double wd = std::clamp(rig.info().config.watchdog_timeout_ms * *rate, double{proto::kWatchdogMinMs},
                                   double{proto::kWatchdogMaxMs});
      const Status set = rig.SetWatchdog(static_cast<uint32_t>(wd));
      if (!set.ok()) throw InternalError("scan: " + set.message());
      if (!a.quiet) {
        std::cerr << "scan: the rig's clock runs " << std::setprecision(3) << *rate
                  << " times this host's: its watchdog is set to " << wd / 1000 << " s of its time ("
                  << wd / 1000 / *rate << " s here)" << std::endl;
      }
    }
  }

  if (!store) store = ValueOrFail(scan::SampleStore::Create(store_path, plan, grid.nm()));

  const drivers::RigInfo& info = rig.info();
  auto temperatures = [&rig]() {
    nlohmann::json t = nlohmann::json::object();
    StatusOr<proto::StatusResponse> st = rig.GetStatus();
    if (!st.ok()) return t;
    for (int i = 0; i < proto::kTemperatureCount; ++i)
      t[std::string(proto::ToString(static_cast<proto::TemperatureSensor>(i)))] =
          proto::CelsiusFromMilliCelsius(st->temperature_mc[static_cast<size_t>(i)]);
    return t;
  };
  nlohmann::json meta = {
      {"schema", "nacre.samples/1"},
      {"instrument",
       {{"model", info.model},
        {"serial", info.serial},
        {"firmware", std::to_string(info.fw_major) + "." + std::to_string(info.fw_minor) + "." + std::to_string(info.fw_patch)},
        {"hardware_revision", info.hw_revision},
        {"protocol_version", info.protocol_version},
        {"capabilities", info.capabilities},
        {"transport", transport->name()}}},
      {"aperture", {{"source_half_angle_deg", a.source_half_angle_deg}, {"detector_half_angle_deg", a.detector_half_angle_deg}}},
      {"white_tile_reflectance", a.tile_reflectance},
      {"plan", {{"name", plan.name}, {"geometries", plan.geometries.size()}}},
      {"store", store_path},
      {"started", IsoTime()},
      {"resumed", a.resume},
      {"temperatures_c_start", temperatures()},
      {"units", {{"f", "sr^-1"}, {"u", "standard uncertainty, sr^-1"}, {"angles", "degrees"}}}};

  options.settings.integration_ms = a.integration_ms;
  options.settings.averages = a.averages;
  options.tile_reflectance = {a.tile_reflectance};
  options.order_for_travel = !a.no_order;
  options.mount_reference = ReferenceMount(rig, a.reference);
  if (!a.quiet) options.log = [](const std::string& line) { std::cerr << "scan: " << line << std::endl; };

  std::mutex print_mutex;  // the scan's table and the on-line fit's lines share stdout
  std::unique_ptr<OnlineFit> online;
  if (fitter) {
    const size_t min_samples =
        a.fit_min_samples > 0 ? static_cast<size_t>(a.fit_min_samples) : fitter->parameters().size();
    online = std::make_unique<OnlineFit>(std::move(fitter), fit_paths, min_samples, &print_mutex);
    std::vector<BrdfSample> earlier;
    for (const scan::SampleRecord& r : store->Samples()) earlier.push_back(ToBrdfSample(r));
    if (!earlier.empty()) {
      const size_t n = earlier.size();
      online->Push(std::move(earlier), n, plan.geometries.size());
    }
  }

  std::ofstream compare;
  if (model) {
    compare.open(compare_out, a.resume ? std::ios::app : std::ios::trunc);
    if (!compare) throw BadInput(compare_out + ": cannot open for writing");
    if (!a.resume) compare << "theta_i,phi_i,theta_o,phi_o,L,a,b,L_model,a_model,b_model,dE00\n";
    std::cout << "   n  theta_i  phi_i theta_o  phi_o |  L* meas   a*     b*   |  L* model  a*     b*   |  dE00\n";
  } else {
    std::cout << "   n  theta_i  phi_i theta_o  phi_o |  L*       a*     b*\n";
  }
  auto lab_of = [&](const std::vector<double>& f) {
    std::vector<double> r(f.size());
    for (size_t i = 0; i < f.size(); ++i) r[i] = kPi * f[i];  // reflectance factor R = pi f
    return XyzToLab(colour.ToXyz(r), colour.white());
  };
  // SAMPLES.csv is exported again after a sample once the last export is long enough ago: at least 2 s,
  // and at least 20 times as long as that export took, so that exporting costs at most about 5 % of the
  // scan however many samples it holds. (Exported after every sample, a 10,000-sample scan rewrote and
  // synced up to 17 MB a sample and slowed as it grew.) The store is the durable record meanwhile.
  using ExportClock = std::chrono::steady_clock;
  ExportClock::time_point last_export{};
  double last_export_s = 0;
  options.on_sample = [&](const scan::SampleRecord& rec, size_t done, size_t total) {
    // The store has made the sample durable before this call; the refit only gets a copy, queued.
    if (online) online->Push({ToBrdfSample(rec)}, done, total);
    std::lock_guard<std::mutex> lock(print_mutex);
    const ExportClock::time_point now = ExportClock::now();
    if (last_export == ExportClock::time_point{} ||
        std::chrono::duration<double>(now - last_export).count() >= std::max(2.0, 20 * last_export_s)) {
      const Status exported = store->ExportCsv(a.out);
      if (!exported.ok()) std::cerr << "scan: " << exported.message() << " (the samples are safe in " << store_path << ")\n";
      last_export = ExportClock::now();
      last_export_s = std::chrono::duration<double>(last_export - now).count();
    }
    const Lab m = lab_of(rec.f);
    const Geometry& g = rec.geometry;
    std::cout << std::fixed << std::setprecision(1) << std::setw(4) << done << " " << std::setw(8) << g.in.theta_deg
              << std::setw(7) << g.in.phi_deg << std::setw(8) << g.out.theta_deg << std::setw(7) << g.out.phi_deg
              << " | " << std::setprecision(2) << std::setw(7) << m.L << std::setw(7) << m.a << std::setw(7) << m.b;
    if (model) {
      const std::vector<double> fm = model->EvalSpectrum(DirectionFromDeg(g.in), DirectionFromDeg(g.out));
      const Lab l = lab_of(fm);
      const double de = DeltaE2000(m, l);
      std::cout << "   | " << std::setw(7) << l.L << std::setw(7) << l.a << std::setw(7) << l.b << "   | "
                << std::setw(6) << de;
      compare << FormatDouble(g.in.theta_deg) << "," << FormatDouble(g.in.phi_deg) << "," << FormatDouble(g.out.theta_deg)
              << "," << FormatDouble(g.out.phi_deg) << "," << FormatDouble(m.L) << "," << FormatDouble(m.a) << ","
              << FormatDouble(m.b) << "," << FormatDouble(l.L) << "," << FormatDouble(l.a) << "," << FormatDouble(l.b)
              << "," << FormatDouble(de) << "\n";
      compare.flush();
    }
    std::cout << "   (" << done << "/" << total << ")" << std::endl;
  };

  scan::Scanner scanner(rig, *store, options);
  StatusOr<scan::ScanSummary> summary = scanner.Run();
  const Status exported = store->ExportCsv(a.out);
  int fit_failures = 0, refits = 0;
  if (online) {
    if (summary.ok()) {
      fit_failures = online->Finish();
    } else {
      online->Stop();
    }
    refits = online->refits();
    online.reset();
    meta["online_fit"] = {{"start", a.fit_start},      {"free", SplitList(a.fit.free)}, {"refits", refits},
                          {"failed", fit_failures},    {"fitted", fit_paths.out},       {"log", fit_paths.log}};
  }
  meta["finished"] = IsoTime();
  meta["temperatures_c_end"] = temperatures();
  if (summary.ok()) {
    nlohmann::json failed = nlohmann::json::array();
    for (const auto& f : summary->failed) failed.push_back({{"index", f.plan_index}, {"reason", f.reason}});
    meta["summary"] = {{"planned", summary->planned},
                       {"measured", summary->measured},
                       {"already_recorded", summary->already_done},
                       {"failed", failed},
                       {"retried_geometries", summary->retried_geometries},
                       {"faults_cleared", summary->faults_cleared},
                       {"rehomes", summary->rehomes},
                       {"reconnects", summary->link.reconnects},
                       {"request_retries", summary->link.retries},
                       {"round_trip_ms", summary->link.srtt_ms},
                       {"retry_timeout_ms", summary->link.timeout_ms},
                       {"corrupted_frames_rejected", summary->link.bad_frames},
                       {"hdr_geometries", summary->hdr_samples},
                       {"travel_ratio_vs_plan_order", summary->travel_ratio}};
  } else {
    meta["aborted"] = summary.status().message();
  }
  std::ofstream side(sidecar, std::ios::trunc);
  side << meta.dump(2) << "\n";
  side.close();
  if (!summary.ok())
    throw InternalError("scan stopped: " + summary.status().message() + "; the samples so far are in " + store_path +
                        "; continue with --resume");
  if (!exported.ok()) throw InternalError(exported.message());
  std::cerr << summary->Report() << std::endl;
  std::cerr << "samples: " << a.out << ", store: " << store_path << ", metadata: " << sidecar
            << (model ? ", comparison: " + compare_out : "")
            << (!a.fit_start.empty() ? ", fitted composition: " + fit_paths.out + ", fit log: " + fit_paths.log : "")
            << std::endl;
  if (!a.fit_start.empty()) {
    std::cerr << "on-line fit: " << refits << " refits, " << fit_failures << " failed" << std::endl;
    if (refits == 0) throw InternalError("scan: the on-line fit never succeeded (see " + fit_paths.log + ")");
  }
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<ScanArgs>();
  CLI::App* sub = app.add_subcommand("scan", "Measure a sample's BRDF at planned geometries, durably and resumably");
  AddTransportOptions(sub, &args->transport);
  sub->add_option("--geometry", args->geometry_csv, "CSV of geometries: theta_i,phi_i,theta_o,phi_o (degrees)");
  sub->add_flag("--astm-e2194", args->astm, "The ASTM E2194 multi-angle geometries");
  sub->add_option("--plan", args->plan_file, "A plan file (nacre.plan/1: astm-e2194, in-plane, hemisphere, list)");
  sub->add_option("--out", args->out, "SAMPLES.csv: theta_i,phi_i,theta_o,phi_o,f_380..f_780,u_380..u_780 (sr^-1)");
  sub->add_option("--store", args->store, "The durable sample store (default: SAMPLES.db beside --out)");
  sub->add_flag("--resume", args->resume, "Continue an interrupted scan from its store");
  sub->add_flag("--no-order", args->no_order, "Measure in the plan's order instead of the shortest-travel order");
  sub->add_option("--integration-ms", args->integration_ms, "First exposure's integration time")->capture_default_str();
  sub->add_option("--averages", args->averages, "Spectra averaged per exposure")->capture_default_str();
  sub->add_option("--tile-reflectance", args->tile_reflectance, "The white tile's reflectance factor")->capture_default_str();
  sub->add_option("--reference", args->reference, "How the white tile is put in the beam: auto, changer or prompt")
      ->capture_default_str();
  sub->add_option("--compare", args->compare_paint, "Compare each sample live with the fast model of this paint");
  sub->add_option("--compare-out", args->compare_out, "Comparison CSV (default: SAMPLES-compare.csv)");
  sub->add_option("--source-half-angle-deg", args->source_half_angle_deg, "Source divergence, for the comparison")
      ->capture_default_str();
  sub->add_option("--detector-half-angle-deg", args->detector_half_angle_deg, "Detector aperture, for the comparison")
      ->capture_default_str();
  sub->add_option("--illuminant", args->illuminant, "D65, D50 or A")->capture_default_str();
  sub->add_option("--observer", args->observer, "2 or 10 (degrees)")->capture_default_str();
  sub->add_flag("--quiet", args->quiet, "No progress messages on stderr");
  sub->add_option("--watchdog-ms", args->watchdog_ms,
                  "Host watchdog to set on the rig (0: the rig's default, scaled by its measured clock rate when it "
                  "runs faster than real time, as a simulated rig does)");
  sub->add_option("--fit-start", args->fit_start,
                  "On-line fit: the start composition; with --fit-free, refit after each sample (docs/fit.md)");
  AddFitSolverOptions(sub, &args->fit, "fit-", /*required_free=*/false);
  AddFitModelOptions(sub, &args->fit_model, "fit-");
  sub->add_option("--fit-grid", args->fit_grid_nm,
                  "On-line fit: wavelength step of the model in nm (0: the scan's; the prediction is resampled)")
      ->capture_default_str();
  sub->add_option("--fit-min-samples", args->fit_min_samples,
                  "On-line fit: samples before the first refit (0: as many as free parameters)")
      ->check(NumberIn(0, kInf))
      ->capture_default_str();
  sub->add_option("--fit-out", args->fit_out, "On-line fit: the fitted composition (default: SAMPLES-fitted.json), "
                                              "rewritten after each refit");
  sub->add_option("--fit-log", args->fit_log, "On-line fit: one CSV row per refit (default: SAMPLES-fit.csv)");
  sub->add_option("--fit-report", args->fit_report, "On-line fit: the last refit's report (JSON, as nacre fit --report)");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
