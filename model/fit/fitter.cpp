#include "model/fit/fitter.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "model/spectra/color_difference.h"
#include "model/spectra/colorimetry.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Prediction {
  Status status;
  std::vector<double> f;  // samples x wavelengths
};

// What the residuals of one sample need beyond the sample itself.
struct SampleExtra {
  Lab lab;                 // of R = pi f_meas (NaN when the grid has no colorimetry)
  Eigen::Matrix3d whiten;  // L^-1 with L L^T the covariance of lab (kLab only)
};

// Radical inverse of k in base b: the Halton sequence's coordinate.
double RadicalInverse(unsigned long k, unsigned long b) {
  double inv = 1.0 / static_cast<double>(b), f = inv, r = 0;
  while (k > 0) {
    r += f * static_cast<double>(k % b);
    k /= b;
    f *= inv;
  }
  return r;
}

std::vector<unsigned long> Primes(size_t n) {
  std::vector<unsigned long> p;
  for (unsigned long c = 2; p.size() < n; ++c) {
    bool prime = true;
    for (unsigned long q : p) {
      if (q * q > c) break;
      if (c % q == 0) {
        prime = false;
        break;
      }
    }
    if (prime) p.push_back(c);
  }
  return p;
}

// d f(t) / dt of CIELAB's f (CIE 15:2004 eq. 8.3, the exact constants as XyzToLab uses).
double LabFPrime(double t) {
  constexpr double kDelta = 6.0 / 29.0;
  return t > kDelta * kDelta * kDelta ? (1.0 / 3.0) * std::pow(t, -2.0 / 3.0) : 841.0 / 108.0;
}

}  // namespace

const char* ToString(FitSpace space) { return space == FitSpace::kLab ? "lab" : "spectral"; }
StatusOr<FitSpace> FitSpaceFromString(const std::string& text) {
  if (text == "spectral") return FitSpace::kSpectral;
  if (text == "lab") return FitSpace::kLab;
  return Status::Error("\"" + text + "\" is not a fitting space; expected spectral or lab");
}
const char* ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}
StatusOr<RobustLoss> RobustLossFromString(const std::string& text) {
  if (text == "none") return RobustLoss::kNone;
  if (text == "huber") return RobustLoss::kHuber;
  if (text == "cauchy") return RobustLoss::kCauchy;
  return Status::Error("\"" + text + "\" is not a loss; expected huber, cauchy or none");
}
const char* ToString(Differences d) { return d == Differences::kForward ? "forward" : "central"; }
StatusOr<Differences> DifferencesFromString(const std::string& text) {
  if (text == "forward") return Differences::kForward;
  if (text == "central") return Differences::kCentral;
  return Status::Error("\"" + text + "\" is not a difference scheme; expected central or forward");
}

std::vector<double> FitReport::values() const {
  std::vector<double> v;
  for (const FittedParameter& p : parameters) v.push_back(p.value);
  return v;
}

struct Fitter::Impl {
  json doc;
  std::vector<json::json_pointer> pointers;
  std::vector<FreeParameter> params;
  // The solver works on y = x / scale (every y of order 1), so that steps, the trust region and the
  // covariance's rank test do not depend on the parameters' units.
  std::vector<double> scale, ylower, yupper;
  ModelFactory factory;
  FitOptions options;
  SampleSet set;
  std::vector<SampleExtra> extra;
  std::vector<SpectralBrdf::Query> queries;
  std::optional<Colorimetry> colorimetry;
  std::vector<double> values;  // x
  long evaluations = 0;
  std::vector<std::pair<std::string, bool>> terminations;  // of the local solves of the current fit
  std::deque<std::pair<std::vector<double>, std::shared_ptr<const Prediction>>> cache;
  // FitOptions::refresh in the current fit: solves added, whether it settled, and why not.
  int refreshes = 0;
  bool settled = true;
  std::string refresh_message;

  size_t p() const { return params.size(); }
  size_t nw() const { return set.wavelengths_nm.size(); }
  int ResidualsPerSample() const { return options.space == FitSpace::kLab ? 3 : static_cast<int>(nw()); }

  std::vector<double> ToY(const std::vector<double>& x) const {
    std::vector<double> y(x.size());
    for (size_t j = 0; j < x.size(); ++j) y[j] = x[j] / scale[j];
    return y;
  }
  std::vector<double> ToX(const double* y) const {
    std::vector<double> x(p());
    for (size_t j = 0; j < p(); ++j) x[j] = y[j] * scale[j];
    return x;
  }

  // The start document with parameter values x written in, and the composition it describes.
  json DocAt(const std::vector<double>& x) const {
    json d = doc;
    for (size_t j = 0; j < p(); ++j) d[pointers[j]] = x[j];
    return d;
  }
  StatusOr<Paint> PaintAt(const std::vector<double>& x) const { return ParsePaint(DocAt(x).dump()); }

