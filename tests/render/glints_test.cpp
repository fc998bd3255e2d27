// render/glints.h: the flakes' glints in a rendered image (nacre render --sparkle). Averaged over many
// pixels they give back the smooth image (the fast model) within their own noise; they belong to places on
// the surface (the same under a finer camera, unchanged by a change below the flakes, another pattern for
// another flake seed); a paint without flakes and footprints over the limit are shaded as without
// --sparkle; the records survive the ray map's file and do not depend on the thread count.
#include "render/glints.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <memory>
#include <numeric>
#include <string>

#include "base/hash.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/flake_field.h"
#include "render/environment.h"
#include "render/light_spectra.h"
#include "render/raymap.h"
#include "render/shade.h"
#include "render/tracer.h"
#include "tests/sanitized.h"

namespace nacre::render {
namespace {

// The statistical tests need many pixels; under the sanitizers (scripts/test's second pass) they run their
// code on a few, without judging the statistics.
#ifdef NACRE_SANITIZED
constexpr bool kStatistics = false;
constexpr int kW = 16, kH = 12, kSeeds = 1;
#else
constexpr bool kStatistics = true;
constexpr int kW = 60, kH = 45, kSeeds = 4;
#endif

Paint Example(const std::string& name) {
  auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/" + name + ".json");
  EXPECT_TRUE(paint.ok()) << paint.status().message();
  return paint.ok() ? *paint : Paint{};
}

std::unique_ptr<fast::FastModel> Model(const Paint& paint) {
  fast::FastModelOptions opt;
  opt.threads = 2;
  auto model = fast::FastModel::Create(paint, opt);
  EXPECT_TRUE(model.ok()) << model.status().message();
  return model.ok() ? std::move(model).value() : nullptr;
}

sparkle::FlakeField Field(const Paint& paint, uint64_t seed = 1) {
  sparkle::FieldOptions fo;
  fo.seed = seed;
  auto f = sparkle::FlakeField::Create(paint, WavelengthGrid::Default(), fo);
  EXPECT_TRUE(f.ok()) << f.status().message();
  return std::move(f).value();
}

// A painted panel seen from 50 mm (the scene in mm), under a uniform environment and a sun 8° off the
// mirror direction of the view: a pixel's footprint is about 0.02 mm² at 40 x 30 pixels.
constexpr char kSun[] = R"("sun": {"direction": [0, 0.7, -0.71], "illuminance_lux": 1e5}, )";
// A larger sun, whose glints are many and each less bright: the mean test's power.
constexpr char kWideSun[] =
    R"("sun": {"direction": [0, 0.7, -0.71], "angular_diameter_deg": 5, "illuminance_lux": 1e5}, )";
std::string Closeup(int width, int height,
                    const std::string& environment = R"({"builtin": "uniform", "radiance": 100})",
                    const std::string& sun = kSun) {
  return R"({"schema": "nacre.scene/1", "unit_mm": 1,
    "camera": {"position": [0, 30, 40], "target": [0, 0, 0], "fov_deg": 5, "width": )" +
         std::to_string(width) + R"(, "height": )" + std::to_string(height) + R"(},
    "light": {"environment": )" +
         environment + ", " + sun + R"("samples": 16},
    "objects": [{"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [60, 60], "paint": "p.json"}]})";
}

RayMap Trace(const std::string& json, int threads = 2) {
  auto scene = ParseScene(json, "");
  EXPECT_TRUE(scene.ok()) << scene.status().message();
  auto env = Environment::Create(scene->light);
  auto tracer = Tracer::Create(*scene);
  EXPECT_TRUE(env.ok() && tracer.ok());
  RayMapOptions opt;
  opt.threads = threads;
  opt.sparkle = true;
  auto map = BuildRayMap(*scene, *env, *tracer, opt);
  EXPECT_TRUE(map.ok()) << map.status().message();
  return std::move(map).value();
}

std::vector<double> Luminances(const Image& img) {
  std::vector<double> y;
  for (size_t p = 0; p < img.rgb.size(); p += 3)
    y.push_back(Luminance({img.rgb[p], img.rgb[p + 1], img.rgb[p + 2]}));
  return y;
}

double Mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double ma = Mean(a), mb = Mean(b);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// The pattern of an image of w x h pixels without its smooth change over the panel: each inner pixel less
// the mean of its four neighbours.
std::vector<double> Detrend(const std::vector<double>& v, int w, int h) {
  std::vector<double> r;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      const auto at = [&](int i, int j) { return v[size_t(j) * size_t(w) + size_t(i)]; };
      r.push_back(at(x, y) - (at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1)) / 4);
    }
  return r;
}

double Spread(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (const double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// The glints' luminance of each pixel (their q folded to Y).
std::vector<double> GlintY(const GlintImage& g, size_t pixels) {
  const Eigen::MatrixXd tw = RgbWeights(WavelengthGrid::Default().nm());
  const size_t nw = size_t(tw.cols());
  std::vector<double> y(pixels, 0.0);
  for (size_t px = 0; px < pixels; ++px) {
    double rgb[3] = {0, 0, 0};
    for (size_t l = 0; l < nw; ++l)
      for (int c = 0; c < 3; ++c) rgb[c] += tw(c, Eigen::Index(l)) * g.q[px * nw + l];
    y[px] = Luminance({rgb[0], rgb[1], rgb[2]});
  }
  return y;
}

// Glints plus the smooth part (f - f_S) average to the model's image: the mean over the panel's pixels
// agrees within 4 standard errors of the pixels' own spread (each pixel's flakes are its own), and the
// glints are there: in the sun some pixels are 10x the median, and the pixels differ from each other 5x
// more than without them. Under the environment alone, and with a sun, whose few
// bright glints make the mean heavy-tailed: there, four flake seeds are pooled.
TEST(GlintsTest, AverageToTheSmoothImage) {
  const Paint paint = Example("silver_metallic");
  const auto model = Model(paint);
  const SpectralBrdf* models[] = {model.get()};
  for (const bool sun : {false, true}) {
    const RayMap map =
        Trace(Closeup(kW, kH, R"({"builtin": "uniform", "radiance": 100})", sun ? kWideSun : ""));
    ASSERT_EQ(map.sparkle.records.size(), size_t(kW * kH));
    auto plain = Shade(map, models, 2);
    ASSERT_TRUE(plain.ok());
    const std::vector<double> a = Luminances(*plain);
    std::vector<double> diff;
    double brightest = 0, median = 0, grain = 0;
    for (uint64_t seed = 1; seed <= (sun ? uint64_t(kSeeds) : 1u); ++seed) {
      const sparkle::FlakeField field = Field(paint, seed);
      SparkleShade sp;
      sp.slot_fields = {&field};
      sp.options.max_flakes_per_pixel = 1e5;  // every flake placed
      ShadeStats st;
      auto glinting = Shade(map, models, 2, &st, nullptr, false, &sp);
      ASSERT_TRUE(glinting.ok()) << glinting.status().message();
      EXPECT_EQ(st.glints.explicit_pixels, size_t(kW * kH));
      EXPECT_EQ(st.glints.smooth_pixels, 0u);
      EXPECT_EQ(st.clamped_entries, 0u);
      EXPECT_GT(st.glints.median_flakes_per_footprint, 20);
      std::vector<double> b = Luminances(*glinting);
      for (size_t i = 0; i < a.size(); ++i) diff.push_back(b[i] - a[i]);
      grain = Spread(Detrend(b, kW, kH)) / Spread(Detrend(a, kW, kH));
      std::sort(b.begin(), b.end());
      brightest = b.back();
      median = b[b.size() / 2];
    }
    const double md = Mean(diff);
    double var = 0;
    for (const double d : diff) var += (d - md) * (d - md);
    const double stderr_mean = std::sqrt(var / double(diff.size() - 1) / double(diff.size()));
    std::cout << (sun ? "with the sun" : "environment alone")
              << ": mean Y with glints / smooth = " << 1 + md / Mean(a) << " +- " << stderr_mean / Mean(a)
              << "\n";
    if (!kStatistics) continue;
    EXPECT_LT(std::abs(md), 4 * stderr_mean + 1e-3 * Mean(a));
    EXPECT_LT(stderr_mean, 0.02 * Mean(a));  // the test has the power to see an 8 % error
    std::cout << "  brightest / median pixel " << brightest / median << ", pixel-to-pixel spread " << grain
              << " x the smooth image's\n";
    if (sun) {  // under the uniform light alone the glints' grain is of the order of the light samples' noise
      EXPECT_GT(brightest, 10 * median);
      EXPECT_GT(grain, 5);
    }
  }
}

// Beyond max_flakes_per_pixel, the sun's glints drawn from the flakes that face it alone: they too average
// to the smooth image, and they sparkle as the flakes placed one by one do (the share of pixels at 3x the
// smooth one agrees within its binomial noise). Under the sun alone, four flake seeds pooled.
TEST(GlintsTest, SunGlintsOfLargeFootprintsAreThoseOfTheFlakes) {
  const Paint paint = Example("silver_metallic");
  const auto model = Model(paint);
  const SpectralBrdf* models[] = {model.get()};
  const RayMap map = Trace(Closeup(kW, kH, R"({"builtin": "uniform", "radiance": 0})", kWideSun));
  auto plain = Shade(map, models, 2);
  ASSERT_TRUE(plain.ok());
  const std::vector<double> a = Luminances(*plain);
  double share[2] = {0, 0};
  for (const bool beyond : {false, true}) {
    std::vector<double> diff;
    size_t bright = 0;
    for (uint64_t seed = 1; seed <= uint64_t(kSeeds); ++seed) {
      const sparkle::FlakeField field = Field(paint, seed);
      SparkleShade sp;
      sp.slot_fields = {&field};
      sp.options.max_flakes_per_pixel = beyond ? 1 : 1e5;
      ShadeStats st;
      auto img = Shade(map, models, 2, &st, nullptr, false, &sp);
      ASSERT_TRUE(img.ok());
      EXPECT_EQ(st.glints.smooth_pixels, beyond ? size_t(kW * kH) : 0u);
      const std::vector<double> b = Luminances(*img);
      for (size_t i = 0; i < a.size(); ++i) {
        diff.push_back(b[i] - a[i]);
        bright += b[i] > 3 * a[i];
      }
    }
    const double md = Mean(diff), se = Spread(diff) / std::sqrt(double(diff.size()));
    share[beyond] = double(bright) / double(diff.size());
    std::cout << (beyond ? "facing flakes only" : "every flake") << ": mean Y / smooth = " << 1 + md / Mean(a)
              << " +- " << se / Mean(a) << ", pixels at 3x the smooth one " << share[beyond] << "\n";
    if (!kStatistics) continue;
    EXPECT_LT(std::abs(md), 4 * se + 1e-3 * Mean(a));
    EXPECT_LT(se, 0.03 * Mean(a));
  }
  if (!kStatistics) return;
  EXPECT_GT(share[0], 0.01);
  EXPECT_LT(std::abs(share[1] - share[0]), 4 * std::sqrt(share[0] / (kSeeds * kW * kH)));
}

// The same flakes under a camera of twice the resolution: each coarse pixel's glints match the mean of its
// 2 x 2 finer pixels (correlation over the image), and another flake seed gives another pattern. Under
// uniform light only, so that a flake's light changes smoothly with the view.
TEST(GlintsTest, StayOnTheSurface) {
  const Paint paint = Example("silver_metallic");
  const sparkle::FlakeField field = Field(paint), other = Field(paint, 2);
  const std::string uniform = R"({"builtin": "uniform", "radiance": 100})";
  const RayMap coarse = Trace(Closeup(24, 18, uniform, "")), fine = Trace(Closeup(48, 36, uniform, ""));
  ASSERT_FALSE(coarse.sparkle.sun);
  const sparkle::FlakeField* f1[] = {&field};
  const sparkle::FlakeField* f2[] = {&other};
  const std::vector<double> nm = WavelengthGrid::Default().nm();
  GlintOptions every;  // every flake placed, at both sizes of the footprint
  every.max_flakes_per_pixel = 1e5;
  auto gc = ComputeGlints(coarse, f1, nm, every);
  auto gf = ComputeGlints(fine, f1, nm, every);
  auto go = ComputeGlints(coarse, f2, nm, every);
  ASSERT_TRUE(gc.ok());
  ASSERT_EQ(gc->stats.explicit_pixels, 24u * 18u);
  ASSERT_TRUE(gc.ok() && gf.ok() && go.ok());
  const std::vector<double> yc = GlintY(*gc, 24 * 18), yf = GlintY(*gf, 48 * 36), yo = GlintY(*go, 24 * 18);
  std::vector<double> block(24 * 18, 0.0);
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 48; ++x)
      block[size_t(y / 2) * 24 + size_t(x / 2)] += yf[size_t(y) * 48 + size_t(x)] / 4;
  const double same = Correlation(Detrend(yc, 24, 18), Detrend(block, 24, 18));
  const double seeds = Correlation(Detrend(yc, 24, 18), Detrend(yo, 24, 18));
  std::cout << "coarse against 2x2 fine: correlation " << same << "; against another flake seed " << seeds
            << "\n";
  EXPECT_GT(same, 0.9);
  EXPECT_LT(std::abs(seeds), 0.3);
}

// A change below the flakes (the substrate) leaves the glints as they are, bit for bit; the image still
// changes (its smooth part).
TEST(GlintsTest, DoNotMoveWhenTheSubstrateChanges) {
  Paint paint = Example("silver_metallic"), grey = paint;
  grey.substrate.kind = SubstrateKind::kLambertian;
  grey.substrate.albedo = PiecewiseLinearSpectrum::Constant(0.8);
  const sparkle::FlakeField a = Field(paint), b = Field(grey);
  const RayMap map = Trace(Closeup(20, 15));
  const sparkle::FlakeField* fa[] = {&a};
  const sparkle::FlakeField* fb[] = {&b};
  GlintOptions every;
  every.max_flakes_per_pixel = 1e5;
  auto ga = ComputeGlints(map, fa, WavelengthGrid::Default().nm(), every);
  auto gb = ComputeGlints(map, fb, WavelengthGrid::Default().nm(), every);
  ASSERT_TRUE(ga.ok() && gb.ok());
  EXPECT_EQ(ga->stats.explicit_pixels, 20u * 15u);
  EXPECT_EQ(ga->q, gb->q);
  EXPECT_GT(ga->stats.glints, 0u);
  // ... while the image does change, through its smooth part.
  const auto ma = Model(paint), mb = Model(grey);
  const SpectralBrdf* mod_a[] = {ma.get()};
  const SpectralBrdf* mod_b[] = {mb.get()};
  SparkleShade sa, sb;
  sa.slot_fields = {&a};
  sb.slot_fields = {&b};
  sa.options = sb.options = every;
  auto ia = Shade(map, mod_a, 2, nullptr, nullptr, false, &sa),
       ib = Shade(map, mod_b, 2, nullptr, nullptr, false, &sb);
  ASSERT_TRUE(ia.ok() && ib.ok());
  EXPECT_GT(Mean(Luminances(*ib)), 1.01 * Mean(Luminances(*ia)));
}

// A ray map whose glint data was tampered with (its checksum made to match) is refused, or shades without
// harm; a footprint too thin to search is refused.
TEST(GlintsTest, TamperedRecordsAreRefusedOrHarmless) {
  const RayMap map = Trace(Closeup(8, 6));
  const Paint paint = Example("silver_metallic");
  const sparkle::FlakeField field = Field(paint);
  const std::vector<double> nm = WavelengthGrid::Default().nm();
  const std::string bytes = SerializeRayMap(map);
  const size_t records = bytes.size() - map.sparkle.records.size() * sizeof(SurfaceRecord);
  uint64_t state = 11;
  int refused = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::string b = bytes;
    for (int k = 0; k < 1 + trial % 3; ++k) {  // flip bits in the records
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const size_t at = records + (state >> 33) % (b.size() - records);
      b[at] = static_cast<char>(b[at] ^ (1 << ((state >> 20) % 8)));
    }
    const uint64_t sum = Fnv1a64(std::string_view(b).substr(32));
    std::memcpy(b.data() + 24, &sum, sizeof sum);
    auto parsed = ParseRayMap(b, "m");
    if (!parsed.ok()) {
      EXPECT_EQ(parsed.status().message(), "m: corrupt: the data is inconsistent");
      ++refused;
      continue;
    }
    const sparkle::FlakeField* f[] = {&field};
    EXPECT_TRUE(ComputeGlints(*parsed, f, nm, {}).ok());
  }
  EXPECT_GT(refused, 0);
  RayMap thin = map;
  thin.sparkle.records[0].dx[0] = thin.sparkle.records[0].dx[1] = 1e6f;
  thin.sparkle.records[0].dy[0] = 1e6f;
  thin.sparkle.records[0].dy[1] = 1e6f + 0.0625f;
  EXPECT_EQ(ParseRayMap(SerializeRayMap(thin), "m").status().message(),
            "m: corrupt: the data is inconsistent");
}

// Without flakes, or with every footprint over the limit and the sun's glints beyond it off, --sparkle
// gives the image without it.
TEST(GlintsTest, NoFlakesOrLargeFootprintsShadeAsWithout) {
  const RayMap map = Trace(Closeup(20, 15));
  for (const char* name : {"solid_blue", "silver_metallic"}) {
    const Paint paint = Example(name);
    const auto model = Model(paint);
    const sparkle::FlakeField field = Field(paint);
    const SpectralBrdf* models[] = {model.get()};
    SparkleShade sp;
    sp.slot_fields = {&field};
    const bool flaky = !field.empty();
    if (flaky) {
      sp.options.max_flakes_per_pixel = 1;
      sp.options.sun_glints_beyond = false;
    }
    ShadeStats st;
    auto plain = Shade(map, models, 2);
    auto with = Shade(map, models, 2, &st, nullptr, false, &sp);
    ASSERT_TRUE(plain.ok() && with.ok());
    EXPECT_EQ(plain->rgb, with->rgb) << name;
    EXPECT_EQ(st.glints.explicit_pixels, 0u) << name;
    EXPECT_EQ(st.glints.smooth_pixels, flaky ? 20u * 15u : 0u) << name;
  }
}

// The records are the same on any thread count and survive the ray map's file; the glints too; a ray map
// without records is refused by name.
TEST(GlintsTest, RecordsAreDeterministicAndSurviveTheFile) {
  const std::string json = Closeup(20, 15, R"({"builtin": "booth"})");
  const RayMap one = Trace(json, 1), three = Trace(json, 3);
  EXPECT_TRUE(one == three);
  auto back = ParseRayMap(SerializeRayMap(one), "m");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_TRUE(*back == one);
  EXPECT_TRUE(back->has_sparkle);
  EXPECT_EQ(back->sparkle.env_texels.size(), size_t(1024) * 512 * 3);
  const Paint paint = Example("silver_metallic");
  const sparkle::FlakeField field = Field(paint);
  const sparkle::FlakeField* f[] = {&field};
  GlintOptions o1, o3;
  o1.threads = 1;
  o3.threads = 3;
  auto g1 = ComputeGlints(one, f, WavelengthGrid::Default().nm(), o1);
  auto g3 = ComputeGlints(one, f, WavelengthGrid::Default().nm(), o3);
  ASSERT_TRUE(g1.ok() && g3.ok());
  EXPECT_EQ(g1->q, g3->q);
  RayMap without = one;
  without.has_sparkle = false;
  EXPECT_EQ(ComputeGlints(without, f, WavelengthGrid::Default().nm(), {}).status().message(),
            "the ray map has no glint records; trace it with nacre raymap --sparkle");
}

// A record keeps the projection axis the tracer chose on the double normal, and the glints use it: at a
// 45° face whose float normal ties (y and z equal) where the double one does not (z larger), the axis is
// z, as the tracer's (u, v). The reader refuses an axis that is not one of the normal's largest components
// and reads a record without one (a file traced before the axis was kept) as before: the float normal's.
TEST(GlintsTest, RecordsKeepTheTracersProjectionAxis) {
  std::string json = Closeup(8, 6);
  const std::string flat = R"("normal": [0, 1, 0])";
  json.replace(json.find(flat), flat.size(), R"("normal": [0, 1, 1.000000001])");
  const RayMap tie = Trace(json);
  ASSERT_FALSE(tie.sparkle.records.empty());
  for (const SurfaceRecord& r : tie.sparkle.records) {
    ASSERT_EQ(r.n[1], r.n[2]) << "the float normal should tie: " << r.n[1] << " " << r.n[2];
    EXPECT_EQ(RecordAxis(r), 2);
  }
  auto back = ParseRayMap(SerializeRayMap(tie), "m");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_TRUE(*back == tie);
  RayMap other = tie;  // y is a largest component of the float normal too: accepted
  other.sparkle.records[0].flags = (other.sparkle.records[0].flags & ~kAxisBits) | AxisFlags(1);
  EXPECT_TRUE(ParseRayMap(SerializeRayMap(other), "m").ok());
  other.sparkle.records[0].flags = (other.sparkle.records[0].flags & ~kAxisBits) | AxisFlags(0);  // n.x is 0
  EXPECT_EQ(ParseRayMap(SerializeRayMap(other), "m").status().message(),
            "m: corrupt: the data is inconsistent");

  // Without the axis, a record of a face that does not tie gives the same glints.
  const RayMap map = Trace(Closeup(20, 15));
  RayMap legacy = map;
  for (SurfaceRecord& r : legacy.sparkle.records) {
    EXPECT_EQ(RecordAxis(r), 1);
    r.flags &= ~kAxisBits;
  }
  auto read = ParseRayMap(SerializeRayMap(legacy), "m");
  ASSERT_TRUE(read.ok()) << read.status().message();
  const sparkle::FlakeField field = Field(Example("silver_metallic"));
  const sparkle::FlakeField* f[] = {&field};
  auto g = ComputeGlints(map, f, WavelengthGrid::Default().nm(), {});
  auto g_legacy = ComputeGlints(*read, f, WavelengthGrid::Default().nm(), {});
  ASSERT_TRUE(g.ok() && g_legacy.ok());
  EXPECT_GT(g->stats.glints, 0u);
  EXPECT_EQ(g->q, g_legacy->q);
}

}  // namespace
}  // namespace nacre::render
