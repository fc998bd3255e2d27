// render/tensor_file.h and render/warp2d.h, the pieces of `nacre export --format rgl-bsdf`: the tensor
// file's exact bytes, its round trip for every dtype, each refusal of a malformed file (and no crash on any
// truncation or corrupted byte); the warp's invariants (Sample and Invert are inverse, the density
// integrates to 1, samples follow it), a 2 x 2 table against its closed-form marginal and conditional, and
// the blending of parameter slices.
#include "render/tensor_file.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "render/warp2d.h"

namespace nacre::render {
namespace {

// SplitMix64 (Steele, Lea & Flood 2014) with a fixed seed per test: the same numbers on every run.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed) {}
  uint64_t Next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
};

// ---------------------------------------------------------------------------------------------------------
// The tensor file

void PutU64(std::string* bytes, size_t at, uint64_t v) {
  for (int i = 0; i < 8; ++i) (*bytes)[at + size_t(i)] = static_cast<char>((v >> (8 * i)) & 0xff);
}

std::string Serialized(const TensorFile& file) {
  auto bytes = SerializeTensorFile(file);
  EXPECT_TRUE(bytes.ok()) << bytes.status().message();
  return bytes.ok() ? *bytes : std::string();
}

// One uint8 field "a" of shape [2]: the header is 12 + 2 + 4 + (2 + 1 + 2 + 1 + 8 + 8) = 40 bytes.
TensorFile OneSmallField() { return TensorFile{{MakeTensorField<uint8_t>("a", {2}, {7, 9})}}; }

TEST(TensorFile, WritesTheDocumentedBytes) {
  const std::string expected = std::string("tensor_file\0", 12) + std::string("\x01\x00", 2) +  // version 1.0
                               std::string("\x01\x00\x00\x00", 4) +                             // one field
                               std::string("\x01\x00", 2) + "a" +                               // name
                               std::string("\x01\x00", 2) + std::string("\x01", 1) +  // ndim 1, uint8
                               std::string("\x28\0\0\0\0\0\0\0", 8) +                 // data at byte 40
                               std::string("\x02\0\0\0\0\0\0\0", 8) +                 // shape [2]
                               std::string("\x07\x09", 2);
  EXPECT_EQ(Serialized(OneSmallField()), expected);
}

TEST(TensorFile, RoundTripsEveryDtypeAndAFiveDimensionalField) {
  TensorFile file;
  file.fields.push_back(MakeTextField("description", "Nacre test: every dtype"));
  file.fields.push_back(MakeTensorField<uint8_t>("u8", {3}, {0, 1, 255}));
  file.fields.push_back(MakeTensorField<int8_t>("i8", {3}, {-128, 0, 127}));
  file.fields.push_back(MakeTensorField<uint16_t>("u16", {2}, {0, 65535}));
  file.fields.push_back(MakeTensorField<int16_t>("i16", {2}, {-32768, 32767}));
  file.fields.push_back(MakeTensorField<uint32_t>("u32", {2}, {1, 0xffffffffu}));
  file.fields.push_back(MakeTensorField<int32_t>("i32", {2}, {std::numeric_limits<int32_t>::min(), 5}));
  file.fields.push_back(MakeTensorField<uint64_t>("u64", {1}, {0xfedcba9876543210ull}));
  file.fields.push_back(MakeTensorField<int64_t>("i64", {2}, {std::numeric_limits<int64_t>::min(), -1}));
  // float16 has no C++ type here: its raw bytes (1.0 = 0x3c00, -2.0 = 0xc000).
  file.fields.push_back(TensorField{"f16", TensorDtype::kFloat16, {2}, {0x00, 0x3c, 0x00, 0xc0}});
  file.fields.push_back(MakeTensorField<float>("f32", {2}, {0.1f, -3.4e38f}));
  file.fields.push_back(MakeTensorField<double>("f64", {2}, {0.1, 1e-308}));
  file.fields.push_back(MakeTensorField<float>("scalar", {}, {42.0f}));
  file.fields.push_back(MakeTensorField<float>("empty", {3, 0}, {}));
  // [phi_i, theta_i, lambda, N, N] as the `spectra` of a BSDF file: element (a, b, c, d, e) at
  // (((a * 3 + b) * 4 + c) * 5 + d) * 6 + e.
  std::vector<float> spectra(2 * 3 * 4 * 5 * 6);
  for (size_t i = 0; i < spectra.size(); ++i) spectra[i] = float(i) * 0.25f - 7;
  file.fields.push_back(MakeTensorField<float>("spectra", {2, 3, 4, 5, 6}, spectra));

  const std::string path = testing::TempDir() + "/tensor_file_test.bsdf";
  ASSERT_TRUE(WriteTensorFile(path, file).ok());
  auto back = ReadTensorFile(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(*back, file);
  const TensorField* s = back->Find("spectra");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->Values<float>()[(((1 * 3 + 2) * 4 + 3) * 5 + 4) * 6 + 5],
            float(spectra.size() - 1) * 0.25f - 7);
  EXPECT_EQ(back->Find("u64")->Values<uint64_t>()[0], 0xfedcba9876543210ull);
  EXPECT_EQ(back->Find("scalar")->ElementCount(), 1u);
  EXPECT_EQ(back->Find("nothing"), nullptr);
  for (const TensorField& field : back->fields)
    EXPECT_EQ(field.data.size(), field.ElementCount() * DtypeSize(field.dtype)) << field.name;
}

TEST(TensorFile, AlignsEachFieldsDataOnEightBytes) {
  TensorFile file{
      {MakeTensorField<uint8_t>("odd", {3}, {1, 2, 3}), MakeTensorField<double>("x", {1}, {2.5})}};
  const std::string bytes = Serialized(file);
  // Headers: 18 + (2 + 3 + 2 + 1 + 8 + 8) + (2 + 1 + 2 + 1 + 8 + 8) = 64; "odd" at 64, "x" at 72.
  ASSERT_EQ(bytes.size(), 80u);
  uint64_t x_offset = 0;
  std::memcpy(&x_offset, bytes.data() + 18 + 24 + 6, 8);
  EXPECT_EQ(x_offset, 72u);
}

TEST(TensorFile, RefusesABadMagicOrVersion) {
  std::string bytes = Serialized(OneSmallField());
  EXPECT_EQ(ParseTensorFile("GIF89a", "m").status().message(),
            "m: byte 0: not a tensor file: expected the 12 bytes \"tensor_file\\0\"");
  std::string other = bytes;
  other[3] = 'X';
  EXPECT_EQ(ParseTensorFile(other, "m").status().message(),
            "m: byte 0: not a tensor file: expected the 12 bytes \"tensor_file\\0\"");
  other = bytes;
  other[12] = 2;
  EXPECT_EQ(ParseTensorFile(other, "m").status().message(),
            "m: byte 12: tensor file version 2.0; expected 1.0");
  other = bytes;
  other[13] = 1;
  EXPECT_EQ(ParseTensorFile(other, "m").status().message(),
            "m: byte 12: tensor file version 1.1; expected 1.0");
}

TEST(TensorFile, RefusesATruncatedHeader) {
  const std::string bytes = Serialized(OneSmallField());
  EXPECT_EQ(
      ParseTensorFile(bytes.substr(0, 15), "m").status().message(),
      "m: byte 15: truncated header: expected 18 bytes of magic, version and field count, the file has 15");
  EXPECT_EQ(
      ParseTensorFile(bytes.substr(0, 19), "m").status().message(),
      "m: byte 18: truncated header: expected the name length of field 0 (2 bytes), the file has 1 left");
  EXPECT_EQ(
      ParseTensorFile(bytes.substr(0, 30), "m").status().message(),
      "m: byte 24: truncated header: expected the data offset of field 0 'a' (8 bytes), the file has 6 left");
  EXPECT_EQ(ParseTensorFile(bytes.substr(0, 39), "m").status().message(),
            "m: byte 32: truncated header: expected extent 0 of the shape of field 0 'a' (8 bytes), the file "
            "has 7 left");
  // A field count beyond the fields present: the data (07 09) reads as a name length of 0x0907.
  std::string more = bytes;
  more[14] = 2;
  EXPECT_EQ(ParseTensorFile(more, "m").status().message(),
            "m: byte 42: truncated header: expected the name of field 1 (2311 bytes), the file has 0 left");
  // Every shorter prefix is refused, each with a message.
  for (size_t n = 0; n < bytes.size(); ++n) {
    auto parsed = ParseTensorFile(bytes.substr(0, n), "m");
    ASSERT_FALSE(parsed.ok()) << "prefix of " << n << " bytes";
    EXPECT_EQ(parsed.status().message().rfind("m: byte ", 0), 0u) << parsed.status().message();
  }
}

TEST(TensorFile, RefusesAnUnknownDtype) {
  std::string bytes = Serialized(OneSmallField());
  bytes[23] = 12;  // the dtype byte of field 0
  EXPECT_EQ(ParseTensorFile(bytes, "m").status().message(),
            "m: byte 23: field 0 'a': unknown dtype 12; expected 1 (uint8) to 11 (float64)");
  bytes[23] = 0;
  EXPECT_EQ(ParseTensorFile(bytes, "m").status().message(),
            "m: byte 23: field 0 'a': unknown dtype 0; expected 1 (uint8) to 11 (float64)");
}

TEST(TensorFile, RefusesDataOutsideTheFile) {
  std::string bytes = Serialized(OneSmallField());
  PutU64(&bytes, 24, 41);  // 2 bytes at 41 of a 42-byte file
  EXPECT_EQ(ParseTensorFile(bytes, "m").status().message(),
            "m: byte 24: field 0 'a': its data (2 bytes of shape [2] at offset 41) runs past the end of the "
            "file (42 bytes)");
  PutU64(&bytes, 24, std::numeric_limits<uint64_t>::max());  // an offset whose sum with the size wraps
  EXPECT_NE(ParseTensorFile(bytes, "m").status().message().find("runs past the end of the file"),
            std::string::npos);
  bytes = Serialized(OneSmallField());
  PutU64(&bytes, 32, 3);  // shape [3]: one byte more than the file has
  EXPECT_EQ(ParseTensorFile(bytes, "m").status().message(),
            "m: byte 24: field 0 'a': its data (3 bytes of shape [3] at offset 40) runs past the end of the "
            "file (42 bytes)");
}

TEST(TensorFile, RefusesFieldsThatShareTheirData) {
  // Six float32 [4] fields: headers of 18 + 6 x 22 = 150 bytes, padded to 152, then 6 x 16 bytes of data.
  std::vector<TensorField> fields;
  for (const char* name : {"a", "b", "c", "d", "e", "f"})
    fields.push_back(MakeTensorField<float>(name, {4}, {1, 2, 3, 4}));
  std::string bytes = Serialized(TensorFile{fields});
  ASSERT_EQ(bytes.size(), 152 + 6 * 16u);
  const auto offset_at = [](size_t i) { return 18 + 22 * i + 6; };
  // All six pointing at the first field's data: 96 bytes of data in a 248-byte file, accepted.
  for (size_t i = 1; i < 6; ++i) PutU64(&bytes, offset_at(i), 152);
  ASSERT_TRUE(ParseTensorFile(bytes, "m").ok());
  // Shape [11] (44 bytes) each: each lies inside the file, but together 264 bytes, more than it holds.
  for (size_t i = 0; i < 6; ++i) PutU64(&bytes, offset_at(i) + 8, 11);
  EXPECT_EQ(
      ParseTensorFile(bytes, "m").status().message(),
      "m: byte 134: field 5 'f': its data (44 bytes) overlaps other fields': the fields' data add up to more "
      "than the file's 248 bytes");
}

TEST(TensorFile, RefusesAShapeWhoseSizeOverflows) {
  // float32 [2^31, 2^31, 2]: 2^65 bytes.
  std::string bytes = Serialized(TensorFile{{MakeTensorField<float>("big", {1, 1, 1}, {1.0f})}});
  const size_t shape_at = 18 + 2 + 3 + 2 + 1 + 8;
  PutU64(&bytes, shape_at, uint64_t(1) << 31);
  PutU64(&bytes, shape_at + 8, uint64_t(1) << 31);
  PutU64(&bytes, shape_at + 16, 2);
  EXPECT_EQ(
      ParseTensorFile(bytes, "m").status().message(),
      "m: byte 34: field 0 'big': shape [2147483648, 2147483648, 2] of float32 holds more than 2^64 bytes");
  // An extent of 0 makes any product 0, even after a huge one.
  PutU64(&bytes, shape_at + 16, 0);
  auto parsed = ParseTensorFile(bytes, "m");
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  EXPECT_EQ(parsed->fields[0].data.size(), 0u);
}

TEST(TensorFile, RefusesANameUsedTwice) {
  TensorFile file{{MakeTensorField<uint8_t>("a", {1}, {1}), MakeTensorField<uint8_t>("b", {1}, {2})}};
  std::string bytes = Serialized(file);
  bytes[18 + 22 + 2] = 'a';  // the second field's name (the first header is 22 bytes)
  EXPECT_EQ(ParseTensorFile(bytes, "m").status().message(),
            "m: byte 40: field 1 'a': the name appears twice");
  file.fields[1].name = "a";
  EXPECT_EQ(SerializeTensorFile(file).status().message(), "field 'a' appears twice");
}

TEST(TensorFile, RefusesToWriteInconsistentFields) {
  TensorFile file{{TensorField{"short", TensorDtype::kFloat32, {2, 2}, std::vector<uint8_t>(12)}}};
  EXPECT_EQ(SerializeTensorFile(file).status().message(),
            "field 'short': 12 bytes of data; shape [2, 2] of float32 needs 16");
  file.fields[0] = TensorField{"bad", static_cast<TensorDtype>(0), {}, {}};
  EXPECT_EQ(SerializeTensorFile(file).status().message(), "field 'bad': dtype code 0 is not one of 1 to 11");
  file.fields[0] = TensorField{std::string(70000, 'n'), TensorDtype::kUInt8, {}, {1}};
  EXPECT_NE(SerializeTensorFile(file).status().message().find("the name is 70000 bytes; at most 65535 fit"),
            std::string::npos);
  EXPECT_EQ(WriteTensorFile(testing::TempDir() + "/no/such/dir/x.bsdf", OneSmallField()).message(),
            testing::TempDir() + "/no/such/dir/x.bsdf: cannot open the file for writing");
  EXPECT_FALSE(ReadTensorFile(testing::TempDir() + "/no-such-file.bsdf").ok());
}

TEST(TensorFile, SurvivesCorruptedBytes) {
  std::vector<float> values(2 * 3 * 4);
  TensorFile file{{MakeTextField("description", "x"), MakeTensorField<float>("t", {2, 3, 4}, values)}};
  const std::string bytes = Serialized(file);
  Rng rng(7);
  int refused = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::string other = bytes;
    const int flips = 1 + int(rng.Next() % 3);
    for (int k = 0; k < flips; ++k) other[rng.Next() % other.size()] = static_cast<char>(rng.Next() & 0xff);
    auto parsed = ParseTensorFile(other, "m");  // must return, whatever it says
    if (!parsed.ok()) {
      ++refused;
      EXPECT_FALSE(parsed.status().message().empty());
    } else {
      for (const TensorField& f : parsed->fields)
        EXPECT_EQ(f.data.size(), f.ElementCount() * DtypeSize(f.dtype));
    }
  }
  EXPECT_GT(refused, 0);
}