  Status ComputePrediction(const std::vector<double>& x, std::vector<double>* f) {
    NACRE_ASSIGN_OR_RETURN(auto paint, PaintAt(x));
    NACRE_ASSIGN_OR_RETURN(auto model, factory(paint));
    std::shared_ptr<const SpectralBrdf> inner(std::move(model));
    auto through_aperture = std::make_shared<const ApertureAveragedBrdf>(inner, options.aperture);
    // The instrument's values are band means of its pixels when the samples say so: the model is
    // averaged over the same bands (a pearl's minimum reads 5 % higher over 10 nm than at its centre).
    std::shared_ptr<const SpectralBrdf> seen = through_aperture;
    if (set.metadata.bands)
      seen =
          std::make_shared<const BandAveragedBrdf>(through_aperture, set.wavelengths_nm, *set.metadata.bands);
    const std::vector<double>& mw = seen->wavelengths_nm();
    const size_t nm = mw.size(), ns = queries.size();
    std::vector<double> fm(ns * nm);
    if (ns > 0) seen->EvalBatch(queries, fm, {});
    if (mw == set.wavelengths_nm) {
      *f = std::move(fm);
    } else {
      f->assign(ns * nw(), 0);
      for (size_t s = 0; s < ns; ++s) {
        const std::vector<double> row(fm.begin() + static_cast<long>(s * nm),
                                      fm.begin() + static_cast<long>((s + 1) * nm));
        const std::vector<double> r = Resample(mw, row, set.wavelengths_nm);
        std::copy(r.begin(), r.end(), f->begin() + static_cast<long>(s * nw()));
      }
    }
    for (double v : *f) {
      if (!std::isfinite(v)) return Status::Error("the model returned a non-finite BRDF value");
    }
    return Status::Ok();
  }

  // The prediction at y, from a small cache: Ceres evaluates every residual block at the same point
  // (and our finite differences perturb it the same way for every block), so one model evaluation
  // serves all samples.
  std::shared_ptr<const Prediction> Predict(const double* y) {
    for (const auto& [key, pred] : cache) {
      if (std::equal(key.begin(), key.end(), y)) return pred;
    }
    auto pred = std::make_shared<Prediction>();
    ++evaluations;
    pred->status = ComputePrediction(ToX(y), &pred->f);
    cache.emplace_front(std::vector<double>(y, y + p()), pred);
    while (cache.size() > 2 * p() + 3) cache.pop_back();
    return pred;
  }

  void SampleResiduals(const Prediction& pred, size_t s, double* r) const {
    const BrdfSample& m = set.samples[s];
    const double* f = pred.f.data() + s * nw();
    if (options.space == FitSpace::kSpectral) {
      for (size_t l = 0; l < nw(); ++l) r[l] = (f[l] - m.f[l]) / m.u[l];
      return;
    }
    const Lab lab = ModelLab(f);
    const Eigen::Vector3d d(lab.L - extra[s].lab.L, lab.a - extra[s].lab.a, lab.b - extra[s].lab.b);
    const Eigen::Vector3d w = extra[s].whiten * d;
    for (int k = 0; k < 3; ++k) r[k] = w[k];
  }

  // |r_s|^2, what the robust loss acts on.
  double SquaredNorm(const Prediction& pred, size_t s) const {
    std::vector<double> r(static_cast<size_t>(ResidualsPerSample()));
    SampleResiduals(pred, s, r.data());
    double sq = 0;
    for (double v : r) sq += v * v;
    return sq;
  }

  Lab ModelLab(const double* f) const {
    std::vector<double> R(f, f + nw());
    for (double& v : R) v *= kPi;
    return XyzToLab(colorimetry->ToXyz(R), colorimetry->white());
  }

  double LossA() const { return options.loss_scale * std::sqrt(static_cast<double>(ResidualsPerSample())); }
  ceres::LossFunction* MakeLoss() const {
    switch (options.loss) {
      case RobustLoss::kNone:
        return nullptr;
      case RobustLoss::kHuber:
        return new ceres::HuberLoss(LossA());
      case RobustLoss::kCauchy:
        return new ceres::CauchyLoss(LossA());
    }
    return nullptr;
  }
  // rho(s) and rho'(s) of the loss for a block's squared norm s.
  std::pair<double, double> Rho(double s) const {
    std::unique_ptr<ceres::LossFunction> loss(MakeLoss());
    if (!loss) return {s, 1.0};
    double rho[3];
    loss->Evaluate(s, rho);
    return {rho[0], rho[1]};
  }

  // One residual block: residuals at y and, when asked, their Jacobian by finite differences that stay
  // inside the bounds (one-sided next to a bound).
  bool EvaluateBlock(size_t s, const double* y, double* r, double* jac) {
    auto base = Predict(y);
    if (!base->status.ok()) return false;
    SampleResiduals(*base, s, r);
    if (jac == nullptr) return true;
    const int n = ResidualsPerSample();
    const size_t np = p();
    std::vector<double> yp(y, y + np), ra(static_cast<size_t>(n)), rb(static_cast<size_t>(n));
    for (size_t j = 0; j < np; ++j) {
      const double h = options.relative_step * std::max(std::abs(y[j]), 1.0);
      double a = y[j], b = y[j];
      if (options.differences == Differences::kCentral) {
        a = y[j] - h;
        b = y[j] + h;
        if (b > yupper[j]) b = y[j];
        if (a < ylower[j]) a = y[j];
        if (a == y[j] && b == y[j]) b = std::min(y[j] + h, yupper[j]);
      } else {
        b = y[j] + h;
        if (b > yupper[j]) {
          b = y[j];
          a = y[j] - h;
        }
      }
      const auto eval = [&](double v, std::vector<double>* out) {
        if (v == y[j]) {
          std::copy(r, r + n, out->begin());
          return true;
        }
        yp[j] = v;
        auto pred = Predict(yp.data());
        yp[j] = y[j];
        if (!pred->status.ok()) return false;
        SampleResiduals(*pred, s, out->data());
        return true;
      };
      bool ok_a = eval(a, &ra), ok_b = eval(b, &rb);
      // An infeasible neighbour (a composition that does not validate): fall back to the other side —
      // for a forward difference, a backward one (else the column would be zero and the parameter look
      // unconstrained).
      if (ok_a && !ok_b && options.differences == Differences::kForward && a == y[j] &&
          y[j] - h >= ylower[j]) {
        b = y[j];
        std::copy(r, r + n, rb.begin());
        ok_b = true;
        ok_a = eval(a = y[j] - h, &ra);
        if (!ok_a) return false;
      }
      if (!ok_a && ok_b) ok_a = eval(a = y[j], &ra);
      if (ok_a && !ok_b) ok_b = eval(b = y[j], &rb);
      if (!ok_a || !ok_b || !(b > a)) {
        if (!ok_a || !ok_b) return false;
        for (int i = 0; i < n; ++i) jac[static_cast<size_t>(i) * np + j] = 0;
        continue;
      }
      for (int i = 0; i < n; ++i)
        jac[static_cast<size_t>(i) * np + j] =
            (rb[static_cast<size_t>(i)] - ra[static_cast<size_t>(i)]) / (b - a);
    }
    return true;
  }

