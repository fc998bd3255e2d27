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

#include "base/threads.h"
#include "model/spectra/color_space.h"

namespace nacre::render {
namespace {

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// fn(begin, end) over [0, n) in n_threads equal parts, the first on this thread.
template <typename F>
void ParallelFor(size_t n, int n_threads, F&& fn) {
  std::vector<std::thread> pool;
  const size_t part = (n + size_t(n_threads) - 1) / size_t(n_threads);
  for (int k = 1; k < n_threads; ++k)
    pool.emplace_back(fn, std::min(n, k * part), std::min(n, (k + 1) * part));
  fn(0, std::min(n, part));
  for (auto& th : pool) th.join();
}

using FieldOf = std::map<const SpectralBrdf*, const sparkle::FlakeField*>;

// --sparkle: the glints, and the flake field of each flaky paint's model.
StatusOr<GlintImage> SlotGlints(const RayMap& map, std::span<const SpectralBrdf* const> slot_models,
                                const SparkleShade& sparkle, FieldOf* field_of) {
  if (sparkle.slot_fields.size() != slot_models.size())
    return Status::Error("expected " + std::to_string(slot_models.size()) + " flake field(s), got " +
                         std::to_string(sparkle.slot_fields.size()));
  for (const SpectralBrdf* m : slot_models)
    if (m->wavelengths_nm() != slot_models[0]->wavelengths_nm())
      return Status::Error("the paints' models have different wavelengths");
  NACRE_ASSIGN_OR_RETURN(GlintImage glints, ComputeGlints(map, sparkle.slot_fields,
                                                          slot_models[0]->wavelengths_nm(), sparkle.options));
  for (size_t s = 0; s < slot_models.size(); ++s)
    if (sparkle.slot_fields[s] != nullptr && !sparkle.slot_fields[s]->empty())
      (*field_of)[slot_models[s]] = sparkle.slot_fields[s];
  return glints;
}

// What the pixels sum, per entry: its 3 x K matrix (table) and, for --spectral, its f or R_F (entry_values);
// the *_s ones for the pixels that show their flakes (--sparkle: f - f_S where the paint has flakes).
struct EntryTables {
  size_t nk = 0, nt = 0;  // the light's coefficients, a table's numbers
  size_t nw_all = 0;      // --spectral: the wavelengths; else 0
  bool smoothing = false;
  std::vector<float> table, entry_values, table_s, entry_values_s;
};

// Into the tables of the pixels without glints (plain), of those with (smooth), or both.
enum class Into { kBoth, kPlain, kSmooth };

// P_{ck}(lambda) = (T W)_c(lambda) B_k(lambda): the entry's matrix is P f.
Eigen::MatrixXd EntryMatrixOperator(const RayMap& map, const std::vector<double>& nm, size_t nt) {
  const size_t nk = map.light.channels(), nw = nm.size();
  const Eigen::MatrixXd tw = RgbWeights(nm);
  const std::vector<double> basis = map.light.At(nm);
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(Eigen::Index(nt), Eigen::Index(nw));
  for (size_t c = 0; c < 3; ++c)
    for (size_t k = 0; k < nk; ++k)
      for (size_t l = 0; l < nw; ++l)
        p(Eigen::Index(nk * c + k), Eigen::Index(l)) =
            tw(Eigen::Index(c), Eigen::Index(l)) * basis[k * nw + l];
  return p;
}

// The entries ids, whose values (nw a column) are `values`, into the tables: their matrices p f, and the
// values themselves for --spectral.
void Fold(const Eigen::MatrixXd& p, const std::vector<uint32_t>& ids, const std::vector<double>& values,
          size_t nw, Into into, EntryTables* tables, ShadeStats* st) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t nt = tables->nt;
  const Eigen::Map<const Eigen::MatrixXd> f(values.data(), Eigen::Index(nw), Eigen::Index(ids.size()));
  const Eigen::MatrixXd m = p * f;
  for (auto [tab, ev] : {std::pair{&tables->table, &tables->entry_values},
                         std::pair{&tables->table_s, &tables->entry_values_s}}) {
    if ((tab == &tables->table && into == Into::kSmooth) ||
        (tab == &tables->table_s && (into == Into::kPlain || !tables->smoothing)))
      continue;
    for (size_t i = 0; i < ids.size(); ++i)
      for (size_t r = 0; r < nt; ++r)
        (*tab)[size_t(ids[i]) * nt + r] = static_cast<float>(m(Eigen::Index(r), Eigen::Index(i)));
    if (tables->nw_all > 0)
      for (size_t i = 0; i < ids.size(); ++i)
        for (size_t l = 0; l < nw; ++l)
          (*ev)[size_t(ids[i]) * nw + l] = static_cast<float>(values[i * nw + l]);
  }
  st->tables_ms += Ms(t0);
}

std::vector<SpectralBrdf::Query> BrdfQueries(const RayMap& map, const std::vector<uint32_t>& ids) {
  std::vector<SpectralBrdf::Query> queries(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    const DirectionEntry& d = map.entries[ids[i]];
    queries[i].wi = Vector3(d.wi[0], d.wi[1], d.wi[2]).normalized();
    queries[i].wo = Vector3(d.wo[0], d.wo[1], d.wo[2]).normalized();
  }
  return queries;
}

// The model's f of the queries into f (nw a query). In tenths when the batch is large, for the progress line
// (the model's solve is cached after the first, so the parts cost what the whole does; always cut alike, so
// that the values do not depend on whether progress is shown).
void EvaluateInParts(const SpectralBrdf& model, std::span<const SpectralBrdf::Query> queries, size_t nw,
                     bool progress, size_t paint_number, size_t n_paints, std::span<double> f) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t parts = queries.size() >= 20000 ? 10 : 1;
  for (size_t k = 0; k < parts; ++k) {
    const size_t b = queries.size() * k / parts, e = queries.size() * (k + 1) / parts;
    model.EvalBatch(queries.subspan(b, e - b), f.subspan(b * nw, (e - b) * nw), {});
    if (progress && parts > 1)
      std::cerr << "render: paint " << paint_number << " of " << n_paints << ": " << e << " of "
                << queries.size() << " entries evaluated (" << std::lround(Ms(t0) / 1000) << " s)\n";
  }
}

