// `nacre scan`: a measurement run on the rig (docs/commands/scan.md). Homes, takes the dark and white
// references, measures every planned geometry with automatic integration time and HDR, and writes the
// calibrated BRDF samples as they arrive: durably to an SQLite store beside the CSV (so a killed scan
// resumes with --resume, losing and repeating nothing), to SAMPLES.csv, and a JSON sidecar with the
// instrument's metadata. With --compare NOMINAL.json each sample is compared on arrival with the fast
// model of that composition (as the instrument sees it, through its aperture): a live table of measured
// vs model CIELAB and ΔE00. With --fit-start START.json --fit-free PATHS the composition is refitted after
// each sample, warm-started from the previous solution, on a worker thread: the sample is stored durably
// first, the measurement goes on while the refit runs, one line per sample shows the parameters
// converging (and SAMPLES-fit.csv logs them), and the fitted composition is written after each refit
// (that worker: scan_online_fit.h). With --dashboard [HOST:]PORT a web page follows the scan live (the
// rig, progress, spectra, CIELAB and ΔE00, the fit converging: scan_dashboard.h, docs/dashboard.md).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "apps/nacre/cli.h"
#include "apps/nacre/fit_options.h"
#include "apps/nacre/scan_dashboard.h"
#include "apps/nacre/scan_online_fit.h"
#include "apps/nacre/transport_options.h"
#include "base/csv.h"
#include "base/text_file.h"
#include "drivers/rig.h"
#include "drivers/scan/scanner.h"
#include "firmware-host/protocol/units.h"
#include "model/core/aperture.h"
#include "model/fast/fast_model.h"
#include "model/fit/fitter.h"
#include "model/fit/samples.h"
#include "model/paint/paint.h"
#include "model/spectra/bands.h"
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
  double fit_grid_nm = 0;   // 0: the scan's wavelengths
  int fit_min_samples = 0;  // 0: as many as free parameters
  // The live dashboard.
  std::string dashboard;  // [HOST:]PORT, "": none
  double dashboard_linger_s = 0;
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
  if (given != 1)
    throw BadInput("scan: give exactly one of --geometry G.csv, --astm-e2194 or --plan PLAN.json");
  if (a.astm) return scan::AstmE2194Plan();
  if (!a.plan_file.empty()) return ValueOrFail(scan::LoadPlanFile(a.plan_file));
  const CsvTable t = ValueOrFail(ReadCsvFile(a.geometry_csv, {"theta_i", "phi_i", "theta_o", "phi_o"}));
  scan::ScanPlan p{"geometry-file", {}};
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const Geometry g{{row[t.Column("theta_i")], row[t.Column("phi_i")]},
                     {row[t.Column("theta_o")], row[t.Column("phi_o")]}};
    if (g.in.theta_deg < 0 || g.in.theta_deg >= 90 || g.out.theta_deg < 0 || g.out.theta_deg >= 90)
      throw BadInput(a.geometry_csv + ": row " + std::to_string(r + 1) +
                     ": zenith angles must lie in [0, 90) degrees");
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
  if (mode != "prompt" && mode != "auto")
    throw BadInput("scan: --reference '" + mode + "': expected auto, changer or prompt");
  if (!::isatty(STDIN_FILENO))
    throw BadInput(
        "scan: the rig has no sample changer and standard input is not a terminal to ask the operator; "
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

BrdfSample ToBrdfSample(const scan::SampleRecord& rec) { return BrdfSample{rec.geometry, rec.f, rec.u}; }

void CheckMeasurementArgs(const ScanArgs& a) {
  if (a.out.empty()) throw BadInput("scan: --out SAMPLES.csv is required");
  if (a.integration_ms <= 0) throw BadInput("scan: --integration-ms must be > 0");
  if (a.averages < 1 || a.averages > 1000) throw BadInput("scan: --averages must be in [1, 1000]");
  if (!(a.tile_reflectance > 0 && a.tile_reflectance <= 1))
    throw BadInput("scan: --tile-reflectance must be in (0, 1]");
}

// The files beside SAMPLES.csv (--out), named after it unless their options say otherwise.
struct ScanFiles {
  std::string store, sidecar, compare;
};

ScanFiles FilesFrom(const ScanArgs& a) {
  const std::filesystem::path out(a.out);
  ScanFiles f;
  f.store = a.store.empty() ? (out.parent_path() / (out.stem().string() + ".db")).string() : a.store;
  f.sidecar = (out.parent_path() / (out.stem().string() + ".json")).string();
  f.compare = a.compare_out.empty() ? (out.parent_path() / (out.stem().string() + "-compare.csv")).string()
                                    : a.compare_out;
  return f;
}

// The nominal model of --compare, as the instrument sees it (through its aperture); null without --compare.
std::shared_ptr<const SpectralBrdf> NominalModel(const ScanArgs& a, const WavelengthGrid& grid) {
  if (a.compare_paint.empty()) return nullptr;
  const Paint paint = ValueOrFail(LoadPaint(a.compare_paint));
  fast::FastModelOptions fo;
  fo.wavelengths = grid;
  std::shared_ptr<const SpectralBrdf> inner = ValueOrFail(fast::MakeFastModel(paint, fo));
  ApertureOptions ap;
  ap.source_half_angle_deg = a.source_half_angle_deg;
  ap.detector_half_angle_deg = a.detector_half_angle_deg;
  return std::make_shared<ApertureAveragedBrdf>(inner, ap);
}

void SetInstrument(Fitter* fitter, const ScanArgs& a, const WavelengthGrid& grid,
                   const std::optional<SpectralBands>& bands);

// The on-line fit's fitter from its start and free parameters, holding no samples yet; null without
// --fit-start. `grid` is the scan's output grid.
std::unique_ptr<Fitter> MakeOnlineFitter(const ScanArgs& a, const scan::ScanPlan& plan,
                                         const scan::ScanOptions& options, const WavelengthGrid& grid,
                                         Illuminant illuminant, Observer observer) {
  if (a.fit_start.empty() != a.fit.free.empty())
    throw BadInput("scan: the on-line fit needs both --fit-start START.json and --fit-free PATHS");
  if (a.fit_start.empty()) return nullptr;
  if (!(a.fit_grid_nm == 0 || (a.fit_grid_nm >= 1 && a.fit_grid_nm <= 100)))
    throw BadInput("scan: --fit-grid " + FormatDouble(a.fit_grid_nm) +
                   ": expected 0 (the scan's) or a step in [1, 100] nm");
  const FitStart start = LoadFitStart(a.fit_start, a.fit);
  FitOptions fo = MakeFitOptions(a.fit);
  fo.illuminant = illuminant;
  fo.observer = observer;
  fo.aperture.rings = a.fit_model.aperture_rings;
  fo.aperture.source_half_angle_deg = a.source_half_angle_deg;
  fo.aperture.detector_half_angle_deg = a.detector_half_angle_deg;
  const WavelengthGrid model_grid =
      a.fit_grid_nm > 0 ? WavelengthGrid::Uniform(options.first_nm, options.last_nm, a.fit_grid_nm) : grid;
  ModelFactory factory =
      FastFitFactory(a.fit_model, model_grid, start.paint, plan.geometries, &fo);  // sets fo.refresh
  auto f = Fitter::Create(start.paint_json, start.parameters, std::move(factory), fo);
  if (!f.ok()) throw BadInput(a.fit_start + ": " + f.status().message());
  std::unique_ptr<Fitter> fitter = std::move(f).value();
  SetInstrument(fitter.get(), a, grid, std::nullopt);
  return fitter;
}

// Tells the on-line fit how the rig measures: its aperture and, once the rig has said what its pixels
// are, its spectral bands. The fitter holds no samples yet.
void SetInstrument(Fitter* fitter, const ScanArgs& a, const WavelengthGrid& grid,
                   const std::optional<SpectralBands>& bands) {
  if (!fitter) return;
  SampleSet empty;
  empty.wavelengths_nm = grid.nm();
  empty.metadata.source_half_angle_deg = a.source_half_angle_deg;
  empty.metadata.detector_half_angle_deg = a.detector_half_angle_deg;
  empty.metadata.bands = bands;
  const Status set = fitter->SetSamples(std::move(empty));
  if (!set.ok()) throw InternalError("scan: on-line fit: " + set.message());
}

// The rig's spectral bands: each value of the scan is the mean of the spectrometer's pixels within half
// an output step of its wavelength (scan::Rebin).
SpectralBands RigBands(const drivers::Rig& rig, const scan::ScanOptions& options,
                       const WavelengthGrid& grid) {
  SpectralBands bands{rig.info().wavelengths_nm, options.band_nm};
  const Status ok = ValidateBands(bands, grid.nm());
  if (!ok.ok()) throw InternalError("scan: the rig's spectrometer pixels: " + ok.message());
  return bands;
}

OnlineFit::Paths OnlineFitPaths(const ScanArgs& a) {
  const std::filesystem::path out(a.out);
  const std::string stem = (out.parent_path() / out.stem()).string();
  OnlineFit::Paths p;
  p.out = a.fit_out.empty() ? stem + "-fitted.json" : a.fit_out;
  p.log = a.fit_log.empty() ? stem + "-fit.csv" : a.fit_log;
  p.report = a.fit_report;
  return p;
}

void ConnectRig(drivers::Rig& rig, const ScanArgs& a) {
  const Status connected = rig.Connect();
  if (!connected.ok()) throw InternalError("scan: " + connected.message());
  if (a.watchdog_ms != 0) return;
  // The rig's watchdog counts its own time. A simulated rig run N times faster than real time would
  // see this host's pauses N times longer and park; so its watchdog is scaled by the measured rate of
  // its clock (up to the protocol's 600 s). A real rig runs at 1 and keeps its default.
  const StatusOr<double> rate = rig.MeasureClockRate();
  if (!rate.ok()) throw InternalError("scan: " + rate.status().message());
  if (*rate <= 1.5) return;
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

// The rig's temperatures by sensor (°C); empty when the rig does not answer.
nlohmann::json Temperatures(drivers::Rig& rig) {
  nlohmann::json t = nlohmann::json::object();
  StatusOr<proto::StatusResponse> st = rig.GetStatus();
  if (!st.ok()) return t;
  for (int i = 0; i < proto::kTemperatureCount; ++i)
    t[std::string(proto::ToString(static_cast<proto::TemperatureSensor>(i)))] =
        proto::CelsiusFromMilliCelsius(st->temperature_mc[static_cast<size_t>(i)]);
  return t;
}

// The sidecar as the scan starts: the instrument, the aperture, the plan and the store.
nlohmann::json StartMetadata(const ScanArgs& a, drivers::Rig& rig, const std::string& transport,
                             const scan::ScanPlan& plan, const std::string& store_path) {
  const drivers::RigInfo& info = rig.info();
  // The fields every samples file has, from the one writer (model/fit/samples.h), then the scan's own.
  SampleMetadata m;
  m.instrument = info.model;
  m.serial = info.serial;
  m.time = IsoTime();
  m.source_half_angle_deg = a.source_half_angle_deg;
  m.detector_half_angle_deg = a.detector_half_angle_deg;
  nlohmann::json doc = nlohmann::json::parse(SampleSidecarText(m));
  nlohmann::json& instrument = doc["instrument"];
  instrument["firmware"] = std::to_string(info.fw_major) + "." + std::to_string(info.fw_minor) + "." +
                           std::to_string(info.fw_patch);
  instrument["hardware_revision"] = info.hw_revision;
  instrument["protocol_version"] = info.protocol_version;
  instrument["capabilities"] = info.capabilities;
  instrument["transport"] = transport;
  doc["white_tile_reflectance"] = a.tile_reflectance;
  doc["plan"] = {{"name", plan.name}, {"geometries", plan.geometries.size()}};
  doc["store"] = store_path;
  doc["resumed"] = a.resume;
  doc["temperatures_c_start"] = Temperatures(rig);
  doc["units"] = {{"f", "sr^-1"}, {"u", "standard uncertainty, sr^-1"}, {"angles", "degrees"}};
  return doc;
}

void SetMeasurement(scan::ScanOptions* options, const ScanArgs& a, drivers::Rig& rig) {
  options->settings.integration_ms = a.integration_ms;
  options->settings.averages = a.averages;
  options->tile_reflectance = {a.tile_reflectance};
  options->order_for_travel = !a.no_order;
  options->mount_reference = ReferenceMount(rig, a.reference);
  if (!a.quiet) options->log = [](const std::string& line) { std::cerr << "scan: " << line << std::endl; };
}

// Starts the on-line fit (null without a fitter), its first refit queued with the samples a resumed
// store already holds.
std::unique_ptr<OnlineFit> StartOnlineFit(std::unique_ptr<Fitter> fitter, const ScanArgs& a,
                                          const OnlineFit::Paths& paths, const scan::SampleStore& store,
                                          size_t planned, std::mutex* print_mutex, ScanDashboard* dash) {
  if (!fitter) return nullptr;
  const size_t min_samples =
      a.fit_min_samples > 0 ? static_cast<size_t>(a.fit_min_samples) : fitter->parameters().size();
  OnlineFit::Observer observer;
  if (dash)
    observer = [dash](size_t done, const FitReport* r, const std::string& status, const std::string& fitted) {
      dash->Refit(done, r, status, fitted);
    };
  auto online =
      std::make_unique<OnlineFit>(std::move(fitter), paths, min_samples, print_mutex, std::move(observer));
  std::vector<BrdfSample> earlier;
  for (const scan::SampleRecord& r : store.Samples()) earlier.push_back(ToBrdfSample(r));
  if (!earlier.empty()) {
    const size_t n = earlier.size();
    online->Push(std::move(earlier), n, planned);
  }
  return online;
}

// SAMPLES.csv is exported again after a sample once the last export is long enough ago: at least 2 s,
// and at least 20 times as long as that export took, so that exporting costs at most about 5 % of the
// scan however many samples it holds. (Exported after every sample, a 10,000-sample scan rewrote and
// synced up to 17 MB a sample and slowed as it grew.) The store is the durable record meanwhile.
class CsvExport {
 public:
  CsvExport(const scan::SampleStore& store, std::string csv, std::string store_path)
      : store_(store), csv_(std::move(csv)), store_path_(std::move(store_path)) {}

  void AfterSample() {
    const Clock::time_point now = Clock::now();
    if (last_export_ != Clock::time_point{} &&
        std::chrono::duration<double>(now - last_export_).count() < std::max(2.0, 20 * last_export_s_))
      return;
    const Status exported = store_.ExportCsv(csv_);
    if (!exported.ok())
      std::cerr << "scan: " << exported.message() << " (the samples are safe in " << store_path_ << ")\n";
    last_export_ = Clock::now();
    last_export_s_ = std::chrono::duration<double>(last_export_ - now).count();
  }

 private:
  using Clock = std::chrono::steady_clock;
  const scan::SampleStore& store_;
  std::string csv_, store_path_;
  Clock::time_point last_export_{};
  double last_export_s_ = 0;
};

// The live table on stdout, a row a sample: the measured CIELAB of the reflectance factor and, with a
// nominal model, the model's beside it and their ΔE00, also appended to the comparison CSV (a new one,
// or the one a resumed scan had).
// The CIELAB of a BRDF spectrum's reflectance factor R = π f.
Lab LabOfBrdf(const Colorimetry& colour, const std::vector<double>& f) {
  std::vector<double> r(f.size());
  for (size_t i = 0; i < f.size(); ++i) r[i] = kPi * f[i];
  return XyzToLab(colour.ToXyz(r), colour.white());
}

// A sample's measured CIELAB and, with a nominal model, the model's spectrum, CIELAB and ΔE00.
SampleColour ColourOf(const Colorimetry& colour, const SpectralBrdf* model, const scan::SampleRecord& rec) {
  SampleColour c;
  c.measured = LabOfBrdf(colour, rec.f);
  if (!model) return c;
  c.f_model = model->EvalSpectrum(DirectionFromDeg(rec.geometry.in), DirectionFromDeg(rec.geometry.out));
  c.model = LabOfBrdf(colour, c.f_model);
  c.delta_e00 = DeltaE2000(c.measured, *c.model);
  return c;
}

class LiveTable {
 public:
  LiveTable(const Colorimetry& colour, const SpectralBrdf* model, const std::string& compare_csv, bool resume)
      : colour_(colour), model_(model) {
    if (model_) {
      compare_.open(compare_csv, resume ? std::ios::app : std::ios::trunc);
      if (!compare_) throw BadInput(compare_csv + ": cannot open for writing");
      if (!resume) compare_ << "theta_i,phi_i,theta_o,phi_o,L,a,b,L_model,a_model,b_model,dE00\n";
      std::cout << "   n  theta_i  phi_i theta_o  phi_o |  L* meas   a*     b*   |  L* model  a*     b*   |  "
                   "dE00\n";
    } else {
      std::cout << "   n  theta_i  phi_i theta_o  phi_o |  L*       a*     b*\n";
    }
  }

  SampleColour Colour(const scan::SampleRecord& rec) const { return ColourOf(colour_, model_, rec); }

  void Row(const scan::SampleRecord& rec, const SampleColour& c, size_t done, size_t total) {
    const Lab& m = c.measured;
    const Geometry& g = rec.geometry;
    std::cout << std::fixed << std::setprecision(1) << std::setw(4) << done << " " << std::setw(8)
              << g.in.theta_deg << std::setw(7) << g.in.phi_deg << std::setw(8) << g.out.theta_deg
              << std::setw(7) << g.out.phi_deg << " | " << std::setprecision(2) << std::setw(7) << m.L
              << std::setw(7) << m.a << std::setw(7) << m.b;
    if (c.model) Compare(g, m, *c.model, c.delta_e00);
    std::cout << "   (" << done << "/" << total << ")" << std::endl;
  }

 private:
  void Compare(const Geometry& g, const Lab& m, const Lab& l, double de) {
    std::cout << "   | " << std::setw(7) << l.L << std::setw(7) << l.a << std::setw(7) << l.b << "   | "
              << std::setw(6) << de;
    compare_ << FormatDouble(g.in.theta_deg) << "," << FormatDouble(g.in.phi_deg) << ","
             << FormatDouble(g.out.theta_deg) << "," << FormatDouble(g.out.phi_deg) << ","
             << FormatDouble(m.L) << "," << FormatDouble(m.a) << "," << FormatDouble(m.b) << ","
             << FormatDouble(l.L) << "," << FormatDouble(l.a) << "," << FormatDouble(l.b) << ","
             << FormatDouble(de) << "\n";
    compare_.flush();
  }

  const Colorimetry& colour_;
  const SpectralBrdf* model_;
  std::ofstream compare_;
};

// The acquisition: measures the plan; each sample, once the store has made it durable, is queued for the
// on-line fit (a copy), then SAMPLES.csv is exported when due, the sample printed and published on the
// dashboard (with the rig's status after each geometry). Returns the scan's summary, or why it could not
// go on.
StatusOr<scan::ScanSummary> Acquire(drivers::Rig& rig, scan::SampleStore& store, scan::ScanOptions options,
                                    OnlineFit* online, std::mutex* print_mutex, CsvExport* csv,
                                    LiveTable* table, ScanDashboard* dash) {
  options.on_sample = [&](const scan::SampleRecord& rec, size_t done, size_t total) {
    // The store has made the sample durable before this call; the refit only gets a copy, queued (after
    // the dashboard has it, which shows the refit's model at each sample).
    const SampleColour colour = table->Colour(rec);
    if (dash) dash->Sample(rec, done, total, colour);
    if (online) online->Push({ToBrdfSample(rec)}, done, total);
    std::lock_guard<std::mutex> lock(*print_mutex);
    csv->AfterSample();
    table->Row(rec, colour, done, total);
  };
  if (dash) options.on_progress = [&](const scan::ScanSummary& s) { dash->Progress(s, rig.GetStatus()); };
  scan::Scanner scanner(rig, store, std::move(options));
  return scanner.Run();
}

struct FitTally {
  int refits = 0, failures = 0;
};

// Ends the on-line fit: after a whole scan the queued refits run first, after a stopped one they are
// abandoned. Records the fit in the sidecar.
FitTally EndOnlineFit(std::unique_ptr<OnlineFit> online, bool scan_ok, const ScanArgs& a,
                      const OnlineFit::Paths& paths, nlohmann::json* meta) {
  FitTally t;
  if (!online) return t;
  if (scan_ok) {
    t.failures = online->Finish();
  } else {
    online->Stop();
  }
  t.refits = online->refits();
  online.reset();
  (*meta)["online_fit"] = {{"start", a.fit_start}, {"free", SplitList(a.fit.free)}, {"refits", t.refits},
                           {"failed", t.failures}, {"fitted", paths.out},           {"log", paths.log}};
  return t;
}

// Completes the sidecar (when the scan ended, the temperatures, its summary or why it stopped) and writes it.
void WriteSidecar(const std::string& path, nlohmann::json meta, const StatusOr<scan::ScanSummary>& summary,
                  drivers::Rig& rig) {
  meta["finished"] = IsoTime();
  meta["temperatures_c_end"] = Temperatures(rig);
  if (summary.ok()) {
    meta["summary"] = ScanSummaryJson(*summary);
  } else {
    meta["aborted"] = summary.status().message();
  }
  std::ofstream side(path, std::ios::trunc);
  side << meta.dump(2) << "\n";
  side.close();
}

// The scan's exit (1 when it stopped, its last export failed or its on-line fit never succeeded) and, on
// success, its report and the files it wrote, on stderr.
void ReportEnd(const ScanArgs& a, const ScanFiles& files, const StatusOr<scan::ScanSummary>& summary,
               const Status& exported, bool compared, const OnlineFit::Paths& fit_paths,
               const FitTally& fit) {
  if (!summary.ok())
    throw InternalError("scan stopped: " + summary.status().message() + "; the samples so far are in " +
                        files.store + "; continue with --resume");
  if (!exported.ok()) throw InternalError(exported.message());
  std::cerr << summary->Report() << std::endl;
  std::cerr << "samples: " << a.out << ", store: " << files.store << ", metadata: " << files.sidecar
            << (compared ? ", comparison: " + files.compare : "")
            << (!a.fit_start.empty()
                    ? ", fitted composition: " + fit_paths.out + ", fit log: " + fit_paths.log
                    : "")
            << std::endl;
  if (!a.fit_start.empty()) {
    std::cerr << "on-line fit: " << fit.refits << " refits, " << fit.failures << " failed" << std::endl;
    if (fit.refits == 0)
      throw InternalError("scan: the on-line fit never succeeded (see " + fit_paths.log + ")");
  }
}

// The dashboard, serving before the rig is reached (a bad or busy address fails fast); null without
// --dashboard.
std::unique_ptr<ScanDashboard> StartDashboard(const ScanArgs& a) {
  if (a.dashboard.empty()) {
    if (a.dashboard_linger_s > 0) throw BadInput("scan: --dashboard-linger needs --dashboard [HOST:]PORT");
    return nullptr;
  }
  auto dash = std::make_unique<ScanDashboard>(a.dashboard);
  std::cerr << "dashboard: " << dash->Url() << std::endl;
  return dash;
}

// The scan's facts for the dashboard, and the samples a resumed store already holds (in the order the
// on-line fit gets them).
void BeginDashboard(ScanDashboard* dash, const ScanArgs& a, const scan::ScanPlan& plan,
                    const WavelengthGrid& grid, const Fitter* fitter, const nlohmann::json& meta,
                    const scan::SampleStore& store, const Colorimetry& colour, const SpectralBrdf* model) {
  std::vector<std::string> free;
  if (fitter)
    for (const FreeParameter& p : fitter->parameters()) free.push_back(p.path);
  dash->Begin(plan, grid.nm(), a.compare_paint, free, meta["instrument"]);
  // The split sphere: the nominal (the --compare paint, else the fit's start) against the current fit.
  if (fitter)
    dash->EnableSphere(a.compare_paint.empty() ? fitter->FittedPaintJson()
                                               : ValueOrFail(ReadTextFile(a.compare_paint)));
  const std::vector<scan::SampleRecord> earlier = store.Samples();
  for (size_t i = 0; i < earlier.size(); ++i)
    dash->Sample(earlier[i], i + 1, plan.geometries.size(), ColourOf(colour, model, earlier[i]));
  dash->Phase("ordering, homing and references");
}

// Keeps the dashboard's final state served for --dashboard-linger seconds when the scan's command ends.
struct LingerOnExit {
  ScanDashboard* dash;
  double seconds;
  ~LingerOnExit() {
    if (dash) dash->Linger(seconds);
  }
};

void Run(const ScanArgs& a) {
  const scan::ScanPlan plan = PlanFrom(a);
  CheckMeasurementArgs(a);
  const ScanFiles files = FilesFrom(a);

  // The nominal model and the on-line fit's fitter, built before touching the rig so that a bad
  // composition fails fast.
  const Illuminant illuminant = ValueOrFail(IlluminantFromString(a.illuminant));
  const Observer observer = ValueOrFail(ObserverFromString(a.observer));
  scan::ScanOptions options;
  const WavelengthGrid grid = WavelengthGrid::Uniform(options.first_nm, options.last_nm, options.band_nm);
  const Colorimetry colour = ValueOrFail(Colorimetry::Create(grid, illuminant, observer));
  std::shared_ptr<const SpectralBrdf> model = NominalModel(a, grid);
  std::unique_ptr<Fitter> fitter = MakeOnlineFitter(a, plan, options, grid, illuminant, observer);
  const OnlineFit::Paths fit_paths = fitter ? OnlineFitPaths(a) : OnlineFit::Paths{};

  // A store to resume is opened (and held for writing) before the rig is reached, so that a second scan
  // of the same store is refused at once, not after it has queued for the rig; a new one is created once
  // the rig answers, so that an unreachable rig leaves no empty store behind.
  std::unique_ptr<scan::SampleStore> store;
  if (a.resume) store = ValueOrFail(scan::SampleStore::OpenForResume(files.store, plan, grid.nm()));
  std::unique_ptr<ScanDashboard> dash = StartDashboard(a);
  auto transport = OpenTransportOrFail(a.transport, "scan");
  drivers::RigOptions ro;
  ro.watchdog_ms = a.watchdog_ms;
  drivers::Rig rig(*transport, ro);
  ConnectRig(rig, a);
  if (!store) store = ValueOrFail(scan::SampleStore::Create(files.store, plan, grid.nm()));
  nlohmann::json meta = StartMetadata(a, rig, transport->name(), plan, files.store);
  SetMeasurement(&options, a, rig);
  // The nominal model and the fit see the rig's spectral bands, as its values do.
  const SpectralBands bands = RigBands(rig, options, grid);
  meta["spectral_bands"] = nlohmann::json::parse(SpectralBandsJson(bands));
  if (model) model = std::make_shared<BandAveragedBrdf>(model, grid.nm(), bands);
  SetInstrument(fitter.get(), a, grid, bands);

  if (dash) BeginDashboard(dash.get(), a, plan, grid, fitter.get(), meta, *store, colour, model.get());

  std::mutex print_mutex;  // the scan's table and the on-line fit's lines share stdout
  std::unique_ptr<OnlineFit> online = StartOnlineFit(std::move(fitter), a, fit_paths, *store,
                                                     plan.geometries.size(), &print_mutex, dash.get());
  LiveTable table(colour, model.get(), files.compare, a.resume);
  CsvExport csv(*store, a.out, files.store);
  const StatusOr<scan::ScanSummary> summary =
      Acquire(rig, *store, std::move(options), online.get(), &print_mutex, &csv, &table, dash.get());
  const Status exported = store->ExportCsv(a.out);
  if (dash && online) dash->Phase("finishing the on-line fit");
  const FitTally fit = EndOnlineFit(std::move(online), summary.ok(), a, fit_paths, &meta);
  if (dash)
    dash->End(summary.ok(), summary.ok() ? "" : summary.status().message(),
              summary.ok() ? ScanSummaryJson(*summary) : nlohmann::json(nullptr));
  WriteSidecar(files.sidecar, std::move(meta), summary, rig);
  const LingerOnExit linger{dash.get(), a.dashboard_linger_s};  // also when ReportEnd throws
  ReportEnd(a, files, summary, exported, model != nullptr, fit_paths, fit);
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<ScanArgs>();
  CLI::App* sub =
      app.add_subcommand("scan", "Measure a sample's BRDF at planned geometries, durably and resumably");
  AddTransportOptions(sub, &args->transport);
  AddGeometryOptions(sub, &args->geometry_csv, &args->astm);
  sub->add_option("--plan", args->plan_file,
                  "A plan file (nacre.plan/1: astm-e2194, in-plane, hemisphere, list)");
  sub->add_option("--out", args->out,
                  "SAMPLES.csv: theta_i,phi_i,theta_o,phi_o,f_380..f_780,u_380..u_780 (sr^-1)");
  sub->add_option("--store", args->store, "The durable sample store (default: SAMPLES.db beside --out)");
  sub->add_flag("--resume", args->resume, "Continue an interrupted scan from its store");
  sub->add_flag("--no-order", args->no_order,
                "Measure in the plan's order instead of the shortest-travel order");
  sub->add_option("--integration-ms", args->integration_ms, "First exposure's integration time")
      ->capture_default_str();
  sub->add_option("--averages", args->averages, "Spectra averaged per exposure")->capture_default_str();
  sub->add_option("--tile-reflectance", args->tile_reflectance, "The white tile's reflectance factor")
      ->capture_default_str();
  sub->add_option("--reference", args->reference,
                  "How the white tile is put in the beam: auto, changer or prompt")
      ->capture_default_str();
  sub->add_option("--compare", args->compare_paint,
                  "Compare each sample live with the fast model of this paint");
  sub->add_option("--compare-out", args->compare_out, "Comparison CSV (default: SAMPLES-compare.csv)");
  sub->add_option("--source-half-angle-deg", args->source_half_angle_deg,
                  "Source divergence, for the comparison")
      ->capture_default_str();
  sub->add_option("--detector-half-angle-deg", args->detector_half_angle_deg,
                  "Detector aperture, for the comparison")
      ->capture_default_str();
  AddColourOptions(sub, &args->illuminant, &args->observer, "for the comparison");
  sub->add_flag("--quiet", args->quiet, "No progress messages on stderr");
  sub->add_option(
      "--watchdog-ms", args->watchdog_ms,
      "Host watchdog to set on the rig (0: the rig's default, scaled by its measured clock rate when it "
      "runs faster than real time, as a simulated rig does)");
  sub->add_option(
      "--fit-start", args->fit_start,
      "On-line fit: the start composition; with --fit-free, refit after each sample (docs/fit.md)");
  AddFitSolverOptions(sub, &args->fit, "fit-", /*required_free=*/false);
  AddFitModelOptions(sub, &args->fit_model, "fit-");
  sub->add_option(
         "--fit-grid", args->fit_grid_nm,
         "On-line fit: wavelength step of the model in nm (0: the scan's; the prediction is resampled)")
      ->capture_default_str();
  sub->add_option("--fit-min-samples", args->fit_min_samples,
                  "On-line fit: samples before the first refit (0: as many as free parameters)")
      ->check(NumberIn(0, kInf))
      ->capture_default_str();
  sub->add_option("--fit-out", args->fit_out,
                  "On-line fit: the fitted composition (default: SAMPLES-fitted.json), "
                  "rewritten after each refit");
  sub->add_option("--fit-log", args->fit_log,
                  "On-line fit: one CSV row per refit (default: SAMPLES-fit.csv)");
  sub->add_option("--fit-report", args->fit_report,
                  "On-line fit: the last refit's report (JSON, as nacre fit --report)");
  sub->add_option(
      "--dashboard", args->dashboard,
      "[HOST:]PORT: serve a live web page of the scan (host default 127.0.0.1; port 0: any free one; "
      "docs/dashboard.md)");
  sub->add_option(
         "--dashboard-linger", args->dashboard_linger_s,
         "Seconds the dashboard keeps serving the final state after the scan (Ctrl-C ends it sooner)")
      ->check(NumberIn(0, 86400))
      ->capture_default_str();
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
