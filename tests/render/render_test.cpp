// render/: the white furnace, a panel under the sun against the model at each pixel's geometry, ray map
// files (round trip, refusals) and determinism over thread counts, scene validation messages.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "base/hash.h"
#include "model/core/brdf.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/spectra/cie.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"
#include "render/raymap.h"
#include "render/shade.h"
#include "tests/sanitized.h"

namespace nacre::render {
namespace {

// A perfect (lossless Lambertian) diffuser: f = 1 / pi, no mirror part.
class WhiteDiffuser final : public SpectralBrdf {
 public:
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    std::fill(f.begin(), f.end(), kInvPi);
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "white"; }

 private:
  std::vector<double> nm_ = WavelengthGrid::Default().nm();
};

// The fast model of an example paint (data/paints/NAME.json) on 2 threads; null (and a failure) if it cannot
// be made.
std::unique_ptr<fast::FastModel> ExampleModel(const std::string& name) {
  auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/" + name + ".json");
  EXPECT_TRUE(paint.ok()) << paint.status().message();
  if (!paint.ok()) return nullptr;
  fast::FastModelOptions opt;
  opt.threads = 2;
  auto model = fast::FastModel::Create(*paint, opt);
  EXPECT_TRUE(model.ok()) << model.status().message();
  return model.ok() ? std::move(model).value() : nullptr;
}

Scene MustParse(const std::string& json) {
  auto s = ParseScene(json, "");
  EXPECT_TRUE(s.ok()) << s.status().message();
  return std::move(s).value();
}

RayMap MustTrace(const Scene& scene, int threads = 2, double resolution = 0.5) {
  auto env = Environment::Create(scene.light);
  EXPECT_TRUE(env.ok()) << env.status().message();
  auto tracer = Tracer::Create(scene);
  EXPECT_TRUE(tracer.ok()) << tracer.status().message();
  RayMapOptions opt;
  opt.threads = threads;
  opt.resolution_deg = resolution;
  auto map = BuildRayMap(scene, *env, *tracer, opt);
  EXPECT_TRUE(map.ok()) << map.status().message();
  return std::move(map).value();
}

std::string SphereScene(const std::string& camera_position, const std::string& light,
                        int samples_per_pixel = 1) {
  return R"({"schema": "nacre.scene/1",
    "camera": {"position": )" +
         camera_position + R"(, "target": [0, 0, 0], "fov_deg": 40, "width": 40, "height": 30,
               "samples_per_pixel": )" +
         std::to_string(samples_per_pixel) + R"(},
    "light": )" +
         light + R"(,
    "objects": [{"shape": "sphere", "center": [0, 0, 0], "radius": 1, "paint": "p.json"}]})";
}

// The white furnace: a perfect diffuser under uniform radiance 1 reads 1 in every channel of every pixel
// (the background is the environment itself), seen from any side. The cosine-weighted light directions
// integrate a constant BRDF exactly, so this checks the weights, the RGB -> spectrum -> XYZ -> RGB path and
// the normalisation, not the sampling noise (a paint's BRDF is not constant: the paint furnace below).
TEST(RenderTest, WhiteFurnaceReadsOneEverywhere) {
  const WhiteDiffuser white;
  for (const char* pos : {"[0, 0.6, 4]", "[3, -2, 1]", "[0, 4, 0.01]"}) {
    const RayMap map =
        MustTrace(MustParse(SphereScene(pos, R"({"environment": {"builtin": "uniform"}, "samples": 8})")));
    const SpectralBrdf* models[] = {&white};
    SpectralImage spectral;
    auto img = Shade(map, models, 2, nullptr, &spectral);
    ASSERT_TRUE(img.ok()) << img.status().message();
    // The spectral layers: D65 of luminance 1 cd/m^2 at every pixel.
    const size_t nw = spectral.nm.size();
    ASSERT_EQ(spectral.values.size(), img->rgb.size() / 3 * nw);
    for (size_t i = 0; i < spectral.values.size(); ++i)
      ASSERT_NEAR(spectral.values[i] / D65RadiancePerCandela(spectral.nm[i % nw]), 1.0, 1e-3)
          << pos << " value " << i;
    int hits = 0;
    for (size_t p = 0; p < map.pixel_begin.size() - 1; ++p)
      hits += map.pixel_begin[p + 1] > map.pixel_begin[p];
    EXPECT_GT(hits, 200) << pos;  // the sphere covers part of the image
    for (size_t i = 0; i < img->rgb.size(); ++i) ASSERT_NEAR(img->rgb[i], 1.0, 1e-3) << pos << " value " << i;
  }
}

// A lossless paint over a white substrate (a clear coat of index 1.5, no absorption, over a lambertian
// albedo-1 substrate) under uniform radiance 1: the BRDF's cosine integral plus the clear coat's mirror
// reflection is 1 at every viewing angle (the model's own totals, checked below to 1e-4), so every pixel
// reads 1, from any side, to 1e-3. Each light sample is evaluated at its own directions here (resolution
// 0.01°). The cosine-weighted directions are exact only for a constant BRDF: the worst pixel was 1.1e-3
// off with 256 light directions, and 1.5e-4 with the 1024 used here (the same with 2048: the rest is the
// model's own energy balance, 1e-4). With the default 0.5° merging of directions (each sample evaluated
// at its cell's first directions) it was 3.6e-3, near the silhouette where the clear coat's Fresnel
// factor changes fastest (docs/render.md).
TEST(RenderTest, LosslessPaintFurnace) {
  const std::string paint_json = R"({"schema": "nacre.paint/1", "name": "lossless",
    "layers": [{"name": "clear", "thickness_um": 30, "binder": {"n": 1.5}}],
    "substrate": {"kind": "lambertian", "albedo": 1}})";
  auto paint = ParsePaint(paint_json);
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  fast::FastModelOptions opt;
  opt.threads = 2;
  auto model = fast::FastModel::Create(*paint, opt);
  ASSERT_TRUE(model.ok());
  for (double theta : {0.0, 0.7, 1.3}) {
    const fast::FastTotals totals = (*model)->Totals(theta);
    for (double r : totals.r_sci) ASSERT_NEAR(r, 1.0, 1e-4) << "the paint is not lossless at " << theta;
  }
