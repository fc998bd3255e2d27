// Scanner: a whole measurement run on the rig, the body of `nacre scan`.
//
//   0. order the remaining geometries for travel time (on a worker thread, the link kept alive);
//   1. clear faults latched before the scan (named in the log), home, lamp on and settled, white reference
//      (the tile in the beam) with its dark;
//   2. for each planned geometry, in travel-time order: move (the rig API detours around the collision
//      zone), measure with an automatic integration time
//      (never saturated), several exposures combined pixel by pixel (HDR) where the signal spans more than
//      one exposure can hold (specular peaks), subtract the dark, divide by the white, and write the
//      calibrated BRDF with its standard uncertainty to the sample store before the next move;
//   3. recover from what a long scan meets: a motor stall or other fault (clear, re-home, retry), a lost
//      or corrupted frame (the protocol client retries), a disconnect (the client reconnects); a geometry
//      that still fails after its attempts is recorded as failed with the reason, and the scan goes on.
//
// Resuming: samples already in the store are neither measured again nor lost; the references are taken
// anew (the lamp may have drifted since), and the new ones are recorded beside the old.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "drivers/rig.h"
#include "drivers/scan/plan.h"
#include "drivers/scan/sample_store.h"

namespace nacre::scan {

struct ScanSummary;

struct ScanOptions {
  drivers::MeasureSettings settings{50, 4, true};  // first exposure; averages per exposure
  double target_peak_fraction = 0.7;  // auto exposure aims the brightest pixel here (of full scale)
  double max_integration_ms = 2000;
  // HDR: when the weakest band is below this fraction of the brightest one's signal, or the geometry is
  // within hdr_aspecular_deg of the mirror direction, add exposures `hdr_factor` times longer.
  double hdr_dynamic_range = 0.01;
  double hdr_aspecular_deg = 10;
  double hdr_factor = 8;
  int hdr_max_exposures = 3;
  int attempts = 3;                          // per geometry
  Geometry white_geometry{{45, 0}, {0, 0}};  // 45°:0° reference geometry
  std::vector<double> tile_reflectance;      // per output wavelength or a single flat value
  bool order_for_travel = true;
  // Output grid: pixels are averaged into bands of this width centred on 380, 390, ... 780 nm.
  double band_nm = 10;
  double first_nm = 380, last_nm = 780;
  // Puts the white tile in the beam (true) or the sample back (false). Required.
  std::function<Status(bool white)> mount_reference;
  // Called after each sample is stored (live comparison, on-line fit). May be empty.
  std::function<void(const SampleRecord&, size_t done, size_t total)> on_sample;
  // Called on the scan's thread with the summary so far (its link counters current): once the references
  // are taken, then after each geometry, stored or failed (the live dashboard). May be empty.
  std::function<void(const ScanSummary&)> on_progress;
  // Progress and recovery messages. May be empty.
  std::function<void(const std::string&)> log;
};

struct ScanSummary {
  size_t planned = 0;
  size_t measured = 0;      // this run
  size_t already_done = 0;  // found in the store (resume)
  std::vector<FailureRecord> failed;
  int retried_geometries = 0;  // geometries that needed more than one attempt and then succeeded
  int faults_cleared = 0;
  int rehomes = 0;
  int hdr_samples = 0;
  double travel_ratio = 1;  // ordered vs naive travel time
  double elapsed_s = 0;
  drivers::ProtocolClient::Stats link;  // frames, retries, bad frames, reconnects
  std::string Report() const;           // the lines the CLI prints
};

// Averages pixel spectra into bands: out[k] = mean of values with |nm - centre_k| < band/2 (u combined as
// independent: sqrt(sum u^2) / n). Fails if a band has no pixel.
Status Rebin(const std::vector<double>& nm, const std::vector<double>& f, const std::vector<double>& u,
             const std::vector<double>& centres, double band_nm, std::vector<double>* f_out,
             std::vector<double>* u_out);
std::vector<double> OutputGrid(const ScanOptions& o);

class Scanner {
 public:
  Scanner(drivers::Rig& rig, SampleStore& store, ScanOptions options);
  // Runs (or resumes) the plan stored in `store`. A returned error means the scan could not go on at all
  // (no references, the rig unreachable); per-geometry failures are in the summary.
  StatusOr<ScanSummary> Run();

 private:
  Status Prepare();
  StatusOr<SampleRecord> MeasureGeometry(size_t index, const Geometry& g, bool* used_hdr);
  StatusOr<drivers::BrdfMeasurement> Exposure(const Geometry& g, double integration_ms,
                                              drivers::Spectrum* raw);
  // Clears faults and re-homes after a failed attempt. *fatal: the rig cannot go on (lamp, temperature,
  // spectrometer), so the scan must stop.
  Status Recover(const Status& failure, bool* fatal);
  void Log(const std::string& line) const;

  drivers::Rig& rig_;
  SampleStore& store_;
  ScanOptions options_;
  drivers::WhiteReference white_;
  ScanSummary summary_;
  std::vector<double> grid_;
};

}  // namespace nacre::scan