// f - f_S: the light the glints do not carry, cut at 0 (f_S may exceed the model's f where the fast model's
// correlated paths or multiple scattering differ from the glints' direct ways). Returns the number of
// entries cut at some wavelength.
size_t SubtractGlintBrdf(const sparkle::FlakeField& field, const std::vector<SpectralBrdf::Query>& queries,
                         size_t nw, int n_threads, std::vector<double>* f) {
  std::vector<uint8_t> clamped(queries.size(), 0);
  ParallelFor(queries.size(), n_threads, [&](size_t begin, size_t end) {
    std::vector<double> fs(nw);
    for (size_t i = begin; i < end; ++i) {
      field.ExpectedBrdf(queries[i].wi, queries[i].wo, fs);
      for (size_t l = 0; l < nw; ++l) {
        (*f)[i * nw + l] -= fs[l];
        if ((*f)[i * nw + l] < 0) {
          (*f)[i * nw + l] = 0;
          clamped[i] = 1;
        }
      }
    }
  });
  return size_t(std::count(clamped.begin(), clamped.end(), 1));
}

// A paint's BRDF entries ids into the tables; with `field` (the paint's flakes, where some pixel shows them)
// f for the plain pixels and f - f_S for the glinting ones.
void TabulateBrdfEntries(const SpectralBrdf& model, const RayMap& map, const std::vector<uint32_t>& ids,
                         const Eigen::MatrixXd& p, const sparkle::FlakeField* field, int n_threads,
                         bool progress, size_t paint_number, size_t n_paints, EntryTables* tables,
                         ShadeStats* st) {
  const size_t nw = model.wavelengths_nm().size();
  const std::vector<SpectralBrdf::Query> queries = BrdfQueries(map, ids);
  std::vector<double> f(ids.size() * nw);
  const auto t0 = std::chrono::steady_clock::now();
  EvaluateInParts(model, queries, nw, progress, paint_number, n_paints, f);
  st->eval_ms += Ms(t0);
  st->brdf_entries += ids.size();
  Fold(p, ids, f, nw, field == nullptr ? Into::kBoth : Into::kPlain, tables, st);
  if (field != nullptr) {
    const auto t1 = std::chrono::steady_clock::now();
    st->clamped_entries += SubtractGlintBrdf(*field, queries, nw, n_threads, &f);
    st->eval_ms += Ms(t1);
    Fold(p, ids, f, nw, Into::kSmooth, tables, st);
  }
}

