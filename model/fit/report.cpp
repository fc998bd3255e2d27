// FitReportJson and FitReportText (declared in fitter.h): the --report file and the stdout summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/fit/fitter.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;

// JSON has no NaN: unavailable numbers are written as null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Fmt(const char* format, double v) {
  if (std::isnan(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::string FitReportJson(const FitReport& r) {
  json doc;
  doc["schema"] = "nacre.fit-report/1";
  doc["space"] = ToString(r.space);
  doc["loss"] = {{"kind", ToString(r.loss)}, {"scale", r.loss_scale}};
  json params = json::array();
  for (const FittedParameter& p : r.parameters) {
    params.push_back({{"path", p.path},
                      {"start", p.start},
                      {"value", p.value},
                      {"uncertainty", Number(p.uncertainty)},
                      {"scaled_uncertainty", Number(p.scaled_uncertainty)},
                      {"lower", Number(p.lower)},
                      {"upper", Number(p.upper)},
                      {"at_bound", p.at_bound},
                      {"identifiable", p.identifiable},
                      {"note", p.note}});
  }
  doc["parameters"] = params;
  json corr = json::array();
  for (const auto& row : r.correlation) {
    json jr = json::array();
    for (double v : row) jr.push_back(Number(v));
    corr.push_back(jr);
  }
  doc["covariance"] = {{"ok", r.covariance_ok}, {"message", r.covariance_message}, {"correlation", corr}};
  json sv = json::array();
  for (double v : r.singular_values) sv.push_back(v);
  doc["jacobian"] = {{"singular_values_scaled", sv}, {"rank", r.jacobian_rank}};
  doc["totals"] = {{"samples", r.geometries.size()},
                   {"mean_delta_e00", Number(r.mean_delta_e00)},
                   {"max_delta_e00", Number(r.max_delta_e00)},
                   {"chi2", r.chi2},
                   {"dof", r.dof},
                   {"reduced_chi2", Number(r.reduced_chi2)},
                   {"rms_normalized_residual", r.rms_normalized},
                   {"fit_chi2", r.fit_chi2},
                   {"fit_dof", r.fit_dof},
                   {"cost", r.cost}};
  json wl = json::array();
  for (double v : r.wavelengths_nm) wl.push_back(v);
  doc["wavelengths_nm"] = wl;
  json geos = json::array();
  for (const GeometryResidual& g : r.geometries) {
    json z = json::array();
    for (double v : g.normalized) z.push_back(v);
    geos.push_back({{"theta_i", g.geometry.in.theta_deg},
                    {"phi_i", g.geometry.in.phi_deg},
                    {"theta_o", g.geometry.out.theta_deg},
                    {"phi_o", g.geometry.out.phi_deg},
                    {"lab_measured", {Number(g.measured.L), Number(g.measured.a), Number(g.measured.b)}},
                    {"lab_model", {Number(g.model.L), Number(g.model.a), Number(g.model.b)}},
                    {"delta_e00", Number(g.delta_e00)},
                    {"chi2", g.chi2},
                    {"rms_normalized_residual", g.rms_normalized},
                    {"max_abs_normalized_residual", g.max_abs_normalized},
                    {"robust_weight", g.robust_weight},
                    {"normalized_residuals", z}});
  }
  doc["geometries"] = geos;
  json starts = json::array();
  for (const StartResult& s : r.starts) {
    starts.push_back({{"from_screen", s.from_screen},
                      {"after_refresh", s.after_refresh},
                      {"start", s.start},
                      {"solution", s.solution},
                      {"initial_cost", Number(s.initial_cost)},
                      {"final_cost", Number(s.final_cost)},
                      {"iterations", s.iterations},
                      {"ceres_residual_evaluations", s.residual_evaluations},
                      {"ceres_jacobian_evaluations", s.jacobian_evaluations},
                      {"line_search_steps", s.line_search_steps}});
  }
  doc["solver"] = {{"screen_points", r.screen_points},
                   {"starts", starts},
                   {"best_start", r.best_start},
                   {"iterations", r.iterations},
                   {"model_evaluations", r.model_evaluations},
                   {"seconds", r.seconds},
                   {"converged", r.converged},
                   {"termination", r.termination},
                   {"model_refreshes", r.model_refreshes},
                   {"discretisation_settled", r.discretisation_settled},
                   {"refresh_message", r.refresh_message}};
  return doc.dump(2) + "\n";
}

std::string FitReportText(const FitReport& r) {
  std::ostringstream os;
  os << "fit (" << ToString(r.space) << ", loss " << ToString(r.loss) << " scale " << r.loss_scale
     << "): " << r.geometries.size() << " samples, " << r.parameters.size() << " free parameters\n";
  size_t width = 4;
  for (const FittedParameter& p : r.parameters) width = std::max(width, p.path.size());
  // Both uncertainties, labelled: from the samples' stated u alone, and that times the Birge ratio
  // sqrt(chi^2/dof) when it exceeds 1, the one to quote when the residuals are larger than the stated u
  // (a model error, or an underestimated u): otherwise the first one claims a precision the fit lacks.
  const double birge = std::isfinite(r.reduced_chi2) ? std::sqrt(std::max(0.0, r.reduced_chi2)) : NAN;
  const bool scaled = birge > 1;
  os << "  value ± u from the samples' stated u";
  if (scaled) {
    os << " [± u × Birge ratio " << Fmt("%.3g", birge) << " = sqrt(chi2/dof " << Fmt("%.3g", r.reduced_chi2)
       << "): the residuals exceed the stated u, so quote the scaled one]";
  } else if (std::isfinite(birge)) {
    os << " (chi2/dof " << Fmt("%.3g", r.reduced_chi2) << " <= 1: no scaling)";
  }
  os << "\n";
  for (const FittedParameter& p : r.parameters) {
    os << "  " << p.path << std::string(width - p.path.size(), ' ') << "  " << Fmt("%.6g", p.value) << " ± "
       << Fmt("%.2g", p.uncertainty);
    if (scaled) os << " [± " << Fmt("%.2g", p.scaled_uncertainty) << "]";
    os << "  (start " << Fmt("%.6g", p.start) << ")";
    if (!p.note.empty()) os << "  [" << (p.identifiable ? "" : "NOT IDENTIFIABLE: ") << p.note << "]";
    os << "\n";
  }
  const size_t np = r.parameters.size();
  for (size_t i = 0; i < np; ++i) {
    for (size_t j = i + 1; j < np; ++j) {
      if (std::abs(r.correlation[i][j]) > 0.95) {
        os << "  strongly correlated: " << r.parameters[i].path << " / " << r.parameters[j].path
           << " r = " << Fmt("%.3f", r.correlation[i][j]) << "\n";
      }
    }
  }
  os << "  covariance: " << r.covariance_message << "\n";
  os << "  per geometry (theta_i phi_i theta_o phi_o): measured L* a* b* | fitted L* a* b* | ΔE00 | RMS (f - "
        "f_meas)/u"
        " | loss weight\n";
  for (const GeometryResidual& g : r.geometries) {
    os << "   " << Fmt("%5.1f", g.geometry.in.theta_deg) << " " << Fmt("%5.1f", g.geometry.in.phi_deg) << " "
       << Fmt("%5.1f", g.geometry.out.theta_deg) << " " << Fmt("%5.1f", g.geometry.out.phi_deg) << " | "
       << Fmt("%7.2f", g.measured.L) << " " << Fmt("%6.2f", g.measured.a) << " " << Fmt("%6.2f", g.measured.b)
       << " | " << Fmt("%7.2f", g.model.L) << " " << Fmt("%6.2f", g.model.a) << " " << Fmt("%6.2f", g.model.b)
       << " | " << Fmt("%5.2f", g.delta_e00) << " | " << Fmt("%7.2f", g.rms_normalized) << " | "
       << Fmt("%.2f", g.robust_weight) << "\n";
  }
  os << "  mean ΔE00 " << Fmt("%.3f", r.mean_delta_e00) << ", max ΔE00 " << Fmt("%.3f", r.max_delta_e00)
     << "; chi2 " << Fmt("%.4g", r.chi2) << " / dof " << r.dof << " = " << Fmt("%.3f", r.reduced_chi2)
     << "; RMS (f - f_meas)/u " << Fmt("%.3f", r.rms_normalized) << "\n";
  int down = 0;
  for (const GeometryResidual& g : r.geometries) down += g.robust_weight < 0.999 ? 1 : 0;
  if (down > 0) os << "  " << down << " geometries downweighted by the robust loss\n";
  os << "  " << r.starts.size() << " local solve(s) after screening " << r.screen_points << " points; "
     << r.iterations << " iterations, " << r.model_evaluations << " model evaluations, "
     << Fmt("%.3f", r.seconds) << " s; " << (r.converged ? "converged" : "NOT converged") << ": "
     << r.termination << "\n";
  if (r.model_refreshes > 0) {
    os << "  model rebuilt at the solution " << r.model_refreshes
       << " time(s) (its grid or Fourier orders had "
       << "changed there) and solved again from it\n";
  }
  if (!r.discretisation_settled) os << "  WARNING: " << r.refresh_message << "\n";
  return os.str();
}

}  // namespace nacre