#ifdef NACRE_SANITIZED
  // Each view costs 30 s under the sanitizers (a 0.01° ray map of 1024 samples a pixel): one view there,
  // the grazing one; all three in the Release pass.
  const std::vector<const char*> positions = {"[0, 4, 0.01]"};
#else
  const std::vector<const char*> positions = {"[0, 0.6, 4]", "[3, -2, 1]", "[0, 4, 0.01]"};
#endif
  for (const char* pos : positions) {
    const RayMap map = MustTrace(
        MustParse(SphereScene(pos, R"({"environment": {"builtin": "uniform"}, "samples": 1024})")), 2, 0.01);
    const SpectralBrdf* models[] = {model->get()};
    auto img = Shade(map, models, 2);
    ASSERT_TRUE(img.ok());
    double worst = 0;
    for (float v : img->rgb) worst = std::max(worst, std::abs(v - 1.0));
    EXPECT_LT(worst, 1e-3) << pos;
    std::printf("lossless paint furnace from %s: worst |pixel - 1| = %.2e\n", pos, worst);
  }
}

// A panel lit by the sun alone: the ratio between two pixels equals the ratio of the model's Y (of R = pi f,
// D65, 2°; what `nacre brdf --output xyz --observer 2` prints) at their geometries, computed here from the
// camera ray through each pixel's centre, to 1e-3.
TEST(RenderTest, PanelUnderTheSunFollowsTheBrdf) {
  const std::string json = R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 2, 3], "target": [0, 0, 0], "fov_deg": 30, "width": 32, "height": 24, "samples_per_pixel": 16},
    "light": {"environment": {"builtin": "uniform", "radiance": 0},
              "sun": {"direction": [0.3, 0.8, -0.5], "angular_diameter_deg": 0.01, "illuminance_lux": 1000}, "samples": 4},
    "objects": [{"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8], "paint": "p.json"}]})";
  const Scene scene = MustParse(json);
  const RayMap map = MustTrace(scene, 2, 0.05);
  const std::unique_ptr<fast::FastModel> model = ExampleModel("solid_blue");
  ASSERT_NE(model, nullptr);
  const SpectralBrdf* models[] = {model.get()};
  auto img = Shade(map, models, 2);
  ASSERT_TRUE(img.ok());

  // The panel's frame: x = world x, y = world -z, z = the normal (world y).
  const auto local = [](const Vec3& w) { return Vector3(w.x(), -w.z(), w.y()); };
  const Camera& cam = scene.camera;
  const Vec3 f = (cam.target - cam.position).normalized(), r = f.cross(cam.up).normalized(), u = r.cross(f);
  const double th = std::tan(Radians(cam.fov_deg) / 2), aspect = double(cam.width) / cam.height;
  const Colorimetry col =
      Colorimetry::Create(WavelengthGrid::Default(), Illuminant::kD65, Observer::k2Deg).value();
  std::vector<double> pixel_y, model_y;
  for (auto [x, y] : {std::pair{3, 4}, {16, 12}, {28, 20}, {5, 21}, {26, 2}}) {
    const Vec3 d =
        (f + (2 * (x + 0.5) / cam.width - 1) * th * aspect * r + (1 - 2 * (y + 0.5) / cam.height) * th * u)
            .normalized();
    ASSERT_LT(d.y(), 0);
    const SpectralBrdf::Query q{local(scene.light.sun.direction).normalized(), local(-d)};
    std::vector<double> fv(41);
    model->EvalBatch({&q, 1}, fv, {});
    for (double& v : fv) v *= kPi;
    model_y.push_back(col.ToXyz(fv).Y);
    const float* p = &img->rgb[(size_t(y) * cam.width + size_t(x)) * 3];
    pixel_y.push_back(Luminance({p[0], p[1], p[2]}));
  }
  for (size_t i = 1; i < pixel_y.size(); ++i)
    EXPECT_NEAR((pixel_y[i] / pixel_y[0]) / (model_y[i] / model_y[0]), 1.0, 1e-3) << "pixel " << i;
}

Scene SplitSphereOnPanel(const std::string& environment) {
  return MustParse(R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 0.6, 4], "target": [0, 0, 0], "fov_deg": 35, "width": 48, "height": 36, "samples_per_pixel": 2},
    "light": {"environment": )" +
                   environment + R"(, "sun": {"direction": [0.3, 0.8, 0.5]}, "samples": 8},
    "objects": [{"shape": "split_sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json", "paint_b": "b.json"},
                {"shape": "panel", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [6, 6], "material": "grey"}]})");
}