// ---------------------------------------------------------------------------------------------------------
// The warp

// A table of positive values [grid sizes..., h, w] from the generator, with some near-zero entries.
std::vector<float> RandomTable(size_t count, Rng& rng) {
  std::vector<float> v(count);
  for (float& x : v) x = rng.Uniform() < 0.1 ? float(1e-3 * rng.Uniform()) : float(0.05 + 3 * rng.Uniform());
  return v;
}

Warp2D MakeWarp(Warp2D::Kind kind, const std::vector<float>& v, size_t h, size_t w,
                std::vector<std::vector<float>> grids = {}) {
  auto warp = Warp2D::Create(kind, v, h, w, std::move(grids));
  NACRE_CHECK(warp.ok()) << warp.status().message();
  return std::move(warp).value();
}

// The three shapes the measured BSDF uses: no parameter (ndf, sigma), (phi_i, theta_i) (vndf, luminance)
// and (phi_i, theta_i, lambda) (spectra); grids uneven on purpose.
struct Case {
  std::vector<std::vector<float>> grids;
  size_t h, w;
};
std::vector<Case> Cases() {
  return {{{}, 6, 9},
          {{{-3.1f, 0.0f, 3.1f}, {0.0f, 0.2f, 0.7f, 1.5f}}, 7, 5},
          {{{0.0f}, {0.0f, 0.5f, 1.4f}, {400.0f, 550.0f, 700.0f}}, 4, 8}};
}
// Parameters drawn over the grid and a little outside it (where the border slices hold).
std::vector<double> RandomParams(const Case& c, Rng& rng) {
  std::vector<double> p;
  for (const auto& g : c.grids) p.push_back(g.front() - 0.1 + (g.back() - g.front() + 0.2) * rng.Uniform());
  return p;
}
size_t Slices(const Case& c) {
  size_t n = 1;
  for (const auto& g : c.grids) n *= g.size();
  return n;
}