  // The objective 1/2 sum rho(|r_s|^2) at y; +inf where the model cannot be evaluated.
  double Cost(const double* y) {
    auto pred = Predict(y);
    if (!pred->status.ok()) return kInf;
    double c = 0;
    for (size_t s = 0; s < set.samples.size(); ++s) c += 0.5 * Rho(SquaredNorm(*pred, s)).first;
    return c;
  }

  class SampleCost;
  void AddBlocks(ceres::Problem* problem, double* y);
  StartResult Solve(const std::vector<double>& y0, bool from_screen);
  void SetSolution(const std::vector<double>& x);
  void FollowDiscretisation(std::vector<StartResult>* results, int* best);
  Status PrepareExtra(size_t s);
  StatusOr<FitReport> Report(const std::vector<StartResult>& starts, int best, int screen_points,
                             std::chrono::steady_clock::time_point t0, long evaluations_before);
  // Report's stages, in order.
  FitReport ReportSolves(const std::vector<StartResult>& starts, int best, int screen_points) const;
  void ReportResiduals(const Prediction& pred, FitReport* rep) const;
  GeometryResidual ReportGeometry(const Prediction& pred, size_t s) const;
  Eigen::MatrixXd ScaledJacobian(ceres::Problem* problem);
  std::vector<double> NullSpaceShares(const Eigen::MatrixXd& J, FitReport* rep) const;
  Eigen::MatrixXd ParameterCovariance(ceres::Problem* problem, double* y, FitReport* rep);
  std::vector<std::vector<double>> Correlation(const Eigen::MatrixXd& cov, bool covariance_ok) const;
  FittedParameter ReportParameter(size_t i, const Eigen::MatrixXd& cov, bool covariance_ok, double birge,
                                  double null_part) const;
};

class Fitter::Impl::SampleCost final : public ceres::CostFunction {
 public:
  SampleCost(Impl* impl, size_t s, int residuals, int parameters) : impl_(impl), s_(s) {
    set_num_residuals(residuals);
    mutable_parameter_block_sizes()->push_back(parameters);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    return impl_->EvaluateBlock(s_, parameters[0], residuals, jacobians != nullptr ? jacobians[0] : nullptr);
  }

 private:
  Impl* impl_;
  size_t s_;
};

void Fitter::Impl::AddBlocks(ceres::Problem* problem, double* y) {
  for (size_t s = 0; s < set.samples.size(); ++s) {
    problem->AddResidualBlock(new SampleCost(this, s, ResidualsPerSample(), static_cast<int>(p())),
                              MakeLoss(), y);
  }
  for (size_t j = 0; j < p(); ++j) {
    if (std::isfinite(ylower[j])) problem->SetParameterLowerBound(y, static_cast<int>(j), ylower[j]);
    if (std::isfinite(yupper[j])) problem->SetParameterUpperBound(y, static_cast<int>(j), yupper[j]);
  }
}

StartResult Fitter::Impl::Solve(const std::vector<double>& y0, bool from_screen) {
  StartResult result;
  result.start = ToX(y0.data());
  result.from_screen = from_screen;
  std::vector<double> y = y0;
  ceres::Problem problem;
  AddBlocks(&problem, y.data());
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  // With bounds, Ceres improves each trust-region step by a projected Armijo line search. Its default
  // cubic interpolation asks for the gradient at every trial step, i.e. a whole finite-difference
  // Jacobian (2p model evaluations) per trial; quadratic interpolation needs only the cost (one
  // evaluation). Measured in docs/benchmarks/fit.md ("Line search").
  so.line_search_interpolation_type = options.cubic_line_search ? ceres::CUBIC : ceres::QUADRATIC;
  so.max_num_line_search_step_size_iterations = std::max(1, options.line_search_steps);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  result.solution = ToX(y.data());
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.IsSolutionUsable() ? summary.final_cost : kInf;
  result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  result.residual_evaluations = summary.num_residual_evaluations;
  result.jacobian_evaluations = summary.num_jacobian_evaluations;
  result.line_search_steps = summary.num_line_search_steps;
  terminations.push_back({summary.message, summary.termination_type == ceres::CONVERGENCE});
  return result;
}

