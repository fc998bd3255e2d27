// The RGL tensor-file export and its evaluation (render/rgl_export.h; method: docs/export.md).
#include "render/rgl_export.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "model/spectra/colorimetry.h"
#include "model/spectra/spectrum.h"

namespace nacre::render {
namespace {

// The share of the warping density D that is a constant floor (a cosine-normalised uniform density of
// normals, 1/pi), so that D > 0 everywhere and the vndf warp reaches every direction.
constexpr double kFloorShare = 0.02;
// Midpoints per cell of the u_theta grid when integrating D (its normalisation and sigma).
constexpr size_t kSubSteps = 32;
// Queries per EvalBatch call (16384 rows of 41 wavelengths are 5 MB).
constexpr size_t kBatch = 16384;

double Lambda(double cos_theta, double alpha) {  // Smith's Lambda for GGX (Heitz 2014)
  const double c2 = std::max(cos_theta * cos_theta, 1e-12);
  const double tan2 = std::max(0.0, 1 - c2) / c2;
  return 0.5 * (-1 + std::sqrt(1 + alpha * alpha * tan2));
}

double GgxD(double cos_h, double alpha) {  // Walter et al. 2007, eq. 33, normalised: int D cos dw = 1
  const double a2 = alpha * alpha, c2 = cos_h * cos_h;
  const double t = c2 * (a2 - 1) + 1;
  return a2 / (kPi * t * t);
}

// The integral over the azimuth of max(0, a cos(phi) + b), a, b >= 0: the projected area of a ring of
// normals seen from a direction.
double RingIntegral(double a, double b) {
  if (a <= b) return 2 * kPi * b;
  const double phi0 = std::acos(-b / a);
  return 2 * (b * phi0 + a * std::sin(phi0));
}

// The warping density's node values along u_theta (isotropic), linear in u between nodes.
struct ThetaProfile {
  std::vector<double> d;  // d[c] at u = c / (n - 1)
  double At(double u) const {
    const double x = std::clamp(u, 0.0, 1.0) * static_cast<double>(d.size() - 1);
    const size_t c = std::min(static_cast<size_t>(x), d.size() - 2);
    const double t = x - static_cast<double>(c);
    return d[c] * (1 - t) + d[c + 1] * t;
  }
  // int f(u) D(u) du over [0, 1] by midpoints, kSubSteps per cell.
  template <typename F>
  double Integrate(F&& f) const {
    const size_t n = (d.size() - 1) * kSubSteps;
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
      const double u = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
      sum += f(u) * At(u);
    }
    return sum / static_cast<double>(n);
  }
};

Status CheckOptions(const CoatSpec& coat, const RglOptions& o, size_t wavelengths) {
  if (o.resolution < kMinRglResolution || o.resolution > kMaxRglResolution)
    return Status::Error("resolution: " + std::to_string(o.resolution) + " is not in [" +
                         std::to_string(kMinRglResolution) + ", " + std::to_string(kMaxRglResolution) + "]");
  if (o.warp_resolution < 8 || o.warp_resolution > 1024)
    return Status::Error("warp resolution: " + std::to_string(o.warp_resolution) + " is not in [8, 1024]");
  if (o.theta_count < 2 || o.theta_count > 256)
    return Status::Error("theta count: " + std::to_string(o.theta_count) + " is not in [2, 256]");
  if (!(coat.roughness_alpha >= kMinCoatRoughness && coat.roughness_alpha <= kMaxCoatRoughness)) {
    std::ostringstream s;
    s << "coat roughness: " << coat.roughness_alpha << " is not in [" << kMinCoatRoughness << ", "
      << kMaxCoatRoughness << "]";
    return Status::Error(s.str());
  }
  if (wavelengths == 0) return Status::Error("the model has no wavelengths");
  const uint64_t bytes = RglTableBytes(o, wavelengths);
  if (bytes > kMaxRglBytes) {
    std::ostringstream s;
    s << "resolution: " << o.resolution << " needs tables of " << (bytes >> 20) << " MiB; at most "
      << (kMaxRglBytes >> 20) << " MiB";
    return Status::Error(s.str());
  }
  return Status::Ok();
}

}  // namespace

