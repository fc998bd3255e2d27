#include "render/shade.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <png.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <thread>

#include "model/core/geometry.h"
#include "model/spectra/cie.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::render {
namespace {

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// (T W)_k(lambda): reflectance at the grid nodes -> linear sRGB (the perfect diffuser -> 1).
Eigen::MatrixXd RgbWeights(const std::vector<double>& nm) {
  const WavelengthGrid grid = WavelengthGrid::FromValues(nm).value();
  const Colorimetry col = Colorimetry::Create(grid, Illuminant::kD65, Observer::k2Deg).value();
  Eigen::Matrix3d t;
  for (int k = 0; k < 3; ++k) {
    Xyz e;
    (k == 0 ? e.X : k == 1 ? e.Y : e.Z) = 1;
    const Rgb c = XyzToLinearSrgb(e, col.white());
    t.col(k) << c.r, c.g, c.b;
  }
  Eigen::MatrixXd w(3, Eigen::Index(nm.size()));
  for (int k = 0; k < 3; ++k)
    for (size_t l = 0; l < nm.size(); ++l) w(k, Eigen::Index(l)) = col.weights(k)[l];
  return t * w;
}

}  // namespace

std::vector<double> RgbBasisSpectra(const std::vector<double>& nm) {
  const Eigen::MatrixXd tw = RgbWeights(nm);
  const Eigen::Index n = Eigen::Index(nm.size());
  Eigen::MatrixXd phi(n, 3);
  for (Eigen::Index l = 0; l < n; ++l) {
    const double x = (nm[size_t(l)] - 380) / 400;
    phi(l, 0) = 1;
    phi(l, 1) = std::cos(kPi * x);
    phi(l, 2) = std::cos(2 * kPi * x);
  }
  const Eigen::Matrix3d g = tw * phi;  // RGB of each basis function
  const Eigen::MatrixXd b = phi * g.inverse();  // columns: b_r, b_g, b_b
  std::vector<double> out(3 * nm.size());
  for (int c = 0; c < 3; ++c)
    for (Eigen::Index l = 0; l < n; ++l) out[size_t(c) * nm.size() + size_t(l)] = b(l, c);
  return out;
}

double D65RadiancePerCandela(double lambda_nm) {
  static const double k = [] {
    const CmfTable& cmf = StandardObserverTable(Observer::k2Deg);
    double sum = 0;
    for (size_t i = 0; i < cmf.nm.size(); ++i)
      if (cmf.nm[i] >= kColorimetryStartNm && cmf.nm[i] <= kColorimetryStopNm)
        sum += IlluminantSpd(Illuminant::kD65, cmf.nm[i]) * cmf.ybar[i];
    return 683 * sum;
  }();
  return IlluminantSpd(Illuminant::kD65, lambda_nm) / k;
}

std::string SpectralChannelName(double nm) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "S0.%.6fnm", nm);
  std::string s = buf;
  std::replace(s.begin(), s.end(), '.', ',');
  s[2] = '.';
  return s;
}

std::vector<std::string> SlotPaints(const RayMap& map, const std::string& paint, const std::string& paint_b) {
  std::vector<std::string> out;
  for (const PaintSlot& s : map.slots) out.push_back(s.is_b ? (paint_b.empty() ? s.path : paint_b) : (paint.empty() ? s.path : paint));
  return out;
}

