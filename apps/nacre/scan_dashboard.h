// The live dashboard of `nacre scan --dashboard [HOST:]PORT` (docs/dashboard.md): what the scan and its
// on-line fit publish for the page, as JSON events of the dashboard's server (apps/nacre/dashboard/).
// Every call only formats JSON and hands it to the server's event log (a short mutex): none waits on a
// browser. The scan's calls (Begin, Progress, Sample, End) come from the scan's thread, Refit from the
// on-line fit's worker. The split sphere renders on a thread of its own (0.3-1 s each), so that a refit
// does not wait for it: it keeps only the latest fit (a newer one replaces one not yet begun).
//
// Events (docs/dashboard.md lists their fields): appended, so that a page opened mid-scan gets them
// all: `scan` (plan, wavelengths, the fit's parameters), `sample` (one per sample: the measured
// spectrum and u, the nominal's, CIELAB and ΔE00), `refit` (one per refit: values and u); replaced, only
// the latest counts: `status` (phase, rig, the summary so far with the recovery counters, progress, time
// left), `fit_model` (the current fit at every sample so far), `sphere` (the split sphere of the nominal
// against the current fit, a PNG), `end`.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "apps/nacre/dashboard/server.h"
#include "apps/nacre/split_sphere_view.h"
#include "drivers/scan/sample_store.h"
#include "drivers/scan/scanner.h"
#include "firmware-host/protocol/messages.h"
#include "model/fit/fitter.h"
#include "model/spectra/color_space.h"

namespace nacre::cli {

// A sample's colour as the scan's live table computes it: measured CIELAB and, with a nominal model,
// the model's spectrum, its CIELAB and their ΔE00.
struct SampleColour {
  Lab measured;
  std::optional<Lab> model;
  double delta_e00 = 0;
  std::vector<double> f_model;
};

class ScanDashboard {
 public:
  // Starts serving at `listen` ("[HOST:]PORT"); BadInput when it is malformed or cannot be bound.
  explicit ScanDashboard(const std::string& listen);
  ~ScanDashboard();
  ScanDashboard(const ScanDashboard&) = delete;
  ScanDashboard& operator=(const ScanDashboard&) = delete;

  std::string Url() const { return server_->Url(); }
  // The scan's fixed facts: call once, before any sample.
  void Begin(const scan::ScanPlan& plan, const std::vector<double>& nm, const std::string& nominal,
             const std::vector<std::string>& fit_parameters, const nlohmann::json& instrument);
  // The phase ("connecting", "ordering and references", "measuring", "finishing the fit"), kept until the
  // next.
  void Phase(const std::string& phase);
  // After the references and after each geometry: the rig's status (or why it gave none) and the counters.
  void Progress(const scan::ScanSummary& so_far, const StatusOr<proto::StatusResponse>& rig);
  void Sample(const scan::SampleRecord& rec, size_t done, size_t total, const SampleColour& colour);
  // The split sphere of `nominal_paint_json` (left) against the current fit (right), rendered again after
  // each refit on the sphere's thread (a `sphere` event: a PNG), which this starts; a refit that comes
  // while one renders replaces any still waiting, so the images follow the fit at the pace they can. The
  // first image rendered fixes the exposure. Traces its small ray map now; a paint the fast model refuses
  // leaves the dashboard without the sphere, with a note on stderr. Call it once.
  void EnableSphere(const std::string& nominal_paint_json);
  // From the on-line fit's observer: the report (null when the refit did not run or failed), its status
  // and the fitted composition.
  void Refit(size_t done, const FitReport* report, const std::string& status,
             const std::string& fitted_paint_json);
  // The scan's end: whether it completed, the message, the sidecar's summary. First renders the sphere of
  // the last refit if it still waits and stops the sphere's thread, so that the final state shows it
  // (call it after the on-line fit has finished).
  void End(bool ok, const std::string& message, const nlohmann::json& summary);
  // Keeps serving the final state for `seconds` (SIGINT or SIGTERM end it sooner), then stops the server.
  void Linger(double seconds);

 private:
  void PublishStatus();

  std::shared_ptr<dashboard::EventLog> log_;
  std::unique_ptr<dashboard::Server> server_;
  // The scan thread's status, merged into each `status` event.
  nlohmann::json status_ = nlohmann::json::object();
  double measuring_since_s_ = -1;  // the scan's elapsed time at its first progress call
  // The measured spectra in the fit's order (the report's geometries), for the fit's model spectra.
  std::mutex samples_mutex_;
  struct Measured {
    size_t n;
    std::vector<double> f, u;
  };
  std::vector<Measured> samples_;

  // The split sphere's thread: renders the latest request, then waits for the next.
  void SphereLoop();
  // Stops the sphere's thread and joins it: after rendering the request that waits (End), or abandoning it.
  void StopSphere(bool render_waiting);
  struct SphereRequest {
    size_t n = 0;
    std::string fitted_paint_json;
  };
  std::unique_ptr<SplitSphereView> sphere_;  // used on the sphere's thread only, once it has started
  std::thread sphere_thread_;
  std::mutex sphere_mutex_;  // guards the three below
  std::condition_variable sphere_wake_;
  std::optional<SphereRequest> sphere_waiting_;  // the latest refit's, not yet begun
  bool sphere_stop_ = false, sphere_render_waiting_ = false;
};

// The scan's summary as the sidecar records it (SAMPLES.json "summary"); also the dashboard's counters.
nlohmann::json ScanSummaryJson(const scan::ScanSummary& s);

// The aspecular angle of a geometry (docs/conventions.md): the angle of the viewing direction from the
// mirror direction, negative on the side away from the light.
double AspecularDeg(const Geometry& g);

}  // namespace nacre::cli