uint64_t RglTableBytes(const RglOptions& o, size_t wavelengths) {
  const uint64_t n2 = uint64_t{o.resolution} * o.resolution,
                 g2 = uint64_t{o.warp_resolution} * o.warp_resolution;
  const uint64_t nt = o.theta_count;
  return 4 * (nt * wavelengths * n2 + nt * n2 + nt * g2 + 2 * g2 + nt + wavelengths + 1);
}

void EvalCoatLobe(const SpectralBrdf& body, const CoatSpec& coat, const Vector3& wi, const Vector3& wo,
                  std::span<double> f_out) {
  std::fill(f_out.begin(), f_out.end(), 0.0);
  if (wi.z() <= 0 || wo.z() <= 0) return;
  const Vector3 h = (wi + wo).normalized();
  const double a = coat.roughness_alpha;
  const double g2 = 1 / (1 + Lambda(wi.z(), a) + Lambda(wo.z(), a));  // height-correlated (Heitz 2014)
  const double scale = GgxD(h.z(), a) * g2 / (4 * wi.z() * wo.z());
  body.SurfaceReflectance(std::clamp(wi.dot(h), 0.0, 1.0), f_out);
  for (double& v : f_out) v *= scale;
}

void EvalExportedBrdf(const SpectralBrdf& body, const CoatSpec& coat, const Vector3& wi, const Vector3& wo,
                      std::span<double> f_out) {
  std::vector<double> c(f_out.size());
  body.Eval(wi, wo, f_out);
  EvalCoatLobe(body, coat, wi, wo, c);
  for (size_t l = 0; l < f_out.size(); ++l) f_out[l] += c[l];
}