StatusOr<Image> Shade(const RayMap& map, std::span<const SpectralBrdf* const> slot_models, int threads,
                      ShadeStats* stats, SpectralImage* spectral, bool progress) {
  if (slot_models.size() != map.slots.size())
    return Status::Error("expected " + std::to_string(map.slots.size()) + " paint model(s), got " +
                         std::to_string(slot_models.size()));
  ShadeStats st;
  st.samples = map.samples.size();
  const int n_threads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  // Entries grouped by model, so that each model sees one batch.
  std::map<const SpectralBrdf*, std::vector<uint32_t>> brdf_of, mirror_of;
  for (uint32_t e = 0; e < map.entries.size(); ++e) {
    const DirectionEntry& d = map.entries[e];
    (d.kind == EntryKind::kBrdf ? brdf_of : mirror_of)[slot_models[d.slot]].push_back(e);
  }
  std::vector<float> table(map.entries.size() * 9, 0.0f);
  size_t nw_all = 0;
  if (spectral != nullptr && !slot_models.empty()) {
    spectral->nm = slot_models[0]->wavelengths_nm();
    nw_all = spectral->nm.size();
    for (const SpectralBrdf* m : slot_models)
      if (m->wavelengths_nm() != spectral->nm) return Status::Error("the paints' models have different wavelengths");
  }
  std::vector<float> entry_values(nw_all * map.entries.size());  // --spectral: f or R_F of each entry
  std::map<const SpectralBrdf*, bool> models;
  for (const auto& [m, v] : brdf_of) models[m] = true;
  for (const auto& [m, v] : mirror_of) models[m] = true;
  size_t paint_number = 0;
  for (const auto& [model, unused] : models) {
    ++paint_number;
    const std::vector<double>& nm = model->wavelengths_nm();
    const size_t nw = nm.size();
    // P_{kc}(lambda) = (T W)_k(lambda) b_c(lambda): the entry's matrix is P f.
    const Eigen::MatrixXd tw = RgbWeights(nm);
    const std::vector<double> basis = RgbBasisSpectra(nm);
    Eigen::MatrixXd p(9, Eigen::Index(nw));
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c)
        for (size_t l = 0; l < nw; ++l) p(3 * k + c, Eigen::Index(l)) = tw(k, Eigen::Index(l)) * basis[size_t(c) * nw + l];
    const auto fold = [&](const std::vector<uint32_t>& ids, const std::vector<double>& values) {
      const auto t0 = std::chrono::steady_clock::now();
      const Eigen::Map<const Eigen::MatrixXd> f(values.data(), Eigen::Index(nw), Eigen::Index(ids.size()));
      const Eigen::MatrixXd m = p * f;
      for (size_t i = 0; i < ids.size(); ++i)
        for (int r = 0; r < 9; ++r) table[size_t(ids[i]) * 9 + size_t(r)] = static_cast<float>(m(r, Eigen::Index(i)));
      if (nw_all > 0)
        for (size_t i = 0; i < ids.size(); ++i)
          for (size_t l = 0; l < nw; ++l) entry_values[size_t(ids[i]) * nw + l] = static_cast<float>(values[i * nw + l]);
      st.tables_ms += Ms(t0);
    };
    if (auto it = brdf_of.find(model); it != brdf_of.end()) {
      const std::vector<uint32_t>& ids = it->second;
      std::vector<SpectralBrdf::Query> queries(ids.size());
      for (size_t i = 0; i < ids.size(); ++i) {
        const DirectionEntry& d = map.entries[ids[i]];
        queries[i].wi = Vector3(d.wi[0], d.wi[1], d.wi[2]).normalized();
        queries[i].wo = Vector3(d.wo[0], d.wo[1], d.wo[2]).normalized();
      }
      std::vector<double> f(ids.size() * nw);
      const auto t0 = std::chrono::steady_clock::now();
      // In tenths when the batch is large, for the progress line (the model's solve is cached after the
      // first, so the parts cost what the whole does; always cut alike, so that the values do not depend on
      // whether progress is shown).
      const size_t parts = ids.size() >= 20000 ? 10 : 1;
      for (size_t k = 0; k < parts; ++k) {
        const size_t b = ids.size() * k / parts, e = ids.size() * (k + 1) / parts;
        model->EvalBatch(std::span(queries).subspan(b, e - b), std::span(f).subspan(b * nw, (e - b) * nw), {});
        if (progress && parts > 1)
          std::cerr << "render: paint " << paint_number << " of " << models.size() << ": " << e << " of " << ids.size()
                    << " entries evaluated ("
                    << std::lround(Ms(t0) / 1000) << " s)\n";
      }
      st.eval_ms += Ms(t0);
      st.brdf_entries += ids.size();
      fold(ids, f);
    }
    if (auto it = mirror_of.find(model); it != mirror_of.end()) {
      const std::vector<uint32_t>& ids = it->second;
      std::vector<double> r(ids.size() * nw);
      const auto t0 = std::chrono::steady_clock::now();
      for (size_t i = 0; i < ids.size(); ++i) {
        const DirectionEntry& d = map.entries[ids[i]];
        const double cos = Vector3(d.wo[0], d.wo[1], d.wo[2]).normalized().z();
        model->SurfaceReflectance(cos, std::span<double>(r.data() + i * nw, nw));
      }
      st.eval_ms += Ms(t0);
      st.mirror_entries += ids.size();
      fold(ids, r);
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  Image img;
  img.width = int(map.width);
  img.height = int(map.height);
  img.rgb = map.base_rgb;
  const size_t n_pixels = size_t(map.width) * map.height;
  auto work = [&](size_t begin, size_t end) {
    for (size_t px = begin; px < end; ++px) {
      float r = 0, g = 0, b = 0;
      for (uint64_t s = map.pixel_begin[px]; s < map.pixel_begin[px + 1]; ++s) {
        const LightSample& ls = map.samples[s];
        const float* m = &table[size_t(ls.entry) * 9];
        r += m[0] * ls.w[0] + m[1] * ls.w[1] + m[2] * ls.w[2];
        g += m[3] * ls.w[0] + m[4] * ls.w[1] + m[5] * ls.w[2];
        b += m[6] * ls.w[0] + m[7] * ls.w[1] + m[8] * ls.w[2];
      }
      img.rgb[px * 3] += r;
      img.rgb[px * 3 + 1] += g;
      img.rgb[px * 3 + 2] += b;
    }
  };
  std::vector<std::thread> pool;
  const size_t chunk = (n_pixels + size_t(n_threads) - 1) / size_t(n_threads);
  for (int k = 1; k < n_threads; ++k)
    pool.emplace_back(work, std::min(n_pixels, k * chunk), std::min(n_pixels, (k + 1) * chunk));
  work(0, std::min(n_pixels, chunk));
  for (auto& th : pool) th.join();
  st.accumulate_ms = Ms(t0);
  if (spectral != nullptr) {
    // q(lambda) = sum over samples of x_entry(lambda) sum_c w_c b_c(lambda), plus the base's upsampled RGB;
    // the radiance is q times D65's at 1 cd/m^2.
    const size_t nw = nw_all;
    const std::vector<double> basis = RgbBasisSpectra(spectral->nm);
    std::vector<float> b(3 * nw), d65(nw);
    for (size_t i = 0; i < 3 * nw; ++i) b[i] = static_cast<float>(basis[i]);
    for (size_t l = 0; l < nw; ++l) d65[l] = static_cast<float>(D65RadiancePerCandela(spectral->nm[l]));
    spectral->values.assign(n_pixels * nw, 0.0f);
    auto spectral_work = [&](size_t begin, size_t end) {
      std::vector<float> light(nw);
      for (size_t px = begin; px < end; ++px) {
        float* q = &spectral->values[px * nw];
        for (size_t l = 0; l < nw; ++l)
          q[l] = map.base_rgb[3 * px] * b[l] + map.base_rgb[3 * px + 1] * b[nw + l] + map.base_rgb[3 * px + 2] * b[2 * nw + l];
        for (uint64_t s = map.pixel_begin[px]; s < map.pixel_begin[px + 1]; ++s) {
          const LightSample& ls = map.samples[s];
          const float* x = &entry_values[size_t(ls.entry) * nw];
          for (size_t l = 0; l < nw; ++l) q[l] += x[l] * (ls.w[0] * b[l] + ls.w[1] * b[nw + l] + ls.w[2] * b[2 * nw + l]);
        }
        for (size_t l = 0; l < nw; ++l) q[l] *= d65[l];
      }
    };
    std::vector<std::thread> spool;
    for (int k = 1; k < n_threads; ++k)
      spool.emplace_back(spectral_work, std::min(n_pixels, k * chunk), std::min(n_pixels, (k + 1) * chunk));
    spectral_work(0, std::min(n_pixels, chunk));
    for (auto& th : spool) th.join();
  }
  if (stats != nullptr) *stats = st;
  return img;
}

Status WriteExr(const Image& image, const std::string& path, const SpectralImage* spectral) {
  try {
    Imf::Header header(image.width, image.height);
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::addChromaticities(header, Imf::Chromaticities());  // Rec.709 primaries, D65 white
    Imf::addWhiteLuminance(header, 1.0f);
    if (spectral != nullptr) {
      for (double nm : spectral->nm) header.channels().insert(SpectralChannelName(nm), Imf::Channel(Imf::FLOAT));
      header.insert("spectralLayoutVersion", Imf::StringAttribute("1.0"));
      header.insert("emissiveUnits", Imf::StringAttribute("W.m^-2.sr^-1"));
    }
    Imf::OutputFile file(path.c_str(), header);
    Imf::FrameBuffer fb;
    const size_t xs = 3 * sizeof(float), ys = xs * size_t(image.width);
    char* base = const_cast<char*>(reinterpret_cast<const char*>(image.rgb.data()));
    fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
    fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
    fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
    if (spectral != nullptr) {
      const size_t nw = spectral->nm.size(), sx = nw * sizeof(float), sy = sx * size_t(image.width);
      char* sbase = const_cast<char*>(reinterpret_cast<const char*>(spectral->values.data()));
      for (size_t l = 0; l < nw; ++l)
        fb.insert(SpectralChannelName(spectral->nm[l]), Imf::Slice(Imf::FLOAT, sbase + l * sizeof(float), sx, sy));
    }
    file.setFrameBuffer(fb);
    file.writePixels(image.height);
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    return Status::Error(path + ": cannot write the OpenEXR image: " + what);
  }
  return Status::Ok();
}

std::vector<unsigned char> ToneMap(const Image& image, const double* ev, double* ev_used) {
  const size_t n = size_t(image.width) * image.height;
  double k;
  if (ev != nullptr) {
    k = std::exp2(*ev);
  } else {
    double sum = 0;
    for (size_t i = 0; i < n; ++i)
      sum += std::log(1e-4 + std::max(0.0, Luminance({image.rgb[3 * i], image.rgb[3 * i + 1], image.rgb[3 * i + 2]})));
    k = 0.18 / std::exp(sum / double(std::max<size_t>(n, 1)));
  }
  if (ev_used != nullptr) *ev_used = std::log2(k);
  // The sRGB encoding to 8 bits through a table on [0, 1] (2^14 steps: at most 0.2 of an 8-bit step off
  // the exact encoding, at black where its slope is steepest); the tone map stays cheap enough to redo
  // at every change of exposure.
  constexpr int kSteps = 1 << 14;
  static const std::vector<unsigned char> encode = [] {
    std::vector<unsigned char> t(kSteps + 1);
    for (int i = 0; i <= kSteps; ++i) t[size_t(i)] = static_cast<unsigned char>(std::lround(255 * SrgbEncode(double(i) / kSteps)));
    return t;
  }();
  std::vector<unsigned char> out(n * 3);
  const float kf = static_cast<float>(k);
  for (size_t i = 0; i < n; ++i) {
    const float r = kf * image.rgb[3 * i], g = kf * image.rgb[3 * i + 1], b = kf * image.rgb[3 * i + 2];
    const float s = kSteps / (1 + std::max(0.0f, 0.2126f * r + 0.7152f * g + 0.0722f * b));
    // A table index for any value, NaN included (as 0): no float-to-integer conversion out of range.
    const auto index = [](float v) { return v > 0 ? (v < kSteps ? size_t(v + 0.5f) : size_t(kSteps)) : size_t(0); };
    out[3 * i] = encode[index(r * s)];
    out[3 * i + 1] = encode[index(g * s)];
    out[3 * i + 2] = encode[index(b * s)];
  }
  return out;
}

Status WritePng(int width, int height, const std::vector<unsigned char>& rgb8, const std::string& path) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(width);
  img.height = png_uint_32(height);
  img.format = PNG_FORMAT_RGB;
  if (png_image_write_to_file(&img, path.c_str(), 0, rgb8.data(), 0, nullptr) == 0) {
    const std::string what = img.message;
    png_image_free(&img);
    return Status::Error(path + ": cannot write the PNG image: " + what);
  }
  return Status::Ok();
}

}  // namespace nacre::render