TEST(Warp2D, InvertUndoesSample) {
  Rng rng(11);
  for (const Case& c : Cases()) {
    const Warp2D warp =
        MakeWarp(Warp2D::Kind::kDensity, RandomTable(Slices(c) * c.h * c.w, rng), c.h, c.w, c.grids);
    for (int i = 0; i < 20000; ++i) {
      const std::array<double, 2> u = {rng.Uniform(), rng.Uniform()};
      const std::vector<double> p = RandomParams(c, rng);
      const Warp2DSample s = warp.Sample(u, p);
      const Warp2DSample back = warp.Invert(s.point, p);
      ASSERT_NEAR(back.point[0], u[0], 1e-5)
          << "u = " << u[0] << ", " << u[1] << " params " << c.grids.size();
      ASSERT_NEAR(back.point[1], u[1], 1e-5)
          << "u = " << u[0] << ", " << u[1] << " params " << c.grids.size();
      ASSERT_NEAR(back.pdf, s.pdf, 1e-9 + 1e-6 * s.pdf);
      ASSERT_GE(s.point[0], 0);
      ASSERT_LE(s.point[0], 1);
      ASSERT_GE(s.point[1], 0);
      ASSERT_LE(s.point[1], 1);
    }
  }
}

TEST(Warp2D, DensityIntegratesToOne) {
  Rng rng(12);
  for (const Case& c : Cases()) {
    const Warp2D warp =
        MakeWarp(Warp2D::Kind::kDensity, RandomTable(Slices(c) * c.h * c.w, rng), c.h, c.w, c.grids);
    for (int trial = 0; trial < 4; ++trial) {
      const std::vector<double> p = RandomParams(c, rng);
      // A midpoint rule on a grid not aligned with the table's cells: accurate to about 1e-5 here.
      const int n = 601;
      double sum = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) sum += warp.Evaluate({(i + 0.5) / n, (j + 0.5) / n}, p);
      EXPECT_NEAR(sum / (double(n) * n), 1.0, 2e-4) << "params " << c.grids.size() << " trial " << trial;
    }
  }
}

