// Rig: the gonioreflectometer as the rest of Nacre uses it, over a ProtocolClient: identify, home, move to a
// measurement geometry (θi, φi, θo, φo), switch the lamp and wait for its warm-up, measure a spectrum (the
// streamed chunks reassembled), take dark and white references, and turn a sample spectrum into a BRDF with
// its standard uncertainty by the measurement equation of docs/rig.md:
//
//   f(λ) = (S − D) / (W − D_w) · f_w(λ) · (cos θo,w / cos θo) · (t_w / t_s)
//
// S, W: mean counts per scan of the sample and of the white tile; D, D_w: dark spectra at the same
// integration times t_s, t_w; f_w = ρ_w / π the tile's BRDF; θo, θo,w the detector zenith of sample and
// white. u(f) comes from the noise model with the instrument's calibration (NoiseCalibration) and is the
// noise only: the tile's own calibration uncertainty is not included.
//
// Every wait is bounded; every failure is a Status naming what failed (a device error, a fault, a timeout).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "drivers/client.h"

namespace nacre::drivers {

// The photon-transfer calibration of the spectrometer (gain, read noise, bias), used for uncertainties.
// The defaults are the simulated rig's (sim/spectrometer.h).
struct NoiseCalibration {
  double gain_e_per_count = 1.5;
  double read_noise_e = 12;
  double bias_counts = 1000;
};

struct RigOptions {
  ClientOptions client;
  NoiseCalibration noise;
  int poll_ms = 20;            // status poll / heartbeat period while waiting
  double motion_margin_s = 5;  // on top of the device's expected duration
  double home_timeout_s = 600;
  double lamp_timeout_s = 900;
  // After the firmware reports the lamp ready (its warm-up time), wait this much longer so that the output
  // has settled for references (the simulated lamp is 0.25 % short at "ready"; docs/rig.md).
  double lamp_settle_s = 60;
  int measure_attempts = 3;  // a measurement that lost chunks is repeated
  // A measurement is waited for 1.5 x its expected duration + 2 s; while the device still reports it
  // integrating (its heartbeat answers), up to this long. A real spectrometer's own deadline in the
  // firmware ends a stuck exposure sooner, as a fault; a simulated sample whose model is computed when
  // first asked (`nacre sim --model full`) can take minutes.
  double measure_busy_timeout_s = 900;
  int autorange_steps = 8;   // halvings of the integration time on saturation
  uint32_t watchdog_ms = 0;  // 0: leave the device's default
};

struct RigInfo {
  std::string serial, model;
  int fw_major = 0, fw_minor = 0, fw_patch = 0, hw_revision = 0;
  int protocol_version = 0;
  uint32_t capabilities = 0;
  proto::ConfigResponse config;
  std::vector<double> wavelengths_nm;  // per pixel
};

struct Spectrum {
  std::vector<double> wavelengths_nm;
  std::vector<double> counts;  // mean counts per scan (sum / averages)
  double integration_ms = 0;
  int averages = 1;
  bool dark = false;
  int saturated_pixels = 0;
  double spectrometer_temp_c = 0;
  double start_s = 0, end_s = 0;  // device uptime
  Geometry geometry;              // the commanded geometry when measured
};

struct WhiteReference {
  Spectrum white;
  Spectrum dark;
  std::vector<double> tile_f;  // f_w per pixel, sr^-1 (ρ_w / π)
};

struct BrdfMeasurement {
  Geometry geometry;
  std::vector<double> wavelengths_nm;
  std::vector<double> f;  // sr^-1
  std::vector<double> u;  // standard uncertainty (noise), sr^-1
  double integration_ms = 0;
  int averages = 1;
};

struct MeasureSettings {
  double integration_ms = 100;
  int averages = 4;
  bool autorange = true;  // halve the integration time while pixels saturate
};

class Rig {
 public:
  Rig(Transport& transport, RigOptions options = {});

  // Connects, identifies, reads the configuration and the wavelength calibration.
  Status Connect();
  const RigInfo& info() const { return info_; }