Status Fitter::Impl::PrepareExtra(size_t s) {
  const BrdfSample& m = set.samples[s];
  SampleExtra e;
  e.lab = {kNaN, kNaN, kNaN};
  e.whiten = Eigen::Matrix3d::Identity();
  if (colorimetry) {
    e.lab = ModelLab(m.f.data());
    // Covariance of the measured Lab from u (wavelengths independent), by linear propagation:
    // Sigma_XYZ = sum_l w_l w_l^T (pi u_l)^2, Sigma_Lab = J Sigma_XYZ J^T.
    Eigen::Matrix3d sxyz = Eigen::Matrix3d::Zero();
    for (size_t l = 0; l < nw(); ++l) {
      const Eigen::Vector3d w(colorimetry->weights(0)[l], colorimetry->weights(1)[l],
                              colorimetry->weights(2)[l]);
      const double ur = kPi * m.u[l];
      sxyz += w * w.transpose() * (ur * ur);
    }
    std::vector<double> R(m.f);
    for (double& v : R) v *= kPi;
    const Xyz xyz = colorimetry->ToXyz(R);
    const Xyz& n = colorimetry->white();
    const double fx = LabFPrime(xyz.X / n.X) / n.X, fy = LabFPrime(xyz.Y / n.Y) / n.Y,
                 fz = LabFPrime(xyz.Z / n.Z) / n.Z;
    Eigen::Matrix3d J;
    J << 0, 116 * fy, 0,         //
        500 * fx, -500 * fy, 0,  //
        0, 200 * fy, -200 * fz;
    Eigen::Matrix3d slab = J * sxyz * J.transpose();
    slab += Eigen::Matrix3d::Identity() * (1e-12 * std::max(slab.trace(), 1e-300));
    Eigen::LLT<Eigen::Matrix3d> llt(slab);
    if (llt.info() != Eigen::Success) {
      return Status::Error("sample " + std::to_string(s + 1) +
                           ": the CIELAB covariance from u is not positive definite");
    }
    e.whiten = llt.matrixL().solve(Eigen::Matrix3d::Identity());
  } else if (options.space == FitSpace::kLab) {
    return Status::Error("--space lab needs wavelengths inside 360-780 nm");
  }
  if (extra.size() <= s) extra.resize(s + 1);
  extra[s] = e;
  return Status::Ok();
}

// ---- The report: what the solves did, the residuals, then the Jacobian's rank and the covariance ----

StatusOr<FitReport> Fitter::Impl::Report(const std::vector<StartResult>& starts, int best, int screen_points,
                                         std::chrono::steady_clock::time_point t0, long evaluations_before) {
  FitReport rep = ReportSolves(starts, best, screen_points);
  std::vector<double> y = ToY(values);
  auto pred = Predict(y.data());
  if (!pred->status.ok()) return pred->status.WithContext("at the solution");
  ReportResiduals(*pred, &rep);
  const double birge = rep.fit_dof > 0 ? std::max(1.0, std::sqrt(rep.fit_chi2 / rep.fit_dof)) : kNaN;

  // The Jacobian and the covariance both come from one problem at the solution, with the loss's
  // reweighting, in scaled parameters.
  ceres::Problem problem;
  AddBlocks(&problem, y.data());
  const std::vector<double> null_part = NullSpaceShares(ScaledJacobian(&problem), &rep);
  const Eigen::MatrixXd cov = ParameterCovariance(&problem, y.data(), &rep);
  rep.correlation = Correlation(cov, rep.covariance_ok);
  for (size_t i = 0; i < p(); ++i) {
    rep.parameters.push_back(ReportParameter(i, cov, rep.covariance_ok, birge, null_part[i]));
  }
  rep.model_evaluations = evaluations - evaluations_before;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

// The options, what each local solve did, and the best one's termination.
FitReport Fitter::Impl::ReportSolves(const std::vector<StartResult>& starts, int best,
                                     int screen_points) const {
  FitReport rep;
  rep.space = options.space;
  rep.loss = options.loss;
  rep.loss_scale = options.loss_scale;
  rep.screen_points = screen_points;
  rep.starts = starts;
  rep.best_start = best;
  rep.wavelengths_nm = set.wavelengths_nm;
  for (const StartResult& s : starts) rep.iterations += s.iterations;
  rep.cost = starts[static_cast<size_t>(best)].final_cost;
  rep.termination = terminations[static_cast<size_t>(best)].first;
  rep.converged = terminations[static_cast<size_t>(best)].second;
  rep.model_refreshes = refreshes;
  rep.discretisation_settled = settled;
  rep.refresh_message = refresh_message;
  return rep;
}

// Residuals per geometry and their sums: the spectral chi2 (no loss) and the fitting space's (for the
// Birge ratio).
void Fitter::Impl::ReportResiduals(const Prediction& pred, FitReport* rep) const {
  double sum_de = 0;
  rep->max_delta_e00 = 0;
  for (size_t s = 0; s < set.samples.size(); ++s) {
    GeometryResidual g = ReportGeometry(pred, s);
    const double sq = SquaredNorm(pred, s);
    rep->fit_chi2 += sq;
    g.robust_weight = Rho(sq).second;
    rep->chi2 += g.chi2;
    sum_de += g.delta_e00;
    rep->max_delta_e00 = std::max(rep->max_delta_e00, g.delta_e00);
    rep->geometries.push_back(std::move(g));
  }
  const size_t ns = set.samples.size();
  rep->mean_delta_e00 = colorimetry ? sum_de / static_cast<double>(ns) : kNaN;
  if (!colorimetry) rep->max_delta_e00 = kNaN;
  rep->dof = static_cast<int>(ns * nw()) - static_cast<int>(p());
  rep->reduced_chi2 = rep->dof > 0 ? rep->chi2 / rep->dof : kNaN;
  rep->rms_normalized = std::sqrt(rep->chi2 / static_cast<double>(ns * nw()));
  rep->fit_dof = static_cast<int>(ns) * ResidualsPerSample() - static_cast<int>(p());
}

// Sample s's spectral residuals and colours; its robust weight is left to the caller, which has the
// fitting space's residuals.
GeometryResidual Fitter::Impl::ReportGeometry(const Prediction& pred, size_t s) const {
  const BrdfSample& m = set.samples[s];
  GeometryResidual g;
  g.geometry = m.geometry;
  const double* f = pred.f.data() + s * nw();
  for (size_t l = 0; l < nw(); ++l) {
    const double z = (f[l] - m.f[l]) / m.u[l];
    g.normalized.push_back(z);
    g.chi2 += z * z;
    g.max_abs_normalized = std::max(g.max_abs_normalized, std::abs(z));
  }
  g.rms_normalized = std::sqrt(g.chi2 / static_cast<double>(nw()));
  if (colorimetry) {
    g.measured = extra[s].lab;
    g.model = ModelLab(f);
    g.delta_e00 = DeltaE2000(g.measured, g.model);
  } else {
    g.measured = g.model = {kNaN, kNaN, kNaN};
    g.delta_e00 = kNaN;
  }
  return g;
}

// The problem's Jacobian, loss applied, as a dense matrix in scaled parameters (zero when it cannot be
// evaluated).
Eigen::MatrixXd Fitter::Impl::ScaledJacobian(ceres::Problem* problem) {
  const long rows = static_cast<long>(set.samples.size()) * ResidualsPerSample();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, static_cast<long>(p()));
  ceres::CRSMatrix crs;
  double cost = 0;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = true;
  if (problem->Evaluate(eo, &cost, nullptr, nullptr, &crs)) {
    for (int row = 0; row < crs.num_rows; ++row) {
      for (int k = crs.rows[static_cast<size_t>(row)]; k < crs.rows[static_cast<size_t>(row) + 1]; ++k) {
        J(row, crs.cols[static_cast<size_t>(k)]) = crs.values[static_cast<size_t>(k)];
      }
    }
  }
  return J;
}