// A paint's mirror entries ids into the tables: the clear coat's R_F at the entry's theta_o.
void TabulateMirrorEntries(const SpectralBrdf& model, const RayMap& map, const std::vector<uint32_t>& ids,
                           const Eigen::MatrixXd& p, EntryTables* tables, ShadeStats* st) {
  const size_t nw = model.wavelengths_nm().size();
  std::vector<double> r(ids.size() * nw);
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < ids.size(); ++i) {
    const DirectionEntry& d = map.entries[ids[i]];
    const double cos = Vector3(d.wo[0], d.wo[1], d.wo[2]).normalized().z();
    model.SurfaceReflectance(cos, std::span<double>(r.data() + i * nw, nw));
  }
  st->eval_ms += Ms(t0);
  st->mirror_entries += ids.size();
  Fold(p, ids, r, nw, Into::kBoth, tables, st);
}

// Every entry into the tables, grouped by model so that each model sees one batch.
void TabulateEntries(const RayMap& map, std::span<const SpectralBrdf* const> slot_models,
                     const FieldOf& field_of, int n_threads, bool progress, EntryTables* tables,
                     ShadeStats* st) {
  std::map<const SpectralBrdf*, std::vector<uint32_t>> brdf_of, mirror_of;
  for (uint32_t e = 0; e < map.entries.size(); ++e) {
    const DirectionEntry& d = map.entries[e];
    (d.kind == EntryKind::kBrdf ? brdf_of : mirror_of)[slot_models[d.slot]].push_back(e);
  }
  std::map<const SpectralBrdf*, bool> models;
  for (const auto& [m, v] : brdf_of) models[m] = true;
  for (const auto& [m, v] : mirror_of) models[m] = true;
  size_t paint_number = 0;
  for (const auto& [model, unused] : models) {
    ++paint_number;
    const Eigen::MatrixXd p = EntryMatrixOperator(map, model->wavelengths_nm(), tables->nt);
    if (auto it = brdf_of.find(model); it != brdf_of.end()) {
      const auto field = tables->smoothing ? field_of.find(model) : field_of.end();
      const sparkle::FlakeField* flakes = field == field_of.end() ? nullptr : field->second;
      TabulateBrdfEntries(*model, map, it->second, p, flakes, n_threads, progress, paint_number,
                          models.size(), tables, st);
    }
    if (auto it = mirror_of.find(model); it != mirror_of.end())
      TabulateMirrorEntries(*model, map, it->second, p, tables, st);
  }
}

// The image of the base's light alone: RGB as it is, or the basis's coefficients in RGB at the basis's own
// wavelengths (it meets no paint): sum_lambda (T W) B_k.
Image BaseImage(const RayMap& map) {
  Image img;
  img.width = int(map.width);
  img.height = int(map.height);
  const size_t n_pixels = size_t(map.width) * map.height, nk = map.light.channels();
  if (map.light.rgb()) {
    img.rgb = map.base;
    return img;
  }
  const Eigen::MatrixXd tw = RgbWeights(map.light.nm);
  const Eigen::Map<const Eigen::MatrixXd> basis(map.light.spectra.data(), Eigen::Index(map.light.nm.size()),
                                                Eigen::Index(nk));
  const Eigen::MatrixXd to_rgb = tw * basis;
  img.rgb.assign(n_pixels * 3, 0.0f);
  for (size_t px = 0; px < n_pixels; ++px)
    for (size_t c = 0; c < 3; ++c) {
      double v = 0;
      for (size_t k = 0; k < nk; ++k) v += to_rgb(Eigen::Index(c), Eigen::Index(k)) * map.base[px * nk + k];
      img.rgb[px * 3 + c] = static_cast<float>(v);
    }
  return img;
}