TEST(Warp2D, SamplePdfIsTheNormalisedDensity) {
  Rng rng(13);
  // Without parameters: the density is the bilinear interpolation of the values over their integral, which
  // the trapezoid rule gives exactly for a bilinear function.
  const size_t h = 5, w = 4;
  const std::vector<float> v = RandomTable(h * w, rng);
  double integral = 0;
  for (size_t r = 0; r + 1 < h; ++r)
    for (size_t c = 0; c + 1 < w; ++c)
      integral += 0.25 *
                  (double(v[r * w + c]) + v[r * w + c + 1] + v[(r + 1) * w + c] + v[(r + 1) * w + c + 1]) /
                  double((h - 1) * (w - 1));
  const Warp2D density = MakeWarp(Warp2D::Kind::kDensity, v, h, w);
  const Warp2D values = MakeWarp(Warp2D::Kind::kInterpolant, v, h, w);
  for (int i = 0; i < 5000; ++i) {
    const Warp2DSample s = density.Sample({rng.Uniform(), rng.Uniform()});
    ASSERT_NEAR(s.pdf, density.Evaluate(s.point), 1e-6 * s.pdf);
    ASSERT_NEAR(s.pdf, values.Evaluate(s.point) / integral, 1e-5 * s.pdf) << s.point[0] << ", " << s.point[1];
  }
  // At the nodes the interpolant is the value itself.
  EXPECT_FLOAT_EQ(float(values.Evaluate({2.0 / 3, 0.25})), v[1 * w + 2]);

  // With parameters, the pdf that Sample reports is Evaluate's.
  for (const Case& c : Cases()) {
    const Warp2D warp =
        MakeWarp(Warp2D::Kind::kDensity, RandomTable(Slices(c) * c.h * c.w, rng), c.h, c.w, c.grids);
    for (int i = 0; i < 5000; ++i) {
      const std::vector<double> p = RandomParams(c, rng);
      const Warp2DSample s = warp.Sample({rng.Uniform(), rng.Uniform()}, p);
      ASSERT_NEAR(s.pdf, warp.Evaluate(s.point, p), 1e-6 * s.pdf);
    }
  }
}

