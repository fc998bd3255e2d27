// The RGL tensor-file export (render/rgl_export.h): the fields pbrt-v4 and Mitsuba 3 need, with their
// shapes and dtypes; the renderers' formula, applied to our own file, gives back a Lambertian body exactly
// enough to pin the conventions of ndf, sigma and vndf; an example paint's file matches the paint's fast
// model plus the baked coat lobe at random geometries, and converges as the resolution doubles; every
// table value is finite and >= 0. The errors printed here are the ones docs/export.md quotes.
#include "render/rgl_export.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"
#include "tests/sanitized.h"

namespace nacre::render {
namespace {

// f = rho(lambda) / pi, rising linearly from 0.2 at 380 nm to 0.8 at 780 nm; no top surface.
class LambertBody : public SpectralBrdf {
 public:
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    for (size_t l = 0; l < nm_.size(); ++l) f[l] = Rho(nm_[l]) / kPi;
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "lambert"; }
  static double Rho(double nm) { return 0.2 + 0.6 * (nm - 380) / 400; }

 private:
  std::vector<double> nm_ = WavelengthGrid::Default().nm();
};

std::unique_ptr<SpectralBrdf> PaintModel(const std::string& name) {
  auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/" + name + ".json");
  EXPECT_TRUE(paint.ok()) << paint.status().message();
  if (!paint.ok()) return nullptr;
  fast::FastModelOptions opt;
  opt.threads = 2;
  auto model = fast::MakeFastModel(*paint, opt);
  EXPECT_TRUE(model.ok()) << model.status().message();
  return model.ok() ? std::move(model).value() : nullptr;
}

// Written, read back from disk and parsed as a renderer would.
RglBsdf RoundTrip(const TensorFile& file, TensorFile* read_back = nullptr) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("rgl_export_test_" + std::to_string(::getpid()) + ".bsdf"))
          .string();
  EXPECT_TRUE(WriteTensorFile(path, file).ok());
  auto read = ReadTensorFile(path);
  std::remove(path.c_str());
  EXPECT_TRUE(read.ok()) << read.status().message();
  EXPECT_TRUE(*read == file);
  if (read_back != nullptr) *read_back = *read;
  auto bsdf = RglBsdf::Create(*read);
  EXPECT_TRUE(bsdf.ok()) << bsdf.status().message();
  return std::move(bsdf).value();
}

Vector3 RandomDirection(std::mt19937& rng, double max_theta_deg) {
  std::uniform_real_distribution<double> u(0, 1);
  // Uniform in solid angle up to max_theta.
  const double c = 1 - u(rng) * (1 - std::cos(Radians(max_theta_deg)));
  return DirectionFromAngles(std::acos(c), 2 * kPi * u(rng));
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

struct Errors {
  double median = 0, p95 = 0;
};

// Relative error sum |f_file - f| / sum f over the wavelengths, at `pairs` random geometries (theta up to
// 80°) at least 5° from the mirror direction of wi.
Errors FileError(const SpectralBrdf& body, const CoatSpec& coat, const RglBsdf& file, size_t pairs) {
  std::mt19937 rng(7);
  const std::vector<double>& nm = body.wavelengths_nm();
  std::vector<SpectralBrdf::Query> q;
  while (q.size() < pairs) {
    const Vector3 wi = RandomDirection(rng, 80), wo = RandomDirection(rng, 80);
    const Vector3 mirror(-wi.x(), -wi.y(), wi.z());
    if (std::acos(std::clamp(mirror.dot(wo), -1.0, 1.0)) < Radians(5)) continue;
    q.push_back({wi, wo});
  }
  std::vector<double> f(q.size() * nm.size()), coat_f(nm.size());
  body.EvalBatch(q, f, {});
  std::vector<double> rel;
  for (size_t p = 0; p < q.size(); ++p) {
    EvalCoatLobe(body, coat, q[p].wi, q[p].wo, coat_f);
    double diff = 0, sum = 0;
    for (size_t l = 0; l < nm.size(); ++l) {
      const double want = f[p * nm.size() + l] + coat_f[l];
      diff += std::abs(file.Eval(q[p].wi, q[p].wo, nm[l]) - want);
      sum += want;
    }
    rel.push_back(diff / sum);
  }
  return {Quantile(rel, 0.5), Quantile(rel, 0.95)};
}

void ExpectRglFields(const TensorFile& file, size_t nw, const RglOptions& o) {
  const uint64_t nt = o.theta_count, n = o.resolution, g = o.warp_resolution;
  struct Want {
    const char* name;
    TensorDtype dtype;
    std::vector<uint64_t> shape;
  };
  const std::vector<Want> want = {
      {"phi_i", TensorDtype::kFloat32, {1}},
      {"theta_i", TensorDtype::kFloat32, {nt}},
      {"wavelengths", TensorDtype::kFloat32, {nw}},
      {"ndf", TensorDtype::kFloat32, {g, g}},
      {"sigma", TensorDtype::kFloat32, {g, g}},
      {"vndf", TensorDtype::kFloat32, {1, nt, g, g}},
      {"luminance", TensorDtype::kFloat32, {1, nt, n, n}},
      {"spectra", TensorDtype::kFloat32, {1, nt, nw, n, n}},
      {"jacobian", TensorDtype::kUInt8, {1}},
  };
  for (const Want& w : want) {
    const TensorField* f = file.Find(w.name);
    ASSERT_NE(f, nullptr) << w.name;
    EXPECT_EQ(f->dtype, w.dtype) << w.name;
    EXPECT_EQ(f->shape, w.shape) << w.name;
  }
  const TensorField* d = file.Find("description");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->dtype, TensorDtype::kUInt8);
  EXPECT_EQ(file.Find("jacobian")->Values<uint8_t>(), std::vector<uint8_t>{1});
  const std::vector<float> theta = file.Find("theta_i")->Values<float>();
  EXPECT_EQ(theta.front(), 0.0f);
  EXPECT_NEAR(theta.back(), Radians(kMaxThetaDeg), 1e-6);
  EXPECT_TRUE(std::is_sorted(theta.begin(), theta.end()));
  for (const char* name : {"spectra", "luminance", "ndf", "sigma", "vndf"}) {
    const std::vector<float> v = file.Find(name)->Values<float>();
    EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x) && x >= 0; })) << name;
  }
  const std::vector<float> ndf = file.Find("ndf")->Values<float>();
  EXPECT_TRUE(std::all_of(ndf.begin(), ndf.end(), [](float x) { return x > 0; })) << "ndf must be > 0";
}