// Fills the report's singular values and rank, and returns each parameter's share of the null space: the
// sum of its squared components over the right singular vectors below rank_tolerance of the largest.
std::vector<double> Fitter::Impl::NullSpaceShares(const Eigen::MatrixXd& J, FitReport* rep) const {
  const size_t np = p();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  const double smax = sv.size() > 0 ? sv[0] : 0;
  std::vector<double> null_part(np, 0);
  for (long k = 0; k < static_cast<long>(np); ++k) {
    const double sk = k < sv.size() ? sv[k] : 0;
    rep->singular_values.push_back(sk);
    if (sk > options.rank_tolerance * smax && smax > 0) {
      ++rep->jacobian_rank;
    } else {
      for (size_t j = 0; j < np; ++j) {
        const double v = k < svd.matrixV().cols() ? svd.matrixV()(static_cast<long>(j), k)
                                                  : (j == static_cast<size_t>(k) ? 1 : 0);
        null_part[j] += v * v;
      }
    }
  }
  return null_part;
}

// Covariance by Ceres: a pseudo-inverse (DENSE_SVD, null_space_rank = -1) that drops the directions
// whose eigenvalue of J^T J is below rank_tolerance^2 of the largest; those parameters are then flagged.
// In the parameters' units; NaN when Ceres cannot compute it. Needs the report's rank for its message.
Eigen::MatrixXd Fitter::Impl::ParameterCovariance(ceres::Problem* problem, double* y, FitReport* rep) {
  const size_t np = p();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(static_cast<long>(np), static_cast<long>(np), kNaN);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = options.rank_tolerance * options.rank_tolerance;
  co.apply_loss_function = true;
  co.num_threads = 1;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{y, y}};
  const size_t residuals = set.samples.size() * static_cast<size_t>(ResidualsPerSample());
  if (residuals >= 1 && covariance.Compute(blocks, problem)) {
    std::vector<double> c(np * np);
    if (covariance.GetCovarianceBlock(y, y, c.data())) {
      rep->covariance_ok = true;
      for (size_t i = 0; i < np; ++i)
        for (size_t j = 0; j < np; ++j)
          cov(static_cast<long>(i), static_cast<long>(j)) = c[i * np + j] * scale[i] * scale[j];
    }
  }
  rep->covariance_message = rep->covariance_ok
                                ? (rep->jacobian_rank < static_cast<int>(np)
                                       ? "pseudo-inverse: the Jacobian has rank " +
                                             std::to_string(rep->jacobian_rank) + " of " + std::to_string(np)
                                       : "full rank")
                                : "ceres::Covariance failed (Jacobian unavailable or rank deficient)";
  return cov;
}