TEST(Warp2D, SamplesFollowTheDensity) {
  Rng rng(14);
  const Case c = Cases()[1];
  const Warp2D warp =
      MakeWarp(Warp2D::Kind::kDensity, RandomTable(Slices(c) * c.h * c.w, rng), c.h, c.w, c.grids);
  const std::vector<double> p = {0.4, 0.9};
  // Counts in 8 x 8 bins against the density's integral over each bin (a fine midpoint rule): each within
  // 5 standard deviations of its binomial count.
  const int bins = 8, n = 400000, sub = 40;
  std::vector<int> count(bins * bins, 0);
  for (int i = 0; i < n; ++i) {
    const Warp2DSample s = warp.Sample({rng.Uniform(), rng.Uniform()}, p);
    const int bx = std::min(bins - 1, int(s.point[0] * bins)),
              by = std::min(bins - 1, int(s.point[1] * bins));
    ++count[size_t(by * bins + bx)];
  }
  for (int by = 0; by < bins; ++by) {
    for (int bx = 0; bx < bins; ++bx) {
      double mass = 0;
      for (int i = 0; i < sub; ++i)
        for (int j = 0; j < sub; ++j)
          mass += warp.Evaluate({(bx + (i + 0.5) / sub) / bins, (by + (j + 0.5) / sub) / bins}, p);
      mass /= double(sub) * sub * bins * bins;
      const double expected = mass * n, sigma = std::sqrt(expected * (1 - mass)) + 1;
      EXPECT_NEAR(count[size_t(by * bins + bx)], expected, 5 * sigma) << "bin " << bx << ", " << by;
    }
  }
}