// The relative error of a Lambertian body's file at 500 random geometries (theta up to 85°) and 4
// wavelengths; checks the file's fields and the renderers' symmetries on the way.
std::vector<double> LambertErrors(const RglOptions& o) {
  const LambertBody body;
  auto file = MakeRglBsdf(body, CoatSpec{}, o);
  EXPECT_TRUE(file.ok()) << file.status().message();
  if (!file.ok()) return {1};
  ExpectRglFields(*file, body.wavelengths_nm().size(), o);
  const RglBsdf bsdf = RoundTrip(*file);
  std::mt19937 rng(3);
  std::vector<double> rel;
  for (int p = 0; p < 500; ++p) {
    const Vector3 wi = RandomDirection(rng, 85), wo = RandomDirection(rng, 85);
    for (double nm : {400.0, 555.0, 700.0, 455.0})
      rel.push_back(std::abs(bsdf.Eval(wi, wo, nm) / (LambertBody::Rho(nm) / kPi) - 1));
    // The formula is the same for the mirrored pair (both directions below the surface) and 0 across it.
    EXPECT_DOUBLE_EQ(bsdf.Eval(-wi, -wo, 555), bsdf.Eval(wi, wo, 555));
    EXPECT_EQ(bsdf.Eval(wi, -wo, 555), 0.0);
  }
  std::printf(
      "Lambertian body, resolution %zu, warp %zu, %zu theta: relative error median %.2e, p95 %.2e, max "
      "%.2e\n",
      o.resolution, o.warp_resolution, o.theta_count, Quantile(rel, 0.5), Quantile(rel, 0.95),
      Quantile(rel, 1.0));
  return rel;
}

// A convention wrong by a cosine, a factor 4 or the Jacobian of the (u_theta, u_phi) map would be off by
// tens of percent almost everywhere; what is left is the tables' discretisation (largest at grazing
// light, where the nodes past the horizon hold 0), and it converges.
TEST(RglExport, LambertianBodyComesBackThroughTheRenderersFormula) {
  const std::vector<double> rel = LambertErrors(RglOptions{});
  EXPECT_LT(Quantile(rel, 0.5), 0.01);
  EXPECT_LT(Quantile(rel, 0.95), 0.08);
#ifndef NACRE_SANITIZED  // the convergence at 64 nodes costs minutes under the sanitizers; the Release pass
                         // has it
  RglOptions fine;
  fine.resolution = 64;
  fine.warp_resolution = 128;
  fine.theta_count = 32;
  const std::vector<double> rel_fine = LambertErrors(fine);
  EXPECT_LT(Quantile(rel_fine, 0.5), 0.003);
  EXPECT_LT(Quantile(rel_fine, 0.95), 0.025);
#endif
}

// The renderers' importance sampling (luminance, then vndf, then the mirror about wm) with its pdf: the
// estimate E[f cos(theta_i) / pdf] of the albedo rho is right only if the pdf, with the Jacobian of the
// (u_theta, u_phi) map, is the density of the directions drawn.
TEST(RglExport, RenderersSamplingEstimatesTheAlbedo) {
  const LambertBody body;
  auto file = MakeRglBsdf(body, CoatSpec{}, RglOptions{});
  ASSERT_TRUE(file.ok()) << file.status().message();
  const RglBsdf bsdf = RoundTrip(*file);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u01(0, 1);
  for (double theta_o_deg : {0.0, 30.0, 60.0}) {
    const Vector3 wo = DirectionFromAngles(Radians(theta_o_deg), 0.7);
    const int n = 20000;
    double sum = 0, sum2 = 0;
    for (int k = 0; k < n; ++k) {
      const RglBsdf::Sampled smp = bsdf.Sample(wo, {u01(rng), u01(rng)});
      const double w = smp.pdf > 0 ? bsdf.Eval(smp.wi, wo, 555) * smp.wi.z() / smp.pdf : 0;
      sum += w;
      sum2 += w * w;
    }
    const double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
    std::printf("theta_o %.0f: albedo by sampling %.4f (rho %.4f), standard deviation of one sample %.3f\n",
                theta_o_deg, mean, LambertBody::Rho(555), sd);
    EXPECT_NEAR(mean, LambertBody::Rho(555), 0.01 * LambertBody::Rho(555)) << theta_o_deg;
    EXPECT_LT(sd, 0.1 * LambertBody::Rho(555)) << "the sampling should follow f cos(theta_i) closely";
  }
}