TEST(RenderTest, RayMapIsTheSameOnAnyThreadCountAndSurvivesItsFile) {
  const Scene scene = SplitSphereOnPanel(R"({"builtin": "booth"})");
  const RayMap one = MustTrace(scene, 1), three = MustTrace(scene, 3);
  EXPECT_TRUE(one == three);
  ASSERT_EQ(one.slots.size(), 2u);
  EXPECT_FALSE(one.slots[0].is_b);
  EXPECT_TRUE(one.slots[1].is_b);
  const std::string path = testing::TempDir() + "/render_test.raymap";
  ASSERT_TRUE(WriteRayMap(one, path).ok());
  auto back = ReadRayMap(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_TRUE(*back == one);

  std::string bytes = SerializeRayMap(one);
  std::string other = bytes;
  other[8] = 1;  // the version before the light's basis
  EXPECT_EQ(ParseRayMap(other, "m").status().message(),
            "m: ray map version 1; this nacre reads version 3 (rebuild it with nacre raymap)");
  other = bytes;
  other[bytes.size() / 2] ^= 0x10;
  EXPECT_EQ(ParseRayMap(other, "m").status().message(), "m: corrupt: the checksum does not match the data");
  EXPECT_NE(ParseRayMap(bytes.substr(0, bytes.size() - 7), "m").status().message().find("m: truncated: "),
            std::string::npos);
  EXPECT_NE(ParseRayMap("GIF89a", "m").status().message().find("m: not a Nacre ray map"), std::string::npos);
}

// The shadow of a black sphere on a grey panel, under the sun alone at 45° from the zenith toward +x: the
// panel point (-1.18, -1, 0) seen by pixel (14, 20) has the sphere between it and the sun (the line toward
// the sun passes 0.13 from the centre), the corner pixel (2, 2) sees a lit point.
TEST(RenderTest, ObjectsShadowEachOther) {
  const Scene scene = MustParse(R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 6, 0.01], "target": [0, 0, 0], "fov_deg": 60, "width": 41, "height": 41},
    "light": {"environment": {"builtin": "uniform", "radiance": 0}, "sun": {"direction": [1, 1, 0]}, "samples": 4},
    "objects": [{"shape": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "black"},
                {"shape": "panel", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [8, 8], "material": "grey"}]})");
  const RayMap map = MustTrace(scene);
  const auto y_at = [&](int x, int y) { return map.base[(size_t(y) * 41 + size_t(x)) * 3 + 1]; };
  const float lit = y_at(2, 2), shadow = y_at(14, 20);
  // One sun sample lies anywhere in the 0.53° disc: cos(theta_i) = cos 45° within +-0.46 % (tan 45° x
  // 0.265°).
  EXPECT_NEAR(lit, kGreyAlbedo / kPi * 1e5 * std::cos(kPi / 4), 4.7e-3 * lit);
  EXPECT_EQ(shadow, 0.0f);
}

TEST(RenderTest, SceneErrorsNameTheJsonPath) {
  const auto error = [](const std::string& json) {
    auto s = ParseScene(json, "");
    return s.ok() ? std::string("ok") : s.status().message();
  };
  const std::string head =
      R"({"schema": "nacre.scene/1", "light": {"environment": {"builtin": "uniform"}}, )";
  EXPECT_EQ(error(head + R"("camera": {"width": 1e6}, "objects": [{"shape": "sphere"}]})"),
            "camera.width: 1e+06 is outside [1, 16384]");
  EXPECT_EQ(error(head + R"("objects": [{"shape": "sphere", "colour": 1}]})"),
            "objects[0].colour: unknown field; expected one of: shape, center, radius, paint, material");
  EXPECT_EQ(error(head + R"("objects": [{"shape": "cube"}]})"),
            "objects[0].shape: 'cube' is not one of the expected sphere, split_sphere, panel, mesh");
  EXPECT_EQ(error(head + R"("objects": [{"shape": "sphere", "radius": -1}]})"),
            "objects[0].radius: -1 is outside (0, 1e+06]");
  EXPECT_EQ(error(head + R"("objects": [{"shape": "split_sphere", "paint": "a.json"}]})"),
            "objects[0].paint_b: missing; expected a non-empty string");
  EXPECT_EQ(
      error(
          R"({"schema": "nacre.scene/1", "light": {"environment": {"builtin": "sky", "radiance": 2}}, "objects": [{"shape": "sphere"}]})"),
      "light.environment.radiance: only for the builtin uniform environment");
  EXPECT_EQ(
      error(
          head +
          R"("camera": {"width": 16384, "height": 16384, "samples_per_pixel": 64}, "objects": [{"shape": "sphere"}]})")
          .rfind("camera: width x height x samples_per_pixel x (light.samples + 2) = ", 0),
      0u);
}

// D65 of 1 cd/m^2 in W m^-2 sr^-1 nm^-1: 683 lm/W x sum L ybar = 1 at 1 nm (CIE 15:2004's photometric
// definition with the 1931 observer), here summed again from the tables.
// Found by the fuzzers: a number beyond a double ended in an uncaught exception; an empty vector in a ray
// map passed a null pointer to memcpy.
TEST(RenderTest, FuzzerFindingsAreRefusedOrRoundTrip) {
  auto s = ParseScene("\n8E8888\n", "");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().message(),
            "line 2, column 1: JSON number '8E8888' is out of range; expected a finite number");
  RayMap empty;  // one pixel that sees no painted surface: no slots, entries or light samples
  empty.width = empty.height = 1;
  empty.base = {0, 0, 0};
  empty.pixel_begin = {0, 0};
  auto back = ParseRayMap(SerializeRayMap(empty), "m");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(*back, empty);
}