std::vector<std::vector<double>> Fitter::Impl::Correlation(const Eigen::MatrixXd& cov,
                                                           bool covariance_ok) const {
  const size_t np = p();
  std::vector<std::vector<double>> correlation(np, std::vector<double>(np, kNaN));
  for (size_t i = 0; i < np; ++i) {
    for (size_t j = 0; j < np; ++j) {
      const double d = std::sqrt(cov(static_cast<long>(i), static_cast<long>(i)) *
                                 cov(static_cast<long>(j), static_cast<long>(j)));
      correlation[i][j] = covariance_ok && d > 0 ? cov(static_cast<long>(i), static_cast<long>(j)) / d : kNaN;
    }
  }
  return correlation;
}

// Parameter i's value, uncertainties, bounds and identifiability (docs/fit.md gives the criterion).
FittedParameter Fitter::Impl::ReportParameter(size_t i, const Eigen::MatrixXd& cov, bool covariance_ok,
                                              double birge, double null_part) const {
  const std::vector<double>& x = values;
  FittedParameter fp;
  const FreeParameter& fr = params[i];
  fp.path = fr.path;
  fp.start = fr.start;
  fp.value = x[i];
  fp.lower = fr.lower;
  fp.upper = fr.upper;
  const double var = cov(static_cast<long>(i), static_cast<long>(i));
  fp.uncertainty = covariance_ok && var >= 0 ? std::sqrt(var) : kNaN;
  fp.scaled_uncertainty = fp.uncertainty * birge;
  const double tol = 1e-9 * std::max(1.0, std::abs(x[i]));
  const bool at_lower = std::abs(x[i] - fr.lower) <= tol, at_upper = std::abs(x[i] - fr.upper) <= tol;
  fp.at_bound = at_lower || at_upper;
  const double typical = std::max({std::abs(x[i]), std::abs(fr.start), std::abs(scale[i])});
  if (null_part > 0.1) {
    fp.identifiable = false;
    fp.note = "in the Jacobian's null space (" +
              std::to_string(static_cast<int>(std::lround(100 * null_part))) +
              "% of it): the data do not constrain it";
  } else if (!covariance_ok) {
    fp.identifiable = false;
    fp.note = "no covariance";
  } else if (fp.uncertainty > options.unidentifiable_relative_u * typical) {
    fp.identifiable = false;
    fp.note = "uncertainty larger than " +
              std::to_string(static_cast<int>(100 * options.unidentifiable_relative_u)) + "% of its size";
  }
  if (fp.at_bound) {
    fp.note += std::string(fp.note.empty() ? "" : "; ") + "at its " + (at_lower ? "lower" : "upper") +
               " bound (the uncertainty is a linearisation there)";
  }
  return fp;
}

Fitter::Fitter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Fitter::~Fitter() = default;

StatusOr<std::unique_ptr<Fitter>> Fitter::Create(std::string paint_json,
                                                 std::vector<FreeParameter> parameters, ModelFactory factory,
                                                 FitOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->doc = json::parse(paint_json, nullptr, /*allow_exceptions=*/false);
  if (impl->doc.is_discarded()) return Status::Error("the start composition is not valid JSON");
  if (parameters.empty()) return Status::Error("no free parameters");
  if (!factory) return Status::Error("no model factory");
  if (!(options.loss_scale > 0)) return Status::Error("loss scale must be > 0");
  if (options.starts < 1) return Status::Error("starts must be >= 1");
  if (!(options.relative_step > 0 && options.relative_step < 0.1)) {
    return Status::Error("relative_step must be in (0, 0.1)");
  }
  for (const FreeParameter& fp : parameters) {
    NACRE_ASSIGN_OR_RETURN(auto steps, ParseParameterPath(fp.path));
    json::json_pointer ptr(ToJsonPointer(steps));
    if (!impl->doc.contains(ptr) || !impl->doc.at(ptr).is_number()) {
      return Status::Error("\"" + fp.path + "\" is not a number in the composition");
    }
    if (!(fp.lower < fp.upper) || fp.start < fp.lower || fp.start > fp.upper) {
      return Status::Error("\"" + fp.path + "\": the start must lie inside lower < upper");
    }
    impl->pointers.push_back(ptr);
    // Typical size: the start's magnitude, else a tenth of a finite range, else 1.
    double s = std::abs(fp.start);
    if (!(s > 0)) s = std::isfinite(fp.upper - fp.lower) ? 0.1 * (fp.upper - fp.lower) : 1.0;
    impl->scale.push_back(s);
    impl->ylower.push_back(fp.lower / s);
    impl->yupper.push_back(fp.upper / s);
    impl->values.push_back(fp.start);
  }
  impl->params = std::move(parameters);
  impl->factory = std::move(factory);
  impl->options = options;
  // The start must build (an empty sample set still runs the parse and the factory).
  const std::vector<double> y0 = impl->ToY(impl->values);
  auto pred = impl->Predict(y0.data());
  if (!pred->status.ok()) return pred->status.WithContext("the start composition");
  return std::unique_ptr<Fitter>(new Fitter(std::move(impl)));
}