TEST(RglExport, ExamplePaintsMatchTheirModelAndConverge) {
  for (const char* name : {"silver_metallic", "ershov_pearl_over_blue"}) {
    SCOPED_TRACE(name);
    const std::unique_ptr<SpectralBrdf> body = PaintModel(name);
    ASSERT_NE(body, nullptr);
    const CoatSpec coat;
    RglOptions o;
    auto file = MakeRglBsdf(*body, coat, o);
    ASSERT_TRUE(file.ok()) << file.status().message();
    ExpectRglFields(*file, body->wavelengths_nm().size(), o);
    const Errors e = FileError(*body, coat, RoundTrip(*file), 300);
    EXPECT_LT(e.median, 0.015);
    EXPECT_LT(e.p95, 0.2);
#ifndef NACRE_SANITIZED  // as above: the 64-node file only in the Release pass
    o.resolution *= 2;
    auto fine = MakeRglBsdf(*body, coat, o);
    ASSERT_TRUE(fine.ok()) << fine.status().message();
    const Errors e2 = FileError(*body, coat, RoundTrip(*fine), 300);
    std::printf(
        "%s: relative error at resolution %zu: median %.3f, p95 %.3f; at %zu: median %.3f, p95 %.3f\n", name,
        o.resolution / 2, e.median, e.p95, o.resolution, e2.median, e2.p95);
    // Measured (docs/export.md): silver 0.67 % / 14 %, pearl 1.0 % / 5.6 % at 32; 0.37 % / 10 % and
    // 0.43 % / 2.7 % at 64.
    EXPECT_LT(e2.median, e.median);
    EXPECT_LT(e2.p95, e.p95);
#endif
  }
}

TEST(RglExport, CoatLobeHoldsTheSurfaceReflectance) {
  // A body whose only reflection is its top surface, R_F = 0.05: the lobe's albedo at normal incidence is
  // R_F less the Smith shadowing (under 1% for alpha = 0.03).
  class Mirror : public LambertBody {
   public:
    void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
      std::fill(f.begin(), f.end(), 0.0);
    }
    void SurfaceReflectance(double, std::span<double> r) const override {
      std::fill(r.begin(), r.end(), 0.05);
    }
  };
  const Mirror body;
  const CoatSpec coat{0.03};
  const Vector3 wi(0, 0, 1);
  double albedo = 0;
  std::vector<double> f(body.wavelengths_nm().size());
  // int f cos dw over the hemisphere, in u = sqrt(2 theta / pi) to resolve the peak.
  const int nu = 4000, nphi = 8;
  for (int i = 0; i < nu; ++i) {
    const double u = (i + 0.5) / nu, t = UToTheta(u);
    for (int j = 0; j < nphi; ++j) {
      EvalCoatLobe(body, coat, wi, DirectionFromAngles(t, 2 * kPi * (j + 0.5) / nphi), f);
      albedo += f[0] * std::cos(t) * std::sin(t) * kPi * u * (2 * kPi / nphi) / nu;
    }
  }
  EXPECT_NEAR(albedo, 0.05, 0.05 * 0.01);
  EXPECT_LE(albedo, 0.05);
}

TEST(RglExport, BadOptionsNameWhatIsWrong) {
  const LambertBody body;
  RglOptions o;
  o.resolution = 2;
  EXPECT_EQ(MakeRglBsdf(body, CoatSpec{}, o).status().message(), "resolution: 2 is not in [4, 4096]");
  o.resolution = 4096;
  EXPECT_EQ(MakeRglBsdf(body, CoatSpec{}, o).status().message(),
            "resolution: 4096 needs tables of 86016 MiB; at most 2048 MiB");
  o.resolution = 32;
  EXPECT_EQ(MakeRglBsdf(body, CoatSpec{0.001}, o).status().message(),
            "coat roughness: 0.001 is not in [0.005, 1]");
  // A file without its spectra is refused by name.
  auto file = MakeRglBsdf(body, CoatSpec{}, o);
  ASSERT_TRUE(file.ok());
  std::erase_if(file->fields, [](const TensorField& f) { return f.name == "spectra"; });
  EXPECT_EQ(RglBsdf::Create(*file).status().message(), "no field 'spectra'");
}

}  // namespace
}  // namespace nacre::render