namespace {

// 1. The warping density D over theta_h: Dupuy & Jakob's estimate from retro-reflection, D(h) ~
// Y(f(h, h)) cos^2 theta_h, of the total BRDF (body and coat lobe), normalised so that int D cos dw = 1
// with D linear in u_theta between g nodes, plus a uniform floor.
ThetaProfile WarpingProfile(const SpectralBrdf& body, const CoatSpec& coat,
                            const std::vector<double>& y_weight, size_t g) {
  const size_t nw = y_weight.size();
  const double gm1 = static_cast<double>(g - 1);
  ThetaProfile profile;
  profile.d.assign(g, 0);
  std::vector<SpectralBrdf::Query> q(g);
  for (size_t c = 0; c < g; ++c) {
    const double theta = std::min(UToTheta(static_cast<double>(c) / gm1), Radians(89.0));
    const Vector3 h = DirectionFromAngles(theta, 0);
    q[c] = {h, h};
  }
  std::vector<double> f(g * nw), coat_f(nw);
  body.EvalBatch(q, f, {});
  for (size_t c = 0; c < g; ++c) {
    EvalCoatLobe(body, coat, q[c].wi, q[c].wo, coat_f);
    double y = 0;
    for (size_t l = 0; l < nw; ++l) y += y_weight[l] * (f[c * nw + l] + coat_f[l]);
    profile.d[c] = std::max(0.0, y) * q[c].wi.z() * q[c].wi.z();
  }
  // int D cos dw = int D(u) cos(theta) sin(theta) 2 pi (pi u) du
  const double integral = profile.Integrate([](double u) {
    const double t = UToTheta(u);
    return std::cos(t) * std::sin(t) * 2 * kPi * kPi * u;
  });
  for (double& d : profile.d)
    d = (integral > 0 && std::isfinite(integral) ? (1 - kFloorShare) * d / integral : 0) +
        (integral > 0 ? kFloorShare : 1.0) / kPi;
  return profile;
}

// 2. ndf [g, g] and sigma [g, g] over (u_theta: columns, u_phi: rows); isotropic, so every row alike.
// sigma(w) = int max(0, w.h) D(h) dw_h, the projected area of the microsurface.
void MicrosurfaceTables(const ThetaProfile& profile, std::vector<float>* ndf, std::vector<float>* sigma) {
  const size_t g = profile.d.size();
  const double gm1 = static_cast<double>(g - 1);
  ndf->assign(g * g, 0.0f);
  sigma->assign(g * g, 0.0f);
  for (size_t c = 0; c < g; ++c) {
    const double theta_o = UToTheta(static_cast<double>(c) / gm1);
    const double so = std::sin(theta_o), co = std::cos(theta_o);
    const double s = profile.Integrate([&](double u) {
      const double t = UToTheta(u), st = std::sin(t);
      return st * RingIntegral(so * st, co * std::cos(t)) * kPi * u;
    });
    for (size_t r = 0; r < g; ++r) {
      (*ndf)[r * g + c] = static_cast<float>(profile.d[c]);
      (*sigma)[r * g + c] = static_cast<float>(s);
    }
  }
}

// 3. The parameter theta_o, nt values evenly spaced in u_theta up to kMaxThetaDeg.
std::vector<float> ThetaGrid(size_t nt) {
  std::vector<float> theta(nt);
  const double u_max = ThetaToU(Radians(kMaxThetaDeg));
  for (size_t k = 0; k < nt; ++k)
    theta[k] = static_cast<float>(UToTheta(u_max * static_cast<double>(k) / static_cast<double>(nt - 1)));
  return theta;
}

// 4. vndf [1, nt, g, g]: the density over u_wm (phi_m relative to phi_o) of the normals seen from wo,
// max(0, wo.h) D(h) times the Jacobian dw/du = 2 pi^2 u sin(theta_m).
std::vector<float> VndfTable(const ThetaProfile& profile, const std::vector<float>& theta) {
  const size_t g = profile.d.size(), nt = theta.size();
  const double gm1 = static_cast<double>(g - 1);
  std::vector<float> vndf(nt * g * g);
  for (size_t k = 0; k < nt; ++k) {
    const Vector3 wo = DirectionFromAngles(theta[k], 0);
    for (size_t r = 0; r < g; ++r)
      for (size_t c = 0; c < g; ++c) {
        const double u = static_cast<double>(c) / gm1, t = UToTheta(u);
        const Vector3 h = DirectionFromAngles(t, UToPhi(static_cast<double>(r) / gm1));
        vndf[(k * g + r) * g + c] =
            static_cast<float>(std::max(0.0, wo.dot(h)) * profile.d[c] * 2 * kPi * kPi * u * std::sin(t));
      }
  }
  return vndf;
}

// The three warps of the microsurface, as pbrt-v4 and Mitsuba 3 build them from the file's fields (the
// export needs them to place its nodes, the reader to evaluate); errors name the field.
struct MicrosurfaceWarps {
  Warp2D ndf, sigma, vndf;
};
StatusOr<MicrosurfaceWarps> MakeMicrosurfaceWarps(std::span<const float> ndf, std::span<const float> sigma,
                                                  size_t ndf_h, size_t ndf_w, std::span<const float> vndf,
                                                  size_t vndf_h, size_t vndf_w, const std::vector<float>& phi,
                                                  const std::vector<float>& theta) {
  auto ndf_warp = Warp2D::Create(Warp2D::Kind::kInterpolant, ndf, ndf_h, ndf_w);
  if (!ndf_warp.ok()) return ndf_warp.status().WithContext("ndf");
  auto sigma_warp = Warp2D::Create(Warp2D::Kind::kInterpolant, sigma, ndf_h, ndf_w);
  if (!sigma_warp.ok()) return sigma_warp.status().WithContext("sigma");
  auto vndf_warp = Warp2D::Create(Warp2D::Kind::kDensity, vndf, vndf_h, vndf_w, {phi, theta});
  if (!vndf_warp.ok()) return vndf_warp.status().WithContext("vndf");
  return MicrosurfaceWarps{std::move(ndf_warp).value(), std::move(sigma_warp).value(),
                           std::move(vndf_warp).value()};
}

// 5. spectra [1, nt, nw, n, n] and luminance [1, nt, n, n] at the nodes s of the vndf warp's input: the
// value that the renderer's formula turns back into f, f cos(theta_i) 4 sigma(wo) / D(wm).
void SpectraAtNodes(const SpectralBrdf& body, const CoatSpec& coat, const MicrosurfaceWarps& w,
                    const std::vector<float>& theta, const std::vector<double>& y_weight, size_t n,
                    std::vector<float>* spectra, std::vector<float>* luminance) {
  const size_t nt = theta.size(), nw = y_weight.size();
  const double nm1 = static_cast<double>(n - 1);
  spectra->assign(nt * nw * n * n, 0.0f);
  luminance->assign(nt * n * n, 0.0f);
  std::vector<double> coat_f(nw);
  for (size_t k = 0; k < nt; ++k) {
    const Vector3 wo = DirectionFromAngles(theta[k], 0);
    const std::array<double, 2> params{0.0, static_cast<double>(theta[k])};
    const double four_sigma = 4 * w.sigma.Evaluate({ThetaToU(theta[k]), PhiToU(0)});
    struct Node {
      size_t index;  // row * n + column
      double scale;  // cos(theta_i) 4 sigma / D
    };
    std::vector<Node> nodes;
    std::vector<SpectralBrdf::Query> queries;
    nodes.reserve(n * n);
    queries.reserve(n * n);
    for (size_t j = 0; j < n; ++j)
      for (size_t i = 0; i < n; ++i) {
        const Warp2DSample wm_u =
            w.vndf.Sample({static_cast<double>(i) / nm1, static_cast<double>(j) / nm1}, params);
        const Vector3 wm = DirectionFromAngles(UToTheta(wm_u.point[0]), UToPhi(wm_u.point[1]));
        const Vector3 wi = 2 * wo.dot(wm) * wm - wo;
        if (wi.z() <= 1e-6) continue;  // below the horizon: the value stays 0
        const double d = w.ndf.Evaluate(wm_u.point);
        nodes.push_back({j * n + i, wi.z() * four_sigma / d});
        queries.push_back({wi.normalized(), wo});
      }
    std::vector<double> f;
    for (size_t first = 0; first < queries.size(); first += kBatch) {
      const size_t m = std::min(kBatch, queries.size() - first);
      f.assign(m * nw, 0);
      body.EvalBatch(std::span<const SpectralBrdf::Query>(queries).subspan(first, m), f, {});
      for (size_t q = 0; q < m; ++q) {
        const Node& node = nodes[first + q];
        EvalCoatLobe(body, coat, queries[first + q].wi, wo, coat_f);
        double y = 0;
        for (size_t l = 0; l < nw; ++l) {
          const double v = std::max(0.0, (f[q * nw + l] + coat_f[l]) * node.scale);
          const float vf = std::isfinite(v) ? static_cast<float>(v) : 0.0f;
          (*spectra)[(k * nw + l) * n * n + node.index] = vf;
          y += y_weight[l] * vf;
        }
        (*luminance)[k * n * n + node.index] = static_cast<float>(y);
      }
    }
    // A slice without light (a black paint seen past the horizon) is sampled uniformly.
    float* slice = luminance->data() + k * n * n;
    if (std::all_of(slice, slice + n * n, [](float v) { return !(v > 0); }))
      std::fill(slice, slice + n * n, 1.0f);
  }
}

}  // namespace