// Pixels [begin, end): the sum over their samples of the entry's matrix times the sample's weights, and
// when sparkling the glints' light (glint_tw: RGB weights at their wavelengths), added to the image.
void AccumulatePixels(const RayMap& map, const EntryTables& tables, const GlintImage& glints, bool sparkling,
                      const Eigen::MatrixXd& glint_tw, size_t begin, size_t end, Image* img) {
  const size_t nk = tables.nk, nt = tables.nt;
  for (size_t px = begin; px < end; ++px) {
    float r = 0, g = 0, b = 0;
    const bool glinting = tables.smoothing && glints.explicit_pixel[px];
    const float* tab = glinting ? tables.table_s.data() : tables.table.data();
    for (uint64_t s = map.pixel_begin[px]; s < map.pixel_begin[px + 1]; ++s) {
      const float* m = &tab[size_t(map.sample_entry[s]) * nt];
      const float* w = &map.sample_w[s * nk];
      if (nk == 3) {  // RGB light: written out, the same sums (and contractions) as before K was a variable
        r += m[0] * w[0] + m[1] * w[1] + m[2] * w[2];
        g += m[3] * w[0] + m[4] * w[1] + m[5] * w[2];
        b += m[6] * w[0] + m[7] * w[1] + m[8] * w[2];
        continue;
      }
      float sr = 0, sg = 0, sb = 0;
      for (size_t k = 0; k < nk; ++k) {
        sr += m[k] * w[k];
        sg += m[nk + k] * w[k];
        sb += m[2 * nk + k] * w[k];
      }
      r += sr;
      g += sg;
      b += sb;
    }
    if (sparkling) {  // the glints' light (0 where there are none)
      const float* q = &glints.q[px * glint_tw.cols()];
      for (Eigen::Index l = 0; l < glint_tw.cols(); ++l) {
        r += float(glint_tw(0, l)) * q[l];
        g += float(glint_tw(1, l)) * q[l];
        b += float(glint_tw(2, l)) * q[l];
      }
    }
    img->rgb[px * 3] += r;
    img->rgb[px * 3 + 1] += g;
    img->rgb[px * 3 + 2] += b;
  }
}

