#include "sim/devices.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"

namespace nacre::sim {

// ---------------------------------------------------------------------------------------------------------
// SimMotor

SimMotor::SimMotor(MotorParams params)
    : params_(std::move(params)),
      shaft_abs_deg_(params_.power_on_deg),
      load_abs_deg_(params_.power_on_deg),
      zero_abs_deg_(params_.power_on_deg),
      setpoint_abs_deg_(params_.power_on_deg) {
  NACRE_CHECK(params_.driver_speed_deg_s > 0 && params_.encoder_deg > 0);
}

void SimMotor::SetSetpoint(double raw_deg) {
  const double abs_deg = raw_deg + zero_abs_deg_;
  if (abs_deg == setpoint_abs_deg_) return;
  setpoint_abs_deg_ = abs_deg;
  ++setpoint_changes_;
  if (stall_flag_ && stall_flag_read_) {
    stall_flag_ = false;
    stall_flag_read_ = false;
  }
  blocked_ = false;
}

bool SimMotor::ReadStallFlag() {
  if (stall_flag_) stall_flag_read_ = true;
  return stall_flag_;
}

double SimMotor::encoder_raw_deg() const {
  return std::round((shaft_abs_deg_ - zero_abs_deg_) / params_.encoder_deg) * params_.encoder_deg;
}

int32_t SimMotor::encoder_raw_mdeg() const {
  return static_cast<int32_t>(std::lround(encoder_raw_deg() * 1000.0));
}

bool SimMotor::home_switch() const {
  return params_.home_direction < 0 ? load_abs_deg_ <= params_.home_switch_deg
                                    : load_abs_deg_ >= params_.home_switch_deg;
}

bool SimMotor::limit_switch() const {
  return load_abs_deg_ <= params_.limit_min_deg || load_abs_deg_ >= params_.limit_max_deg;
}

void SimMotor::Step(double dt_s) {
  NACRE_CHECK_GE(dt_s, 0);
  if (blocked_) return;
  const double max_step = params_.driver_speed_deg_s * dt_s;
  const double d = setpoint_abs_deg_ - shaft_abs_deg_;
  if (d == 0) return;
  double x_new = std::abs(d) <= max_step ? setpoint_abs_deg_ : shaft_abs_deg_ + std::copysign(max_step, d);
  x_new = std::clamp(x_new, params_.min_deg, params_.max_deg);  // mechanical end stops
  // The load follows the shaft through the gear's dead band.
  const double half_b = 0.5 * params_.backlash_deg;
  double load = load_abs_deg_;
  if (x_new - load > half_b) load = x_new - half_b;
  if (load - x_new > half_b) load = x_new + half_b;
  if (stall_armed_ && load != load_abs_deg_) {
    // The load may not pass the obstruction: it stays on the side it came from.
    const double side_new = load - stall_at_deg_;
    if (load_side_ == 0) load_side_ = load_abs_deg_ >= stall_at_deg_ ? 1 : -1;
    if (side_new * load_side_ <= 0) {
      // Reached or crossed it: the load stops there, the shaft with it; the driver flags the stall.
      x_new += stall_at_deg_ - load;
      load = stall_at_deg_;
      stall_flag_ = true;
      stall_flag_read_ = false;
      blocked_ = true;
    }
  }
  shaft_abs_deg_ = x_new;
  load_abs_deg_ = load;
}

// ---------------------------------------------------------------------------------------------------------
// SimLamp

void SimLamp::SetOn(bool on) {
  if (on && !on_) on_time_s_ = 0;
  on_ = on;
}

void SimLamp::Step(double dt_s) {
  now_s_ += dt_s;
  if (on_) on_time_s_ += dt_s;
  if (now_s_ >= params_.fail_at_s) failed_ = true;
}

double SimLamp::WarmShape(double lambda_nm, double cct_k) {
  // Planck's law B(lambda, T) ∝ lambda^-5 / (exp(c2 / (lambda T)) - 1), c2 = 1.438777e-2 m K (CODATA 2018),
  // normalised to 1 at 560 nm.
  constexpr double kC2NmK = 1.438777e7;
  auto planck = [&](double nm) { return std::pow(nm, -5.0) / std::expm1(kC2NmK / (nm * cct_k)); };
  return planck(lambda_nm) / planck(560.0);
}

double SimLamp::current_cct_k() const {
  const double e = std::exp(-on_time_s_ / params_.warmup_tau_s);
  return params_.cct_k - (params_.cct_k - params_.cct_cold_k) * e;
}

double SimLamp::Output(double lambda_nm) const {
  if (!on_ || failed_ || !shutter_open_) return 0;
  const double warm = -std::expm1(-on_time_s_ / params_.warmup_tau_s);
  const double drift = 1 + params_.drift_per_hour * on_time_s_ / 3600.0;
  // The spectral shape at the current colour temperature (1 at 560 nm); the amplitude is warm * drift.
  return warm * drift * WarmShape(lambda_nm, current_cct_k());
}

// ---------------------------------------------------------------------------------------------------------
// SimThermal

void SimThermal::Step(double dt_s, bool lamp_on) {
  now_s_ += dt_s;
  double t_eq = params_.ambient_c + (lamp_on ? params_.lamp_heating_c : 0.0);
  double tau = params_.tau_s;
  if (fan_failed()) {
    t_eq += params_.fan_fail_heating_c;
    tau = params_.fan_fail_tau_s;
  }
  // Exact solution of the first-order system over dt.
  temperature_c_ = t_eq + (temperature_c_ - t_eq) * std::exp(-dt_s / tau);
}

}  // namespace nacre::sim