StatusOr<TensorFile> MakeRglBsdf(const SpectralBrdf& body, const CoatSpec& coat, const RglOptions& o) {
  const std::vector<double>& nm = body.wavelengths_nm();
  const size_t nw = nm.size();
  NACRE_RETURN_IF_ERROR(CheckOptions(coat, o, nw));
  const size_t g = o.warp_resolution, n = o.resolution, nt = o.theta_count;

  // Luminance weights (CIE Y under D65, 10°, with Y = 1 for a unit spectrum's white).
  NACRE_ASSIGN_OR_RETURN(WavelengthGrid grid, WavelengthGrid::FromValues(nm));
  NACRE_ASSIGN_OR_RETURN(Colorimetry colorimetry, Colorimetry::Create(grid));
  std::vector<double> y_weight = colorimetry.weights(1);
  for (double& w : y_weight) w /= 100;

  const ThetaProfile profile = WarpingProfile(body, coat, y_weight, g);
  std::vector<float> ndf, sigma;
  MicrosurfaceTables(profile, &ndf, &sigma);
  const std::vector<float> theta = ThetaGrid(nt), phi{0.0f};  // phi_o: one value (isotropic)
  const std::vector<float> vndf = VndfTable(profile, theta);
  NACRE_ASSIGN_OR_RETURN(const MicrosurfaceWarps warps,
                         MakeMicrosurfaceWarps(ndf, sigma, g, g, vndf, g, g, phi, theta));
  std::vector<float> spectra, luminance;
  SpectraAtNodes(body, coat, warps, theta, y_weight, n, &spectra, &luminance);

  std::vector<float> nm_f(nm.begin(), nm.end());
  TensorFile file;
  file.fields.push_back(MakeTextField("description", o.description));
  file.fields.push_back(MakeTensorField("phi_i", {1}, phi));
  file.fields.push_back(MakeTensorField("theta_i", {nt}, theta));
  file.fields.push_back(MakeTensorField("wavelengths", {nw}, nm_f));
  file.fields.push_back(MakeTensorField("ndf", {g, g}, ndf));
  file.fields.push_back(MakeTensorField("sigma", {g, g}, sigma));
  file.fields.push_back(MakeTensorField("vndf", {1, nt, g, g}, vndf));
  file.fields.push_back(MakeTensorField("luminance", {1, nt, n, n}, luminance));
  file.fields.push_back(MakeTensorField("spectra", {1, nt, nw, n, n}, spectra));
  file.fields.push_back(MakeTensorField("jacobian", {1}, std::vector<uint8_t>{1}));
  return file;
}