// A 2 x 2 table, rows y = 0 and 1, columns x = 0 and 1: f(0,0) = 1, f(1,0) = 3, f(0,1) = 4, f(1,1) = 2.
// Derivation:
//   f(x, y) = (1 - y)((1 - x) 1 + 3 x) + y((1 - x) 4 + 2 x) = (1 - x) A(y) + x B(y),
//   with A = 1 + 3 y and B = 3 - y. The integral over the square is (1 + 3 + 4 + 2) / 4 = 5/2.
//   Marginal: the integral over x is (A + B) / 2 = 2 + y, so p(y) = (2 + y) / (5/2) and its CDF
//   F(y) = (4 y + y^2) / 5 (F(1) = 1); Sample solves F(y) = u_y: y = -2 + sqrt(4 + 5 u_y).
//   Conditional: p(x | y) = ((1 - x) A + x B) / (2 + y), CDF G(x) = (A x + (B - A) x^2 / 2) / (2 + y);
//   G(x) = u_x gives x = (-A + sqrt(A^2 + 2 (B - A)(2 + y) u_x)) / (B - A), or x = u_x when B = A (y = 1/2).
//   The density at (x, y) is f(x, y) / (5/2).
TEST(Warp2D, HandMadeTwoByTwoTable) {
  const Warp2D warp = MakeWarp(Warp2D::Kind::kDensity, {1, 3, 4, 2}, 2, 2);
  const auto f = [](double x, double y) { return (1 - y) * ((1 - x) + 3 * x) + y * ((1 - x) * 4 + 2 * x); };
  const std::vector<std::array<double, 2>> us = {{0.1, 0.2}, {0.5, 0.5},   {0.9, 0.05},
                                                 {0.3, 0.8}, {0.75, 0.61}, {0.02, 0.97}};
  for (const auto& u : us) {
    const double y = -2 + std::sqrt(4 + 5 * u[1]);
    const double a = 1 + 3 * y, b = 3 - y;
    const double x =
        std::abs(b - a) < 1e-12 ? u[0] : (-a + std::sqrt(a * a + 2 * (b - a) * (2 + y) * u[0])) / (b - a);
    const Warp2DSample s = warp.Sample(u);
    EXPECT_NEAR(s.point[0], x, 1e-6) << "u = " << u[0] << ", " << u[1];
    EXPECT_NEAR(s.point[1], y, 1e-6) << "u = " << u[0] << ", " << u[1];
    EXPECT_NEAR(s.pdf, f(x, y) / 2.5, 1e-6);
    // The inverse gives the CDFs: F(y) and G(x | y).
    const Warp2DSample back = warp.Invert({x, y});
    EXPECT_NEAR(back.point[1], (4 * y + y * y) / 5, 1e-6);
    EXPECT_NEAR(back.point[0], (a * x + (b - a) * x * x / 2) / (2 + y), 1e-6);
  }
  // y = 1/2: A = B, the flat-row branch of the conditional (x = u_x).
  const double u_half = (4 * 0.5 + 0.25) / 5;
  EXPECT_NEAR(warp.Sample({0.37, u_half}).point[0], 0.37, 1e-6);
  EXPECT_NEAR(warp.Evaluate({0.25, 0.75}), f(0.25, 0.75) / 2.5, 1e-6);
}