TEST(RenderTest, SpectralLayersAreInWattsOfOneCandela) {
  const CmfTable& cmf = StandardObserverTable(Observer::k2Deg);
  double y = 0;
  for (size_t i = 0; i < cmf.nm.size(); ++i)
    if (cmf.nm[i] >= 360 && cmf.nm[i] <= 780) y += 683 * D65RadiancePerCandela(cmf.nm[i]) * cmf.ybar[i];
  EXPECT_NEAR(y, 1.0, 1e-12);
  EXPECT_EQ(SpectralChannelName(550), "S0.550,000000nm");
  EXPECT_EQ(SpectralChannelName(402.5), "S0.402,500000nm");
}

TEST(RenderTest, ObjIndicesOutOfRangeAreRefused) {
  const std::string path = testing::TempDir() + "/render_test_bad.obj";
  std::ofstream(path) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n";
  auto mesh = LoadObj(path);
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().message(), path + ": face 2 uses vertex 9; expected an index in [1, 3]");
}

// RGB (1, 1, 1) upsamples to exactly D65 (the basis sums to 1), and each basis spectrum's colour is its
// own primary.
TEST(RenderTest, RgbUpsamplingRoundTrips) {
  const std::vector<double> nm = WavelengthGrid::Default().nm();
  const std::vector<double> b = RgbBasisSpectra(nm);
  for (size_t l = 0; l < nm.size(); ++l)
    EXPECT_NEAR(b[l] + b[nm.size() + l] + b[2 * nm.size() + l], 1.0, 1e-12);
  const Colorimetry col =
      Colorimetry::Create(WavelengthGrid::Default(), Illuminant::kD65, Observer::k2Deg).value();
  for (int c = 0; c < 3; ++c) {
    const Rgb rgb = XyzToLinearSrgb(
        col.ToXyz(std::span<const double>(b.data() + size_t(c) * nm.size(), nm.size())), col.white());
    EXPECT_NEAR(rgb.r, c == 0, 1e-12);
    EXPECT_NEAR(rgb.g, c == 1, 1e-12);
    EXPECT_NEAR(rgb.b, c == 2, 1e-12);
  }
}

}  // namespace
}  // namespace nacre::render

namespace nacre::render {
namespace {

// The preview's tone map at EV 0: RGB (1, 1, 1) has Y = 1, so 1 / (1 + 1) = 0.5, which sRGB encodes as
// 1.055 x 0.5^(1/2.4) - 0.055 = 0.7354 (IEC 61966-2-1 §5.2), 188 of 255; black stays 0; a 2^-8 grey
// becomes 1/257, above the curve's linear segment (0.0031308); at EV 1 white maps to 2 / 3.
TEST(RenderTest, ToneMapFollowsReinhardAndSrgb) {
  Image img;
  img.width = 3;
  img.height = 1;
  img.rgb = {1, 1, 1, 0, 0, 0, 1.0f / 256, 1.0f / 256, 1.0f / 256};
  const double ev = 0;
  const auto out = ToneMap(img, &ev);
  EXPECT_EQ(out[0], 188);
  EXPECT_EQ(out[3], 0);
  const double grey = 1.0 / 256 / (1 + 1.0 / 256);
  EXPECT_EQ(out[6], std::lround(255 * (1.055 * std::pow(grey, 1 / 2.4) - 0.055)));
  const double ev2 = 1;
  EXPECT_EQ(ToneMap(img, &ev2)[0], std::lround(255 * (1.055 * std::pow(2.0 / 3, 1 / 2.4) - 0.055)));
}

}  // namespace
}  // namespace nacre::render

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>