namespace {

StatusOr<std::vector<float>> FloatField(const TensorFile& file, const std::string& name, size_t ndim) {
  const TensorField* f = file.Find(name);
  if (f == nullptr) return Status::Error("no field '" + name + "'");
  if (f->dtype != TensorDtype::kFloat32)
    return Status::Error("field '" + name + "' is " + std::string(ToString(f->dtype)) + "; expected float32");
  if (f->shape.size() != ndim)
    return Status::Error("field '" + name + "' has " + std::to_string(f->shape.size()) +
                         " dimensions; expected " + std::to_string(ndim));
  return f->Values<float>();
}

std::string ShapeText(const std::vector<uint64_t>& s) {
  std::string t = "[";
  for (size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + std::to_string(s[i]);
  return t + "]";
}

Status CheckShape(const TensorFile& file, const std::string& name, const std::vector<uint64_t>& want) {
  const std::vector<uint64_t>& got = file.Find(name)->shape;
  if (got != want)
    return Status::Error("field '" + name + "' has shape " + ShapeText(got) + "; expected " +
                         ShapeText(want));
  return Status::Ok();
}

}  // namespace

StatusOr<RglBsdf> RglBsdf::Create(const TensorFile& file) {
  NACRE_ASSIGN_OR_RETURN(auto theta, FloatField(file, "theta_i", 1));
  NACRE_ASSIGN_OR_RETURN(auto phi, FloatField(file, "phi_i", 1));
  NACRE_ASSIGN_OR_RETURN(auto nm, FloatField(file, "wavelengths", 1));
  NACRE_ASSIGN_OR_RETURN(auto ndf, FloatField(file, "ndf", 2));
  NACRE_ASSIGN_OR_RETURN(auto sigma, FloatField(file, "sigma", 2));
  NACRE_ASSIGN_OR_RETURN(auto vndf, FloatField(file, "vndf", 4));
  NACRE_ASSIGN_OR_RETURN(auto luminance, FloatField(file, "luminance", 4));
  NACRE_ASSIGN_OR_RETURN(auto spectra, FloatField(file, "spectra", 5));
  if (file.Find("jacobian") == nullptr) return Status::Error("no field 'jacobian'");
  if (file.Find("description") == nullptr) return Status::Error("no field 'description'");

  const uint64_t np = phi.size(), nt = theta.size(), nw = nm.size();
  const std::vector<uint64_t>& ns = file.Find("ndf")->shape;
  const std::vector<uint64_t>& vs = file.Find("vndf")->shape;
  const std::vector<uint64_t>& ss = file.Find("spectra")->shape;
  NACRE_RETURN_IF_ERROR(CheckShape(file, "sigma", ns));
  NACRE_RETURN_IF_ERROR(CheckShape(file, "vndf", {np, nt, vs[2], vs[3]}));
  NACRE_RETURN_IF_ERROR(CheckShape(file, "spectra", {np, nt, nw, ss[3], ss[4]}));
  NACRE_RETURN_IF_ERROR(CheckShape(file, "luminance", {np, nt, ss[3], ss[4]}));

  NACRE_ASSIGN_OR_RETURN(MicrosurfaceWarps warps,
                         MakeMicrosurfaceWarps(ndf, sigma, ns[0], ns[1], vndf, vs[2], vs[3], phi, theta));
  auto lum_w = Warp2D::Create(Warp2D::Kind::kDensity, luminance, ss[3], ss[4], {phi, theta});
  if (!lum_w.ok()) return lum_w.status().WithContext("luminance");
  auto spectra_w = Warp2D::Create(Warp2D::Kind::kInterpolant, spectra, ss[3], ss[4], {phi, theta, nm});
  if (!spectra_w.ok()) return spectra_w.status().WithContext("spectra");

  RglBsdf b(std::move(warps.ndf), std::move(warps.sigma), std::move(warps.vndf), std::move(lum_w).value(),
            std::move(spectra_w).value());
  b.wavelengths_ = std::move(nm);
  b.theta_ = std::move(theta);
  b.isotropic_ = np <= 2;
  return b;
}

double RglBsdf::Eval(const Vector3& wi_in, const Vector3& wo_in, double nm) const {
  Vector3 wi = wi_in, wo = wo_in;
  if (wi.z() * wo.z() <= 0) return 0;
  if (wo.z() < 0) {
    wi = -wi;
    wo = -wo;
  }
  const Vector3 sum = wi + wo;
  if (sum.squaredNorm() == 0) return 0;
  const Vector3 wm = sum.normalized();
  const double theta_o = std::acos(std::clamp(wo.z(), -1.0, 1.0)), phi_o = std::atan2(wo.y(), wo.x());
  const double theta_m = std::acos(std::clamp(wm.z(), -1.0, 1.0)), phi_m = std::atan2(wm.y(), wm.x());
  std::array<double, 2> u_wm{ThetaToU(theta_m), PhiToU(isotropic_ ? phi_m - phi_o : phi_m)};
  u_wm[1] -= std::floor(u_wm[1]);
  const std::array<double, 2> u_wo{ThetaToU(theta_o), PhiToU(phi_o)};
  const std::array<double, 2> params{phi_o, theta_o};
  const Warp2DSample s = vndf_.Invert(u_wm, params);
  const std::array<double, 3> params_l{phi_o, theta_o, nm};
  const double fr = std::max(0.0, spectra_.Evaluate(s.point, params_l));
  return fr * ndf_.Evaluate(u_wm) / (4 * sigma_.Evaluate(u_wo) * std::abs(wi.z()));
}

RglBsdf::Sampled RglBsdf::Sample(const Vector3& wo_in, std::array<double, 2> u) const {
  const bool flip = wo_in.z() < 0;
  const Vector3 wo = flip ? Vector3(-wo_in) : wo_in;
  const double theta_o = std::acos(std::clamp(wo.z(), -1.0, 1.0)), phi_o = std::atan2(wo.y(), wo.x());
  const std::array<double, 2> params{phi_o, theta_o};
  const Warp2DSample s = luminance_.Sample(u, params);
  const Warp2DSample m = vndf_.Sample(s.point, params);
  const double theta_m = UToTheta(m.point[0]);
  const double phi_m = UToPhi(m.point[1]) + (isotropic_ ? phi_o : 0);
  const Vector3 wm = DirectionFromAngles(theta_m, phi_m);
  Sampled out;
  out.wi = 2 * wo.dot(wm) * wm - wo;
  if (out.wi.z() <= 0) return {out.wi, 0};
  const double jacobian = 4 * wo.dot(wm) * std::max(2 * kPi * kPi * m.point[0] * std::sin(theta_m), 1e-6);
  out.pdf = m.pdf * s.pdf / jacobian;
  if (flip) out.wi = -out.wi;
  return out;
}

}  // namespace nacre::render