// Two slices of one parameter at 10 and 20: a query between them blends the two normalised densities
// (and their CDFs) with the parameter's linear weights; outside the grid the border slice holds.
TEST(Warp2D, BlendsParameterSlices) {
  Rng rng(15);
  const size_t h = 4, w = 5;
  std::vector<float> a = RandomTable(h * w, rng), b = RandomTable(h * w, rng);
  for (float& x : b) x *= 7;  // another integral, which the normalisation must remove
  std::vector<float> both = a;
  both.insert(both.end(), b.begin(), b.end());
  const Warp2D blend = MakeWarp(Warp2D::Kind::kDensity, both, h, w, {{10.0f, 20.0f}});
  const Warp2D only_a = MakeWarp(Warp2D::Kind::kDensity, a, h, w),
               only_b = MakeWarp(Warp2D::Kind::kDensity, b, h, w);
  const Warp2D values = MakeWarp(Warp2D::Kind::kInterpolant, both, h, w, {{10.0f, 20.0f}});
  const Warp2D values_a = MakeWarp(Warp2D::Kind::kInterpolant, a, h, w),
               values_b = MakeWarp(Warp2D::Kind::kInterpolant, b, h, w);
  for (int i = 0; i < 200; ++i) {
    const std::array<double, 2> pt = {rng.Uniform(), rng.Uniform()};
    const double pa = only_a.Evaluate(pt), pb = only_b.Evaluate(pt);
    const std::vector<double> p = {12.5};  // weights 0.75 and 0.25
    EXPECT_NEAR(blend.Evaluate(pt, p), 0.75 * pa + 0.25 * pb, 1e-6 * (pa + pb));
    const Warp2DSample ua = only_a.Invert(pt), ub = only_b.Invert(pt), u = blend.Invert(pt, p);
    EXPECT_NEAR(u.point[1], 0.75 * ua.point[1] + 0.25 * ub.point[1], 1e-6);  // the marginal CDFs blend
    EXPECT_NEAR(blend.Evaluate(pt, std::vector<double>{5.0}), pa, 1e-6 * pa);
    EXPECT_NEAR(blend.Evaluate(pt, std::vector<double>{25.0}), pb, 1e-6 * pb);
    // The interpolant blends the values themselves, without normalisation.
    EXPECT_NEAR(values.Evaluate(pt, std::vector<double>{17.5}),
                0.25 * values_a.Evaluate(pt) + 0.75 * values_b.Evaluate(pt), 1e-5);
  }

  // Two parameters of two values each: the four slices blend with bilinear weights.
  std::vector<float> four;
  std::vector<Warp2D> singles;
  for (int k = 0; k < 4; ++k) {
    const std::vector<float> s = RandomTable(h * w, rng);
    four.insert(four.end(), s.begin(), s.end());
    singles.push_back(MakeWarp(Warp2D::Kind::kDensity, s, h, w));
  }
  const Warp2D two = MakeWarp(Warp2D::Kind::kDensity, four, h, w, {{0.0f, 1.0f}, {0.0f, 2.0f}});
  const std::vector<double> p = {0.3,
                                 1.5};  // weights (0.7, 0.3) along the first, (0.25, 0.75) along the second
  const std::array<double, 2> pt = {0.42, 0.77};
  const double expected = 0.7 * 0.25 * singles[0].Evaluate(pt) + 0.7 * 0.75 * singles[1].Evaluate(pt) +
                          0.3 * 0.25 * singles[2].Evaluate(pt) + 0.3 * 0.75 * singles[3].Evaluate(pt);
  EXPECT_NEAR(two.Evaluate(pt, p), expected, 1e-6 * expected);
}