namespace nacre::render {
namespace {

// Importance sampling of the environment's residual: the pdf is the residual's luminance over its total,
// per steradian, so that every sample's luminance / pdf is that total, and the direction drawn lies in the
// pixel whose radiance the sample reports.
TEST(RenderTest, EnvironmentSamplesCarryTheirExactPdf) {
  LightSpec light;
  light.environment.builtin = Builtin::kBooth;
  light.environment.rotation_deg = 30;
  const Environment env = Environment::Create(light).value();
  ASSERT_TRUE(env.has_residual());
  double total = 0;  // the residual's luminance integrated over the sphere, pixel by pixel
  for (int j = 0; j < env.height(); ++j) {
    const double omega =
        (2 * kPi / env.width()) * (std::cos(j * kPi / env.height()) - std::cos((j + 1) * kPi / env.height()));
    for (int i = 0; i < env.width(); ++i) {
      const double theta = (j + 0.5) * kPi / env.height(),
                   phi = ((i + 0.5) / env.width() - 0.5) * 2 * kPi + Radians(30);
      const Vec3 d(std::sin(theta) * std::sin(phi), std::cos(theta), -std::sin(theta) * std::cos(phi));
      const LightValues l = env.Radiance(d);
      total +=
          Luminance({l[0] - env.constant()[0], l[1] - env.constant()[1], l[2] - env.constant()[2]}) * omega;
    }
  }
  for (int k = 0; k < 1000; ++k) {
    const Environment::Sample s = env.SampleResidual((k + 0.5) / 1000, std::fmod(k * 0.618034, 1.0));
    ASSERT_GT(s.pdf, 0);
    EXPECT_NEAR(Luminance({s.residual[0], s.residual[1], s.residual[2]}) / s.pdf, total, 1e-6 * total) << k;
    EXPECT_NEAR(s.luminance / s.pdf, total, 1e-6 * total) << k;
    const LightValues l = env.Radiance(s.dir);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(l[size_t(c)] - env.constant()[size_t(c)], s.residual[size_t(c)], 1e-3) << k;
  }
}

// An EXR without R, G, B is refused naming the channel.
TEST(RenderTest, EnvironmentWithoutRgbIsRefused) {
  const std::string path = testing::TempDir() + "/render_test_y.exr";
  {
    Imf::Header header(8, 4);
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(path.c_str(), header);
    std::vector<float> y(32, 1.0f);
    Imf::FrameBuffer fb;
    fb.insert("Y",
              Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(y.data()), sizeof(float), 8 * sizeof(float)));
    file.setFrameBuffer(fb);
    file.writePixels(4);
  }
  EXPECT_EQ(LoadEnvironmentExr(path, 1, 0).status().message(),
            path +
                ": no R channel and no spectral channels; expected an RGB OpenEXR image or a spectral one "
                "(S0.<wavelength>nm channels, Spectral OpenEXR)");
}

// A panel and the same panel as an OBJ mesh of 20,000 triangles in the BVH: every ray hits both at the same
// distance with the same normal, or neither.
TEST(RenderTest, MeshBvhHitsWhatThePanelHits) {
  const std::string path = testing::TempDir() + "/render_test_grid.obj";
  {
    std::ofstream obj(path);
    const int n = 100;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) obj << "v " << -1 + 2.0 * i / n << " 0 " << -1 + 2.0 * j / n << "\n";
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int a = i * (n + 1) + j + 1, b = a + n + 1;
        obj << "f " << a << ' ' << b << ' ' << b + 1 << "\nf " << a << ' ' << b + 1 << ' ' << a + 1 << "\n";
      }
  }
  const std::string head =
      R"({"schema": "nacre.scene/1", "light": {"environment": {"builtin": "uniform"}}, "objects": [)";
  const Tracer panel =
      Tracer::Create(
          MustParse(head +
                    R"({"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [2, 2]}]})"))
          .value();
  const Tracer mesh =
      Tracer::Create(MustParse(head + R"({"shape": "mesh", "file": ")" + path + R"("}]})")).value();
  ASSERT_EQ(mesh.triangle_count(), 20000u);
  int hits = 0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 o(0.3 * std::sin(k), 2 + std::cos(0.7 * k), 0.5);
    const Vec3 target(1.3 * std::sin(1.9 * k), 0, 1.3 * std::cos(2.3 * k));
    const Vec3 d = (target - o).normalized();
    Hit hp, hm;
    const bool a = panel.Intersect(o, d, 1e30, &hp), b = mesh.Intersect(o, d, 1e30, &hm);
    ASSERT_EQ(a, b) << k;
    if (!a) continue;
    ++hits;
    EXPECT_NEAR(hp.t, hm.t, 1e-9) << k;
    EXPECT_NEAR(hp.normal.dot(hm.normal), 1.0, 1e-12) << k;
    EXPECT_EQ(panel.Occluded(o, d, 1e30), mesh.Occluded(o, d, 1e30));
  }
  EXPECT_GT(hits, 500);
}

}  // namespace
}  // namespace nacre::render

namespace nacre::render {
namespace {

class BlackBrdf final : public SpectralBrdf {
 public:
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    std::fill(f.begin(), f.end(), 0.0);
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "black"; }

 private:
  std::vector<double> nm_ = WavelengthGrid::Default().nm();
};

// A split sphere seen from an oblique camera: `paint` on the left half of the image of the sphere,
// `paint_b` on the right, whichever way the camera looks at it (here a white diffuser against black, under
// uniform radiance 1: 1 on the left, 0 on the right, at a pixel 5 columns either side of the centre).
TEST(RenderTest, SplitSphereHalvesAreAsTheCameraSeesThem) {
  for (const char* pos : {"[0, 0.6, 4]", "[3, 1, -3]"}) {
    const Scene scene = MustParse(R"({"schema": "nacre.scene/1",
      "camera": {"position": )" + std::string(pos) +
                                  R"(, "target": [0, 0, 0], "fov_deg": 40, "width": 41, "height": 31},
      "light": {"environment": {"builtin": "uniform"}, "samples": 4},
      "objects": [{"shape": "split_sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json", "paint_b": "b.json"}]})");
    const RayMap map = MustTrace(scene);
    const WhiteDiffuser white;
    const BlackBrdf black;
    std::vector<const SpectralBrdf*> models;
    for (const PaintSlot& s : map.slots)
      models.push_back(s.is_b ? static_cast<const SpectralBrdf*>(&black) : &white);
    const Image img = Shade(map, models, 1).value();
    EXPECT_NEAR(img.rgb[(15 * 41 + 15) * 3 + 1], 1.0, 1e-3) << pos;
    EXPECT_NEAR(img.rgb[(15 * 41 + 25) * 3 + 1], 0.0, 1e-6) << pos;
  }
}

}  // namespace
}  // namespace nacre::render