  // Whether the rig accepts these, by the limits of its configuration (read by Connect): a finite target
  // inside every axis's travel; an integration time and a number of averages in its ranges. The error
  // names the value and the range ("theta_i = 95 is outside the rig's travel [0, 85] degrees"). MoveTo and
  // Measure check first, so nothing non-finite or out of range is sent (the conversion to wire integers
  // would saturate it, or turn nan into a number).
  Status CheckTarget(const Geometry& g) const;
  Status CheckMeasure(double integration_ms, int averages) const;

  Status Home();
  Status MoveTo(const Geometry& g);
  Status SetLamp(bool on, bool wait_until_ready = true);
  Status SetShutter(bool open);
  // Halts at once (shutter closed, measurement cancelled); when idle, re-syncs the setpoints to the
  // encoders, which is how a following error or a stall is acknowledged before ClearFaults.
  Status Abort();
  // Puts the sample or the white tile in the beam (rigs with a sample changer: kCapSampleChanger).
  Status SelectSlot(proto::SampleSlot slot);
  StatusOr<proto::StatusResponse> GetStatus();
  // How fast the device's clock (its status uptime) runs against this host's steady clock, from two
  // status polls about wait_ms apart: about 1 for a real rig, the speed-up for a simulated one. Only for
  // links in real time (a socket, USB, a serial port), not the in-process simulated link.
  StatusOr<double> MeasureClockRate(int wait_ms = 200);
  // Sets the device's host watchdog, in ms of the device's clock.
  Status SetWatchdog(uint32_t timeout_ms);
  // Clears the latched faults whose cause has gone; returns those still active.
  StatusOr<uint32_t> ClearFaults(uint32_t mask = proto::fault::kAll);

  // One spectrum at the current position (dark: shutter kept closed).
  StatusOr<Spectrum> Measure(double integration_ms, int averages, bool dark = false);
  // Takes the white reference at geometry g (the white tile must be in the beam) with its dark.
  StatusOr<WhiteReference> TakeWhiteReference(const Geometry& g, const MeasureSettings& settings,
                                              const std::vector<double>& tile_reflectance);
  // Moves to g, measures the sample (auto-ranging), takes the matching dark and applies the equation.
  StatusOr<BrdfMeasurement> MeasureBrdf(const Geometry& g, const WhiteReference& white,
                                        const MeasureSettings& settings);
  // The equation itself, for spectra already taken.
  StatusOr<BrdfMeasurement> Correct(const Spectrum& sample, const Spectrum& dark,
                                    const WhiteReference& white) const;

  // Fault events received so far (drained).
  std::vector<proto::FaultEvent> TakeFaultEvents();
  ProtocolClient& client() { return client_; }

 private:
  // Waits for MotionDone of `motion_id`, polling status as heartbeat and as a fallback for a lost event.
  Status WaitMotion(uint32_t motion_id, double budget_s, const proto::Pose* target, const char* what);
  StatusOr<Spectrum> MeasureOnce(double integration_ms, int averages, bool dark);
  // One straight move (the firmware checks the path) and its wait.
  Status MoveDirect(const proto::Pose& target);
  StatusOr<Spectrum> FinishSpectrum(const SpectrumAssembler& assembler,
                                    const proto::MeasurementDoneEvent& done) const;
  StatusOr<Spectrum> DarkFor(double integration_ms, int averages);
  // A spectrum at the current position, the integration time halved while pixels saturate (when
  // settings.autorange), and the dark at the final integration time. `what` names it in errors.
  StatusOr<std::pair<Spectrum, Spectrum>> MeasureWithDark(const MeasureSettings& settings,
                                                          const std::string& what);
  // Re-reads the pixels the assembler is missing with ReadSpectrum (retried requests, short answers).
  Status RecoverMissing(uint32_t measurement_id, SpectrumAssembler* assembler);
  void Dispatch(const Event& e);
  // The mean-counts variance of one spectrum value by the noise model.
  double CountsVariance(double mean_counts, int averages) const;

  ProtocolClient client_;
  RigOptions options_;
  RigInfo info_;
  bool configured_ = false;  // info_.config holds the rig's configuration
  Geometry commanded_;
  std::vector<proto::FaultEvent> fault_events_;
  std::deque<Event> held_;  // events that arrived while waiting for something else
  std::map<std::pair<uint32_t, int>, Spectrum> dark_cache_;
};

}  // namespace nacre::drivers