// Pixels [begin, end) of the spectral image: q(lambda), the sum over samples of x_entry(lambda) sum_k w_k
// B_k(lambda) (b: the basis in float) plus the base's light and the glints', times D65's radiance at
// 1 cd/m^2.
void AccumulateSpectralPixels(const RayMap& map, const EntryTables& tables, const GlintImage& glints,
                              bool sparkling, const std::vector<float>& b, const std::vector<float>& d65,
                              size_t begin, size_t end, SpectralImage* spectral) {
  const size_t nw = tables.nw_all, nk = tables.nk;
  for (size_t px = begin; px < end; ++px) {
    float* q = &spectral->values[px * nw];
    const float* base = &map.base[nk * px];
    const bool glinting = tables.smoothing && glints.explicit_pixel[px];
    const std::vector<float>& ev = glinting ? tables.entry_values_s : tables.entry_values;
    if (nk == 3) {  // RGB light: written out, the same sums (and contractions) as before K was a variable
      for (size_t l = 0; l < nw; ++l) q[l] = base[0] * b[l] + base[1] * b[nw + l] + base[2] * b[2 * nw + l];
      for (uint64_t s = map.pixel_begin[px]; s < map.pixel_begin[px + 1]; ++s) {
        const float* x = &ev[size_t(map.sample_entry[s]) * nw];
        const float w0 = map.sample_w[3 * s], w1 = map.sample_w[3 * s + 1], w2 = map.sample_w[3 * s + 2];
        for (size_t l = 0; l < nw; ++l) q[l] += x[l] * (w0 * b[l] + w1 * b[nw + l] + w2 * b[2 * nw + l]);
      }
    } else {
      for (size_t l = 0; l < nw; ++l) {
        q[l] = base[0] * b[l];
        for (size_t k = 1; k < nk; ++k) q[l] += base[k] * b[k * nw + l];
      }
      for (uint64_t s = map.pixel_begin[px]; s < map.pixel_begin[px + 1]; ++s) {
        const float* x = &ev[size_t(map.sample_entry[s]) * nw];
        const float* w = &map.sample_w[s * nk];
        for (size_t l = 0; l < nw; ++l) {
          float light = w[0] * b[l];
          for (size_t k = 1; k < nk; ++k) light += w[k] * b[k * nw + l];
          q[l] += x[l] * light;
        }
      }
    }
    if (sparkling)
      for (size_t l = 0; l < nw; ++l) q[l] += glints.q[px * nw + l];
    for (size_t l = 0; l < nw; ++l) q[l] *= d65[l];
  }
}

// --spectral: the radiance of every pixel at the models' wavelengths (spectral->nm).
void ShadeSpectral(const RayMap& map, const EntryTables& tables, const GlintImage& glints, bool sparkling,
                   int n_threads, SpectralImage* spectral) {
  const size_t nw = tables.nw_all, nk = tables.nk, n_pixels = size_t(map.width) * map.height;
  const std::vector<double> basis = map.light.At(spectral->nm);
  std::vector<float> b(nk * nw), d65(nw);
  for (size_t i = 0; i < nk * nw; ++i) b[i] = static_cast<float>(basis[i]);
  for (size_t l = 0; l < nw; ++l) d65[l] = static_cast<float>(D65RadiancePerCandela(spectral->nm[l]));
  spectral->values.assign(n_pixels * nw, 0.0f);
  ParallelFor(n_pixels, n_threads, [&](size_t begin, size_t end) {
    AccumulateSpectralPixels(map, tables, glints, sparkling, b, d65, begin, end, spectral);
  });
}

}  // namespace

std::vector<std::string> SlotPaints(const RayMap& map, const std::string& paint, const std::string& paint_b) {
  std::vector<std::string> out;
  for (const PaintSlot& s : map.slots)
    out.push_back(s.is_b ? (paint_b.empty() ? s.path : paint_b) : (paint.empty() ? s.path : paint));
  return out;
}