namespace nacre::render {
namespace {

// The booth's level: a grey (albedo 0.5) panel facing up, seen from above, reads 0.5 x 2000 lx / pi
// (kBoothIlluminanceLux on a horizontal surface) on average over its central pixels, to the sampling noise
// (the strip lights' samples carry luminance / pdf = their total, so only cos(theta_i) varies: measured
// 1.4e-3 low on 2026-12-20; 1 % allowed).
TEST(RenderTest, BoothLightsAHorizontalSurfaceAtItsIlluminance) {
  const Scene scene = MustParse(R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 5, 0.001], "target": [0, 0, 0], "fov_deg": 20, "width": 21, "height": 21},
    "light": {"environment": {"builtin": "booth"}, "samples": 16},
    "objects": [{"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [100, 100], "material": "grey"}]})");
  const RayMap map = MustTrace(scene);
  double sum = 0;
  int n = 0;
  for (int y = 5; y <= 15; ++y)
    for (int x = 5; x <= 15; ++x, ++n) sum += map.base[(size_t(y) * 21 + size_t(x)) * 3 + 1];
  EXPECT_NEAR(sum / n, kGreyAlbedo * kBoothIlluminanceLux / kPi,
              0.01 * kGreyAlbedo * kBoothIlluminanceLux / kPi);
}

}  // namespace
}  // namespace nacre::render

namespace nacre::render {
namespace {

// Bytes of the payload changed and the checksum made to match again: the parser refuses the file as corrupt
// or reads a ray map that shades without fault (never a crash; the sanitizer build runs this too).
TEST(RenderTest, RayMapsWithMatchingChecksumsButBadDataAreRefusedOrHarmless) {
  const RayMap map = MustTrace(SplitSphereOnPanel(R"({"builtin": "uniform"})"));
  const std::string bytes = SerializeRayMap(map);
  const WhiteDiffuser white;
  uint64_t state = 7;
  int refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string b = bytes;
    for (int k = 0; k < 1 + trial % 4; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const size_t at = 32 + (state >> 33) % (b.size() - 32);
      b[at] = static_cast<char>(b[at] ^ (1 << ((state >> 20) % 8)));
    }
    const uint64_t sum = Fnv1a64(std::string_view(b).substr(32));
    std::memcpy(b.data() + 24, &sum, sizeof sum);
    auto parsed = ParseRayMap(b, "m");
    if (!parsed.ok()) {
      EXPECT_EQ(parsed.status().message().rfind("m: corrupt: ", 0), 0u) << parsed.status().message();
      ++refused;
      continue;
    }
    std::vector<const SpectralBrdf*> models(parsed->slots.size(), &white);
    EXPECT_TRUE(Shade(*parsed, models, 1).ok());
  }
  EXPECT_GT(refused, 0);
}

}  // namespace
}  // namespace nacre::render

#include <ImfStringAttribute.h>

namespace nacre::render {
namespace {

// Spectral OpenEXR environments (docs/render.md, "Spectral environments").

// Writes a lat-long image in the Spectral OpenEXR layout: channel names[c] holds radiance(i, j, nm[c])
// (W m^-2 sr^-1 nm^-1) at column i, row j; `units` is the emissiveUnits attribute.
template <typename F>
void WriteSpectralExr(const std::string& path, int width, int height, const std::vector<double>& nm,
                      const std::vector<std::string>& names, F&& radiance,
                      const std::string& units = "W.m^-2.sr^-1") {
  Imf::Header header(width, height);
  for (const std::string& n : names) header.channels().insert(n, Imf::Channel(Imf::FLOAT));
  header.insert("spectralLayoutVersion", Imf::StringAttribute("1.0"));
  header.insert("emissiveUnits", Imf::StringAttribute(units));
  const size_t nc = names.size();
  std::vector<float> v(size_t(width) * height * nc);
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i)
      for (size_t c = 0; c < nc; ++c)
        v[(size_t(j) * width + i) * nc + c] = static_cast<float>(radiance(i, j, nm[c]));
  Imf::OutputFile file(path.c_str(), header);
  Imf::FrameBuffer fb;
  for (size_t c = 0; c < nc; ++c)
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v.data() + c), nc * sizeof(float),
                                   nc * sizeof(float) * size_t(width)));
  file.setFrameBuffer(fb);
  file.writePixels(height);
}

std::vector<double> Range(double start, double stop, double step) {
  std::vector<double> v;
  for (double x = start; x <= stop + 1e-9; x += step) v.push_back(x);
  return v;
}

std::vector<std::string> Names(const std::vector<double>& nm) {
  std::vector<std::string> n;
  for (double x : nm) n.push_back(SpectralChannelName(x));
  return n;
}

// A Lambertian BRDF of a spectral reflectance rho(lambda) = 0.2 + 0.6 (lambda - 380) / 400: f = rho / pi.
class RampDiffuser final : public SpectralBrdf {
 public:
  static double Rho(double nm) { return 0.2 + 0.6 * (nm - 380) / 400; }
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    for (size_t l = 0; l < f.size(); ++l) f[l] = Rho(nm_[l]) / kPi;
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "ramp"; }

 private:
  std::vector<double> nm_ = WavelengthGrid::Default().nm();
};

std::string FileScene(const std::string& exr, const std::string& sun, int samples) {
  return R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 0.6, 4], "target": [0, 0, 0], "fov_deg": 40, "width": 32, "height": 24, "samples_per_pixel": 2},
    "light": {"environment": {"file": ")" +
         exr + R"("}, )" + sun + R"("samples": )" + std::to_string(samples) + R"(},
    "objects": [{"shape": "sphere", "center": [0, 0, 0], "radius": 1, "paint": "p.json"},
                {"shape": "panel", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [6, 6], "material": "grey"}]})";
}