TEST(Warp2D, RefusesBadTables) {
  const std::vector<float> four = {1, 2, 3, 4};
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, four, 1, 4).status().message(),
            "a 1 x 4 table; expected at least 2 rows and 2 columns");
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, four, 2, 3).status().message(),
            "4 values; 1 slices of 2 x 3 need 6");
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, std::vector<float>{1, -1, 3, 4}, 2, 2).status().message(),
            "value 1 (-1.000000) is negative; a density must be at least 0");
  EXPECT_EQ(
      Warp2D::Create(Warp2D::Kind::kInterpolant, std::vector<float>{1, NAN, 3, 4}, 2, 2).status().message(),
      "value 1 is not finite");
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, four, 2, 2, std::vector<std::vector<float>>(1))
                .status()
                .message(),
            "parameter 0: no grid values; expected at least one");
  const std::vector<float> eight = {1, 2, 3, 4, 0, 0, 0, 0};
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, eight, 2, 2, {{1.0f, 1.0f}}).status().message(),
            "parameter 0: value 1 (1.000000) does not exceed the one before (1.000000); expected increasing "
            "values");
  EXPECT_EQ(Warp2D::Create(Warp2D::Kind::kDensity, eight, 2, 2, {{1.0f}, {1.0f, 2.0f}}).status().message(),
            "the slice at parameter indices [0, 1] integrates to 0; a density needs a positive integral");
  EXPECT_TRUE(Warp2D::Create(Warp2D::Kind::kInterpolant, eight, 2, 2, {{1.0f, 2.0f}}).ok());
}

}  // namespace
}  // namespace nacre::render