StatusOr<Image> Shade(const RayMap& map, std::span<const SpectralBrdf* const> slot_models, int threads,
                      ShadeStats* stats, SpectralImage* spectral, bool progress,
                      const SparkleShade* sparkle) {
  if (slot_models.size() != map.slots.size())
    return Status::Error("expected " + std::to_string(map.slots.size()) + " paint model(s), got " +
                         std::to_string(slot_models.size()));
  GlintImage glints;
  FieldOf field_of;  // the flaky paints' models
  if (sparkle != nullptr && !slot_models.empty()) {
    NACRE_ASSIGN_OR_RETURN(glints, SlotGlints(map, slot_models, *sparkle, &field_of));
  }
  // sparkling: the glints' light is added; smoothing: some pixel shows its flakes, so its BRDF entries need
  // f - f_S (not worth computing when every footprint is over the limit).
  const bool sparkling = !glints.explicit_pixel.empty(), smoothing = glints.stats.explicit_pixels > 0;
  ShadeStats st;
  st.samples = map.sample_entry.size();
  const int n_threads = ThreadCount(threads);
  EntryTables tables;
  tables.nk = map.light.channels();
  tables.nt = 3 * tables.nk;
  tables.smoothing = smoothing;
  tables.table.assign(map.entries.size() * tables.nt, 0.0f);
  if (spectral != nullptr && !slot_models.empty()) {
    spectral->nm = slot_models[0]->wavelengths_nm();
    tables.nw_all = spectral->nm.size();
    for (const SpectralBrdf* m : slot_models)
      if (m->wavelengths_nm() != spectral->nm)
        return Status::Error("the paints' models have different wavelengths");
  }
  tables.entry_values.assign(tables.nw_all * map.entries.size(), 0.0f);
  tables.table_s.assign(smoothing ? tables.table.size() : 0, 0.0f);
  tables.entry_values_s.assign(smoothing ? tables.entry_values.size() : 0, 0.0f);
  TabulateEntries(map, slot_models, field_of, n_threads, progress, &tables, &st);

  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::MatrixXd glint_tw =
      sparkling ? RgbWeights(slot_models[0]->wavelengths_nm()) : Eigen::MatrixXd();
  Image img = BaseImage(map);
  ParallelFor(size_t(map.width) * map.height, n_threads, [&](size_t begin, size_t end) {
    AccumulatePixels(map, tables, glints, sparkling, glint_tw, begin, end, &img);
  });
  st.accumulate_ms = Ms(t0);
  if (spectral != nullptr) ShadeSpectral(map, tables, glints, sparkling, n_threads, spectral);
  st.glints = glints.stats;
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
      for (double nm : spectral->nm)
        header.channels().insert(SpectralChannelName(nm), Imf::Channel(Imf::FLOAT));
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
        fb.insert(SpectralChannelName(spectral->nm[l]),
                  Imf::Slice(Imf::FLOAT, sbase + l * sizeof(float), sx, sy));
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
      sum += std::log(
          1e-4 + std::max(0.0, Luminance({image.rgb[3 * i], image.rgb[3 * i + 1], image.rgb[3 * i + 2]})));
    k = 0.18 / std::exp(sum / double(std::max<size_t>(n, 1)));
  }
  if (ev_used != nullptr) *ev_used = std::log2(k);
  // The sRGB encoding to 8 bits through a table on [0, 1] (2^14 steps: at most 0.2 of an 8-bit step off
  // the exact encoding, at black where its slope is steepest); the tone map stays cheap enough to redo
  // at every change of exposure.
  constexpr int kSteps = 1 << 14;
  static const std::vector<unsigned char> encode = [] {
    std::vector<unsigned char> t(kSteps + 1);
    for (int i = 0; i <= kSteps; ++i)
      t[size_t(i)] = static_cast<unsigned char>(std::lround(255 * SrgbEncode(double(i) / kSteps)));
    return t;
  }();
  std::vector<unsigned char> out(n * 3);
  const float kf = static_cast<float>(k);
  for (size_t i = 0; i < n; ++i) {
    const float r = kf * image.rgb[3 * i], g = kf * image.rgb[3 * i + 1], b = kf * image.rgb[3 * i + 2];
    const float s = kSteps / (1 + std::max(0.0f, 0.2126f * r + 0.7152f * g + 0.0722f * b));
    // A table index for any value, NaN included (as 0): no float-to-integer conversion out of range.
    const auto index = [](float v) {
      return v > 0 ? (v < kSteps ? size_t(v + 0.5f) : size_t(kSteps)) : size_t(0);
    };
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

StatusOr<std::string> EncodePng(int width, int height, const std::vector<unsigned char>& rgb8) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(width);
  img.height = png_uint_32(height);
  img.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;  // first the size, then the bytes (libpng's simplified API)
  if (png_image_write_to_memory(&img, nullptr, &size, 0, rgb8.data(), 0, nullptr) != 0) {
    std::string out(size, '\0');
    if (png_image_write_to_memory(&img, out.data(), &size, 0, rgb8.data(), 0, nullptr) != 0) {
      out.resize(size);
      return out;
    }
  }
  const std::string what = img.message;
  png_image_free(&img);
  return Status::Error("cannot encode the PNG image: " + what);
}

}  // namespace nacre::render