// A spectral file holding D65 of 1 cd/m^2 (D65RadiancePerCandela) at every texel renders as the RGB file of
// (1, 1, 1) (the project's definition of the RGB scale), pixel by pixel to 1e-3, with the sun, a grey panel
// and, on the sphere, the perfect diffuser and a real paint (solid_blue); the spectral layers too. Its
// basis is the D65 white alone.
TEST(RenderTest, SpectralD65EnvironmentRendersAsRgbWhite) {
  const std::string dir = testing::TempDir();
  const std::vector<double> nm = Range(360, 830, 5);
  WriteSpectralExr(dir + "/render_test_d65.exr", 16, 8, nm, Names(nm),
                   [](int, int, double l) { return D65RadiancePerCandela(l); });
  {
    Imf::Header header(16, 8);
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    std::vector<float> one(16 * 8, 1.0f);
    Imf::OutputFile file((dir + "/render_test_white.exr").c_str(), header);
    Imf::FrameBuffer fb;
    for (const char* c : {"R", "G", "B"})
      fb.insert(
          c, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(one.data()), sizeof(float), 16 * sizeof(float)));
    file.setFrameBuffer(fb);
    file.writePixels(8);
  }
  const std::string sun = R"("sun": {"direction": [0.3, 0.8, 0.5], "illuminance_lux": 3}, )";
  const RayMap spectral_map = MustTrace(MustParse(FileScene(dir + "/render_test_d65.exr", sun, 8)));
  const RayMap rgb_map = MustTrace(MustParse(FileScene(dir + "/render_test_white.exr", sun, 8)));
  ASSERT_EQ(spectral_map.light.channels(), 1u);
  EXPECT_LT(spectral_map.light.residual, 1e-6);
  ASSERT_TRUE(rgb_map.light.rgb());
  ASSERT_EQ(spectral_map.sample_entry, rgb_map.sample_entry);
  const std::unique_ptr<fast::FastModel> blue = ExampleModel("solid_blue");
  ASSERT_NE(blue, nullptr);
  const WhiteDiffuser white;
  for (const SpectralBrdf* model :
       {static_cast<const SpectralBrdf*>(&white), static_cast<const SpectralBrdf*>(blue.get())}) {
    const SpectralBrdf* models[] = {model};
    SpectralImage sa, sb;
    const Image a = Shade(spectral_map, models, 2, nullptr, &sa).value(),
                b = Shade(rgb_map, models, 2, nullptr, &sb).value();
    for (size_t i = 0; i < a.rgb.size(); ++i)
      ASSERT_NEAR(a.rgb[i], b.rgb[i], 1e-3 * std::max(1.0f, std::abs(b.rgb[i])))
          << model->Name() << " value " << i;
    for (size_t i = 0; i < sa.values.size(); ++i)
      ASSERT_NEAR(sa.values[i], sb.values[i], 1e-3 * std::max(1e-3f, std::abs(sb.values[i])))
          << model->Name() << " value " << i;
  }
}

// Two narrow-band lights: the upper hemisphere a Gaussian at 600 nm (sigma 20 nm), the lower one at 450 nm
// (sigma 12 nm), on wavelengths that are not the model's (377.5, 382.5, ... 802.5 nm, and 1000 nm, which
// an EXR lists before 377.5 as its channels go by name). A panel facing up, of the ramp diffuser, sees
// the upper light only: its radiance is rho(lambda) L_up(lambda), L_up interpolated linearly to the
// model's wavelengths, and its RGB the CIE sums of that (Colorimetry, D65 2°, to linear sRGB). With 256
// light directions the residual's samples leave noise on cos theta_i: measured (2026-12-20) at most 7.5e-4
// of the red channel at a pixel (2e-3 allowed) and 3e-5 on the panel's mean (2e-4 allowed). Its basis:
// 4 spectra (white, the smallest spectrum, two components), residual 2e-8.
TEST(RenderTest, ColouredSpectralEnvironmentEqualsTheDirectIntegral) {
  const std::string path = testing::TempDir() + "/render_test_two.exr";
  std::vector<double> nm = Range(377.5, 802.5, 5);
  nm.push_back(1000);
  const auto up = [](double l) { return 0.01 * std::exp(-0.5 * std::pow((l - 600) / 20, 2)) + 2e-5; };
  const auto down = [](double l) { return 0.02 * std::exp(-0.5 * std::pow((l - 450) / 12, 2)) + 1e-5; };
  const int w = 64, h = 32;
  WriteSpectralExr(path, w, h, nm, Names(nm),
                   [&](int, int j, double l) { return j < h / 2 ? up(l) : down(l); });
  const Scene scene = MustParse(R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 5, 0.001], "target": [0, 0, 0], "fov_deg": 20, "width": 21, "height": 21},
    "light": {"environment": {"file": ")" +
                                path + R"("}, "samples": 256},
    "objects": [{"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [100, 100], "paint": "p.json"}]})");
  const RayMap map = MustTrace(scene);
  std::cout << "two-colour image: " << map.light.channels() << " basis spectra, relative residual "
            << map.light.residual << "\n";
  EXPECT_EQ(map.light.channels(), 4u);
  EXPECT_LT(map.light.residual, 1e-6);
  const RampDiffuser ramp;
  const SpectralBrdf* models[] = {&ramp};
  const Image img = Shade(map, models, 2).value();
  // The direct integral: rho x L_up / D65 of 1 cd/m^2 at the model's wavelengths, as a reflectance.
  const std::vector<double> grid = WavelengthGrid::Default().nm();
  std::vector<double> q(grid.size());
  for (size_t l = 0; l < grid.size(); ++l) {
    const double lo = 377.5 + 5 * std::floor((grid[l] - 377.5) / 5), t = (grid[l] - lo) / 5;
    q[l] = RampDiffuser::Rho(grid[l]) * ((1 - t) * up(lo) + t * up(lo + 5)) / D65RadiancePerCandela(grid[l]);
  }
  const Colorimetry col =
      Colorimetry::Create(WavelengthGrid::Default(), Illuminant::kD65, Observer::k2Deg).value();
  const Rgb want = XyzToLinearSrgb(col.ToXyz(q), col.white());
  ASSERT_GT(want.r, 0.1);
  double worst = 0;
  std::array<double, 3> mean{};
  const size_t n = img.rgb.size() / 3;
  for (size_t p = 0; p < n; ++p)
    for (int c = 0; c < 3; ++c) {
      const double v = c == 0   ? want.r
                       : c == 1 ? want.g
                                : want.b,
                   e = (img.rgb[3 * p + size_t(c)] - v) / want.r;
      worst = std::max(worst, std::abs(e));
      mean[size_t(c)] += e / double(n);
    }
  std::cout << "worst pixel error relative to the red channel: " << worst << ", of the mean: " << mean[0]
            << " " << mean[1] << " " << mean[2] << "\n";
  EXPECT_LT(worst, 2e-3);
  for (double m : mean) EXPECT_LT(std::abs(m), 2e-4);

  // The ray map's file keeps the basis; the same on any thread count; shading the copy gives the same image.
  EXPECT_TRUE(MustTrace(scene, 1) == map);
  auto back = ParseRayMap(SerializeRayMap(map), "m");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_TRUE(*back == map);
  EXPECT_EQ(Shade(*back, models, 1).value().rgb, img.rgb);
}

