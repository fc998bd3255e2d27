// The rig's simulated electromechanical devices, stepped in simulated time: a stepper-driven rotation axis
// with encoder, backlash and stall; the tungsten-halogen lamp with shutter (Planck spectrum, warm-up, drift,
// failure); and the housing temperature (lamp heating, over-temperature). Each device is a plain object
// whose state changes only in Step(dt_s) or through its commands, so tests can step it deterministically.
// The spectrometer, which also needs the sample's BRDF, is in spectrometer.h.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace nacre::sim {

inline constexpr double kNever = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------------------
// One rotation axis: a closed-loop stepper driver in position mode (the firmware streams setpoints along its
// own trapezoidal profile; the driver slews the shaft toward the setpoint at up to driver_speed_deg_s), an
// encoder on the shaft, and the load (an arm) coupled to the shaft through a gear with backlash. Positions
// the firmware sees are "raw": the encoder reads 0 wherever the axis was at power-on. The true angle of the
// load in the rig frame (what the optics see) is load_deg().
struct MotorParams {
  std::string name = "axis";
  double driver_speed_deg_s = 90;  // slew limit of the driver's own loop
  double backlash_deg = 0.01;      // dead band between shaft and load
  double encoder_deg = 0.001;      // one encoder count (360000 counts per turn, the protocol's mdeg)
  double min_deg = -185;           // mechanical end stops (rig frame)
  double max_deg = 185;
  double limit_min_deg = -184;  // hardware end-of-travel switches (rig frame)
  double limit_max_deg = 184;
  double power_on_deg = 7.3;   // where the load is at power-on (rig frame), unknown to the firmware
  double home_switch_deg = 0;  // switch edge (rig frame)
  int home_direction = -1;     // the switch is active at and beyond the edge in this direction
};

class SimMotor {
 public:
  explicit SimMotor(MotorParams params = {});

  // The driver's new setpoint, raw degrees. Clears a latched stall flag that has been read.
  void SetSetpoint(double raw_deg);
  void Step(double dt_s);

  // The encoder reading in raw degrees, quantised to encoder_deg.
  double encoder_raw_deg() const;
  int32_t encoder_raw_mdeg() const;
  bool home_switch() const;
  bool limit_switch() const;
  // Stall flag as the driver reports it: latched at a stall until read and followed by a new setpoint.
  bool ReadStallFlag();
  bool stalled() const { return stall_flag_; }
  bool moving() const { return shaft_abs_deg_ != setpoint_abs_deg_ && !blocked_; }
  double load_deg() const { return load_abs_deg_; }
  double shaft_deg() const { return shaft_abs_deg_; }
  const MotorParams& params() const { return params_; }
  uint64_t setpoint_changes() const { return setpoint_changes_; }

  // Fault injection: an obstruction at load angle deg (rig frame); the load cannot pass it.
  void InjectStallAt(double deg) {
    stall_at_deg_ = deg;
    stall_armed_ = true;
    load_side_ = 0;
  }

 private:
  MotorParams params_;
  double shaft_abs_deg_;
  double load_abs_deg_;
  double zero_abs_deg_;  // rig-frame angle of raw 0
  double setpoint_abs_deg_;
  bool stall_flag_ = false;
  bool stall_flag_read_ = false;
  bool blocked_ = false;  // pressed against the obstruction with the setpoint beyond it
  bool stall_armed_ = false;
  double stall_at_deg_ = 0;
  int load_side_ = 0;  // which side of the obstruction the load is on (+1 above, -1 below)
  uint64_t setpoint_changes_ = 0;
};

// ---------------------------------------------------------------------------------------------------------
// Quartz-tungsten-halogen lamp behind a shutter. Relative spectral power: Planck's law at the filament's
// colour temperature, normalised to 1 at 560 nm when warm. After switch-on, output rises as
// 1 - exp(-t / warmup_tau_s) while the colour temperature climbs from cct_cold_k to cct_k with the same time
// constant; a warm lamp drifts slowly (drift_per_hour, relative). A failed lamp gives no light.
struct LampParams {
  double cct_k = 3000;
  double cct_cold_k = 2700;
  double warmup_tau_s = 10;        // 0.25 % short of full output at the firmware's 60 s "ready"
  double drift_per_hour = -0.002;  // -0.2 %/h, as a QTH lamp ages
  double fail_at_s = kNever;       // fault injection: simulated time of a filament failure
};

class SimLamp {
 public:
  explicit SimLamp(LampParams params = {}) : params_(params) {}
  void SetOn(bool on);
  void SetShutterOpen(bool open) { shutter_open_ = open; }
  void Step(double dt_s);

  bool on() const { return on_; }
  bool shutter_open() const { return shutter_open_; }
  bool failed() const { return failed_; }
  double on_time_s() const { return on_time_s_; }
  // Relative spectral power reaching the sample at lambda_nm: 0 with the shutter closed or the lamp off.
  double Output(double lambda_nm) const;
  // The same, for a warm, fresh lamp (the normalisation of the measurement model).
  static double WarmShape(double lambda_nm, double cct_k);
  double current_cct_k() const;
  const LampParams& params() const { return params_; }

 private:
  LampParams params_;
  bool on_ = false;
  bool shutter_open_ = false;
  bool failed_ = false;
  double on_time_s_ = 0;  // since the last switch-on
  double now_s_ = 0;
};

// ---------------------------------------------------------------------------------------------------------
// Temperature of the rig's housing (spectrometer bench), a first-order system heated by the lamp:
// dT/dt = (T_eq - T) / tau, T_eq = ambient (+ lamp_heating_c when the lamp is on). An injected fan failure
// at overtemp_at_s adds fan_fail_heating_c and shortens tau, so the housing crosses the limit soon after.
struct ThermalParams {
  double ambient_c = 23;
  double lamp_heating_c = 9;
  double tau_s = 600;
  double fan_fail_heating_c = 60;
  double fan_fail_tau_s = 30;
  double overtemp_at_s = kNever;  // fault injection
};

class SimThermal {
 public:
  explicit SimThermal(ThermalParams params = {}) : params_(params), temperature_c_(params.ambient_c) {}
  void Step(double dt_s, bool lamp_on);
  double temperature_c() const { return temperature_c_; }
  bool fan_failed() const { return now_s_ >= params_.overtemp_at_s; }
  const ThermalParams& params() const { return params_; }

 private:
  ThermalParams params_;
  double temperature_c_;
  double now_s_ = 0;
};

}  // namespace nacre::sim