Status Fitter::SetSamples(SampleSet samples) {
  Impl& m = *impl_;
  if (samples.wavelengths_nm.empty()) return Status::Error("the samples have no wavelengths");
  for (size_t s = 0; s < samples.samples.size(); ++s) {
    const BrdfSample& b = samples.samples[s];
    if (b.f.size() != samples.wavelengths_nm.size() || b.u.size() != samples.wavelengths_nm.size()) {
      return Status::Error("sample " + std::to_string(s + 1) + ": expected one f and one u per wavelength");
    }
  }
  if (samples.metadata.bands) {
    const Status ok = ValidateBands(*samples.metadata.bands, samples.wavelengths_nm);
    if (!ok.ok()) return Status::Error("the samples' spectral bands: " + ok.message());
  }
  auto grid = WavelengthGrid::FromValues(samples.wavelengths_nm);
  m.colorimetry.reset();
  if (grid.ok()) {
    auto c = Colorimetry::Create(*grid, m.options.illuminant, m.options.observer);
    if (c.ok()) m.colorimetry.emplace(std::move(c).value());
  }
  m.set = SampleSet{samples.wavelengths_nm, {}, samples.metadata};
  m.extra.clear();
  m.queries.clear();
  m.cache.clear();
  for (BrdfSample& b : samples.samples) NACRE_RETURN_IF_ERROR(AddSample(std::move(b)));
  if (m.set.samples.empty() && m.options.space == FitSpace::kLab && !m.colorimetry) {
    return Status::Error("--space lab needs wavelengths inside 360-780 nm");
  }
  return Status::Ok();
}

Status Fitter::AddSample(BrdfSample sample) {
  Impl& m = *impl_;
  if (m.set.wavelengths_nm.empty()) return Status::Error("AddSample before SetSamples gave the wavelengths");
  const size_t s = m.set.samples.size();
  if (sample.f.size() != m.nw() || sample.u.size() != m.nw()) {
    return Status::Error("sample " + std::to_string(s + 1) + ": expected " + std::to_string(m.nw()) +
                         " values of f and of u (one per wavelength)");
  }
  for (size_t l = 0; l < m.nw(); ++l) {
    if (!std::isfinite(sample.f[l]) || !(sample.u[l] > 0) || !std::isfinite(sample.u[l])) {
      return Status::Error("sample " + std::to_string(s + 1) + " at " +
                           std::to_string(m.set.wavelengths_nm[l]) + " nm: expected finite f and u > 0");
    }
  }
  const Vector3 wi = DirectionFromDeg(sample.geometry.in), wo = DirectionFromDeg(sample.geometry.out);
  if (!(wi.z() > 0) || !(wo.z() > 0)) {
    return Status::Error("sample " + std::to_string(s + 1) + ": both directions must be above the surface");
  }
  m.set.samples.push_back(std::move(sample));
  const Status st = m.PrepareExtra(s);
  if (!st.ok()) {
    m.set.samples.pop_back();
    return st;
  }
  m.queries.push_back({wi, wo});
  m.cache.clear();  // predictions cover the previous sample count
  return Status::Ok();
}

size_t Fitter::num_samples() const { return impl_->set.samples.size(); }
const std::vector<FreeParameter>& Fitter::parameters() const { return impl_->params; }
std::vector<double> Fitter::values() const { return impl_->values; }
long Fitter::model_evaluations() const { return impl_->evaluations; }

Status Fitter::SetValues(const std::vector<double>& values) {
  if (values.size() != impl_->p()) return Status::Error("expected one value per free parameter");
  for (size_t j = 0; j < values.size(); ++j) {
    if (!(values[j] >= impl_->params[j].lower && values[j] <= impl_->params[j].upper)) {
      return Status::Error("\"" + impl_->params[j].path + "\": value outside its bounds");
    }
  }
  impl_->values = values;
  return Status::Ok();
}

std::string Fitter::FittedPaintJson() const { return impl_->DocAt(impl_->values).dump(2) + "\n"; }

void Fitter::Impl::SetSolution(const std::vector<double>& x) {
  values = x;
  for (size_t j = 0; j < p(); ++j) values[j] = std::clamp(values[j], params[j].lower, params[j].upper);
}

// FitOptions::refresh: while the model's discretisation at the solution differs from the one in use, take
// the new one and solve again from the solution. The refresh owns the comparison (it knows what the
// factory fixes), and every factory it returns is taken; a failed solve, or one more change after
// max_refreshes, keeps the solution before it, reported with the new model.
void Fitter::Impl::FollowDiscretisation(std::vector<StartResult>* results, int* best) {
  refreshes = 0;
  settled = true;
  refresh_message.clear();
  if (!options.refresh) return;
  for (;;) {
    auto paint = PaintAt(values);
    if (!paint.ok()) {  // the solution came from a parsed document: not expected
      settled = false;
      refresh_message = "the solution does not parse: " + paint.status().message();
      return;
    }
    ModelFactory next = options.refresh(*paint);
    if (!next) return;
    // Taken in any case: the refresh has made it the one in use, and the report is then computed with it.
    factory = std::move(next);
    cache.clear();
    if (refreshes == options.max_refreshes) {
      settled = false;
      refresh_message = "the model's discretisation still changed at the solution after " +
                        std::to_string(refreshes) +
                        " refreshes (the report uses the model rebuilt there; no solve did)";
      return;
    }
    StartResult r = Solve(ToY(values), false);
    r.after_refresh = true;
    if (!std::isfinite(r.final_cost)) {
      settled = false;
      refresh_message = "the solve with the model rebuilt at the solution failed (" +
                        terminations.back().first + "); the solution before it is kept";
      terminations.pop_back();
      return;
    }
    ++refreshes;
    SetSolution(r.solution);
    results->push_back(std::move(r));
    *best = static_cast<int>(results->size()) - 1;
  }
}