// A rainbow (each row a Gaussian of sigma 10 nm at its own wavelength, 380 to 780 nm down the image) has
// no small basis: it gets the most, kMaxLightChannels, and reports the residual it reached (measured
// 0.55 on 2026-12-20); the sampler still sees each texel's luminance.
TEST(RenderTest, SpectralBasisStopsAtItsLimitAndSaysHowFar) {
  const std::string path = testing::TempDir() + "/render_test_rainbow.exr";
  const std::vector<double> nm = Range(370, 790, 2);
  const int w = 64, h = 32;
  WriteSpectralExr(path, w, h, nm, Names(nm), [&](int, int j, double l) {
    return 0.01 * std::exp(-0.5 * std::pow((l - (380 + 400.0 * j / (h - 1))) / 10, 2));
  });
  const Environment env = LoadEnvironmentExr(path, 1, 0).value();
  std::cout << "rainbow: " << env.channels() << " basis spectra, relative residual " << env.basis().residual
            << "\n";
  EXPECT_EQ(env.channels(), kMaxLightChannels);
  EXPECT_GT(env.basis().residual, kBasisResidual);
  EXPECT_LT(env.basis().residual, 0.6);
  ASSERT_TRUE(env.has_residual());
  for (int k = 0; k < 100; ++k) {
    const Environment::Sample s = env.SampleResidual((k + 0.5) / 100, std::fmod(k * 0.618034, 1.0));
    ASSERT_GT(s.pdf, 0);
    ASSERT_GT(s.luminance, 0);
  }
}

// Spectral files that cannot be read as they claim are refused with one line naming what is wrong.
TEST(RenderTest, MalformedSpectralEnvironmentsAreRefused) {
  const std::string path = testing::TempDir() + "/render_test_bad_spectral.exr";
  const auto error = [&](const std::vector<double>& nm, const std::vector<std::string>& names,
                         const std::string& units = "W.m^-2.sr^-1") {
    WriteSpectralExr(
        path, 8, 4, nm, names, [](int, int, double) { return 0.01; }, units);
    auto env = LoadEnvironmentExr(path, 1, 0);
    return env.ok() ? std::string("ok") : env.status().message();
  };
  std::vector<double> nm = Range(380, 780, 20);
  std::vector<std::string> names = Names(nm);
  EXPECT_EQ(error(nm, names), "ok");
  for (const std::string bad :
       {"S0.5a0,000000nm", "S0.550,0,0nm", "S0.-550nm", "S0.nm", "S0.550,0um", "S0.550"}) {
    std::vector<std::string> n = names;
    n[5] = bad;
    EXPECT_EQ(error(nm, n), path + ": channel " + bad +
                                " is not a Spectral OpenEXR emissive channel; expected "
                                "S0.<wavelength>nm with a decimal comma, such as S0.550,000000nm")
        << bad;
  }
  std::vector<std::string> n = names;
  n.push_back("S0.480nm");  // 480 nm again
  std::vector<double> m = nm;
  m.push_back(480);
  EXPECT_EQ(error(m, n), path +
                             ": channels S0.480,000000nm and S0.480nm have the same wavelength; expected one "
                             "channel per wavelength");
  const std::vector<double> visible = Range(400, 700, 10);
  EXPECT_EQ(error(visible, Names(visible)), path +
                                                ": the spectral channels cover 400-700 nm; expected at least "
                                                "380-780 nm, the paint model's wavelengths");
  EXPECT_EQ(
      error(nm, names, "W.m^-2.sr^-1.um^-1"),
      path +
          ": emissiveUnits is 'W.m^-2.sr^-1.um^-1'; expected 'W.m^-2.sr^-1' (spectral radiance per nm, the "
          "Spectral OpenEXR layout's)");
}

}  // namespace
}  // namespace nacre::render