StatusOr<FitReport> Fitter::Fit() {
  Impl& m = *impl_;
  if (m.set.samples.empty()) return Status::Error("no samples to fit");
  const auto t0 = std::chrono::steady_clock::now();
  const long ev0 = m.evaluations;
  m.terminations.clear();
  const size_t np = m.p();
  const std::vector<double> y_start = m.ToY(m.values);
  // Screening box in scaled units: the bounds, or a factor 4 either side of the start where unbounded.
  std::vector<double> lo(np), hi(np);
  for (size_t j = 0; j < np; ++j) {
    lo[j] = std::isfinite(m.ylower[j]) ? m.ylower[j] : y_start[j] - 4 * std::max(std::abs(y_start[j]), 1.0);
    hi[j] = std::isfinite(m.yupper[j]) ? m.yupper[j] : std::max(4 * y_start[j], y_start[j] + 1);
    if (!std::isfinite(m.yupper[j]) && y_start[j] > 0 && std::isfinite(m.ylower[j]))
      lo[j] = std::max(lo[j], y_start[j] / 4);
  }
  std::vector<std::vector<double>> chosen = {y_start};
  int screen = 0;
  if (m.options.starts > 1) {
    screen = m.options.screen_points > 0 ? m.options.screen_points
                                         : std::max({16 * static_cast<int>(np), 8 * m.options.starts, 64});
    const std::vector<unsigned long> primes = Primes(np);
    std::vector<std::pair<double, std::vector<double>>> pts;
    for (int k = 1; k <= screen; ++k) {
      std::vector<double> y(np);
      for (size_t j = 0; j < np; ++j) {
        y[j] = lo[j] + (hi[j] - lo[j]) * RadicalInverse(static_cast<unsigned long>(k), primes[j]);
      }
      const double c = m.Cost(y.data());
      if (std::isfinite(c)) pts.emplace_back(c, std::move(y));
    }
    std::stable_sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    // Take the best points that are not near one already chosen (5% of the box's diagonal).
    for (const auto& [c, y] : pts) {
      if (static_cast<int>(chosen.size()) >= m.options.starts) break;
      bool near = false;
      for (const auto& q : chosen) {
        double d2 = 0;
        for (size_t j = 0; j < np; ++j) {
          const double d = (y[j] - q[j]) / (hi[j] - lo[j]);
          d2 += d * d;
        }
        near = near || d2 < 0.05 * 0.05 * static_cast<double>(np);
      }
      if (!near) chosen.push_back(y);
    }
  }
  std::vector<StartResult> results;
  int best = 0;
  for (size_t i = 0; i < chosen.size(); ++i) {
    results.push_back(m.Solve(chosen[i], i > 0));
    if (results.back().final_cost < results[static_cast<size_t>(best)].final_cost) best = static_cast<int>(i);
  }
  if (!std::isfinite(results[static_cast<size_t>(best)].final_cost)) {
    return Status::Error("the fit failed from every start: " + m.terminations[0].first);
  }
  m.SetSolution(results[static_cast<size_t>(best)].solution);
  m.FollowDiscretisation(&results, &best);
  return m.Report(results, best, screen, t0, ev0);
}

StatusOr<FitReport> Fitter::Refit() {
  Impl& m = *impl_;
  if (m.set.samples.empty()) return Status::Error("no samples to fit");
  const auto t0 = std::chrono::steady_clock::now();
  const long ev0 = m.evaluations;
  m.terminations.clear();
  std::vector<StartResult> results = {m.Solve(m.ToY(m.values), false)};
  if (!std::isfinite(results[0].final_cost))
    return Status::Error("the refit failed: " + m.terminations[0].first);
  m.SetSolution(results[0].solution);
  int best = 0;
  m.FollowDiscretisation(&results, &best);
  return m.Report(results, best, 0, t0, ev0);
}

StatusOr<std::vector<double>> Fitter::Predict(const std::vector<double>& x) {
  if (x.size() != impl_->p()) return Status::Error("expected one value per free parameter");
  const std::vector<double> y = impl_->ToY(x);
  auto pred = impl_->Predict(y.data());
  if (!pred->status.ok()) return pred->status;
  return pred->f;
}

StatusOr<std::vector<double>> Fitter::Residuals(const std::vector<double>& x) {
  if (x.size() != impl_->p()) return Status::Error("expected one value per free parameter");
  const std::vector<double> y = impl_->ToY(x);
  auto pred = impl_->Predict(y.data());
  if (!pred->status.ok()) return pred->status;
  const size_t n = static_cast<size_t>(impl_->ResidualsPerSample());
  std::vector<double> r(impl_->set.samples.size() * n);
  for (size_t s = 0; s < impl_->set.samples.size(); ++s) impl_->SampleResiduals(*pred, s, r.data() + s * n);
  return r;
}

StatusOr<std::vector<double>> Fitter::Jacobian(const std::vector<double>& x) {
  if (x.size() != impl_->p()) return Status::Error("expected one value per free parameter");
  const std::vector<double> y = impl_->ToY(x);
  const size_t n = static_cast<size_t>(impl_->ResidualsPerSample()), np = impl_->p();
  std::vector<double> J(impl_->set.samples.size() * n * np), r(n);
  for (size_t s = 0; s < impl_->set.samples.size(); ++s) {
    if (!impl_->EvaluateBlock(s, y.data(), r.data(), J.data() + s * n * np)) {
      return Status::Error("the model cannot be evaluated at or next to these values");
    }
  }
  for (size_t i = 0; i < J.size(); ++i) J[i] /= impl_->scale[i % np];  // d/dy -> d/dx
  return J;
}

}  // namespace nacre
