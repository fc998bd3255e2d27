#include "render/glints.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "base/threads.h"
#include "render/environment.h"

namespace nacre::render {
namespace {

// The overlap of [c - h, c + h] with [-1/2, 1/2].
double Overlap(double c, double h) { return std::max(0.0, std::min(c + h, 0.5) - std::max(c - h, -0.5)); }

struct RecordGeometry {
  Vec3 n, t, b, wo;
  int iu = 0, iv = 0;  // the world axes of u and v
  double det = 0;      // the footprint's signed area in (u, v), µm²
};

// The footprint's signed area in (u, v), µm².
double FootprintDet(const SurfaceRecord& r) { return double(r.dx[0]) * r.dy[1] - double(r.dx[1]) * r.dy[0]; }

RecordGeometry Geometry(const SurfaceRecord& r) {
  RecordGeometry g;
  g.n = Vec3(r.n[0], r.n[1], r.n[2]).normalized();
  g.t = Vec3(r.t[0], r.t[1], r.t[2]).normalized();
  g.b = g.n.cross(g.t);
  g.wo = Vec3(r.wo[0], r.wo[1], r.wo[2]).normalized();
  // The tracer's axis; a record without it (an older file): the largest component of the float normal.
  int a = RecordAxis(r);
  if (a < 0) a = LargestAxis(g.n);
  g.iu = (a + 1) % 3;
  g.iv = (a + 2) % 3;
  g.det = FootprintDet(r);
  return g;
}

// The flakes a record's footprint holds on average.
double ExpectedFlakes(const sparkle::FlakeField& field, const SurfaceRecord& r) {
  return field.FlakesPerMm2() * std::abs(FootprintDet(r)) * 1e-6;
}

struct Light {
  const RayMap& map;
  size_t nk, nw;
  std::vector<double> basis;  // B_k at the model's wavelengths, [k * nw + l]
  // The light arriving along the world direction wr at a hit of record r, into l (K numbers); false when
  // there is none. sun_only: the sun's disc alone.
  bool At(const SurfaceRecord& r, const Vec3& wr, bool sun_only, std::span<double> l) const {
    const SparkleData& sp = map.sparkle;
    std::fill(l.begin(), l.end(), 0.0);
    bool any = false;
    if (!sun_only && (r.flags & kMirrorOpen)) {
      const float* texel = &sp.env_texels[size_t(LatLongPixel(wr, int(sp.env_width), int(sp.env_height),
                                                              sp.env_rotation_rad)) *
                                          nk];
      for (size_t k = 0; k < nk; ++k) l[k] = texel[k];
      any = true;
    }
    if (sp.sun && (r.flags & kSunVisible) && wr.dot(SunDir()) >= sp.sun_cos_max) {
      for (size_t k = 0; k < nk; ++k) l[k] += sp.sun_radiance[k];
      any = true;
    }
    return any;
  }
  Vec3 SunDir() const { return Vec3(map.sparkle.sun_dir[0], map.sparkle.sun_dir[1], map.sparkle.sun_dir[2]); }
  // q += scale x[l] sum_k l_k B_k(l).
  void Add(double scale, std::span<const double> x, std::span<const double> l, std::span<float> q) const {
    for (size_t j = 0; j < nw; ++j) {
      double lj = 0;
      for (size_t k = 0; k < nk; ++k) lj += l[k] * basis[k * nw + j];
      q[j] += static_cast<float>(scale * x[j] * lj);
    }
  }
};

// The cells of the sun's glints in a large footprint: the field's cell doubled until a searched box of this
// area (µm²) spans about 4 x 4 of them, so that a pixel draws a few hundred streams whatever its size.
double SunCellUm(double base_um, double footprint_um2) {
  double cell = base_um;
  while (cell * cell * 16 < footprint_um2) cell *= 2;
  return cell;
}

// The flakes of one record, as they are met: each one's share of the footprint and its mirrored light.
class RecordGlints {
 public:
  RecordGlints(const SurfaceRecord& r, const sparkle::FlakeField& field, const Light& light,
               std::span<float> q, GlintStats* stats)
      : r_(r),
        g_(Geometry(r)),
        field_(field),
        light_(light),
        q_(q),
        stats_(stats),
        wo_(g_.wo.x(), g_.wo.y(), g_.wo.z()),
        view_(field, wo_),
        w_(light.nw),
        l_(light.nk) {
    const double reach = field.MaxApparentShiftUm(wo_) + field.MaxDiameterUm();
    hu_ = 0.5 * (std::abs(r.dx[0]) + std::abs(r.dy[0])) + reach;
    hv_ = 0.5 * (std::abs(r.dx[1]) + std::abs(r.dy[1])) + reach;
  }

  // Every flake in the footprint, mirroring the environment and the sun.
  void All() {
    if (!(std::abs(g_.det) > 0)) return;
    field_.ForEachFlake(r_.u_um - hu_, r_.v_um - hv_, r_.u_um + hu_, r_.v_um + hv_,
                        [&](const sparkle::FlakeInstance& f) { Flake(f, false); });
  }

  // A footprint of too many flakes: only the sun's glints, from the flakes whose normals face it, less
  // what they carry on average (which the smooth image holds: f, not f - f_S, in such a pixel).
  void SunOnly(double base_cell_um) {
    // Cells from the searched box, not the footprint's area: a thin footprint's box is the work.
    const double cell_um = SunCellUm(base_cell_um, 4 * hu_ * hv_);
    const SparkleData& sp = light_.map.sparkle;
    if (!sp.sun || !(r_.flags & kSunVisible) || !(std::abs(g_.det) > 0)) return;
    const Vec3 s = light_.SunDir();
    const Vector3 wl(s.dot(g_.t), s.dot(g_.b), s.dot(g_.n));
    if (wl.z() <= 0) return;
    const double radius = std::acos(sp.sun_cos_max);
    field_.ForEachFlakeFacing(r_.u_um - hu_, r_.v_um - hv_, r_.u_um + hu_, r_.v_um + hv_, cell_um, radius / 4,
                              wl, radius, wo_, [&](const sparkle::FlakeInstance& f) { Flake(f, true); });
    // The expectation: f_S at the disc's centre times its irradiance, E cos(theta) = L Omega cos(theta).
    std::vector<double> fs(light_.nw), sun(light_.nk);
    field_.ExpectedBrdf(wl.normalized(), wo_, fs);
    for (size_t k = 0; k < light_.nk; ++k) sun[k] = sp.sun_radiance[k];
    light_.Add(-r_.weight * 2 * kPi * (1 - sp.sun_cos_max) * wl.normalized().z(), fs, sun, q_);
  }

 private:
  void Flake(const sparkle::FlakeInstance& f, bool sun_only) {
    double x, y;
    field_.ApparentPosition(f, wo_, &x, &y);
    // (t, b) on the surface to (u, v): the flakes' apparent shift, which the field gives in (t, b).
    const double su = x - f.x_um, sv = y - f.y_um;
    const double ou = f.x_um - r_.u_um + su * g_.t[g_.iu] + sv * g_.b[g_.iu];
    const double ov = f.y_um - r_.v_um + su * g_.t[g_.iv] + sv * g_.b[g_.iv];
    // Footprint coordinates: the pixel is [-1/2, 1/2]^2 of its two edges.
    const double alpha = (ou * r_.dy[1] - ov * r_.dy[0]) / g_.det,
                 beta = (double(r_.dx[0]) * ov - double(r_.dx[1]) * ou) / g_.det;
    const double h = 0.5 * std::sqrt(field_.ProjectedAreaUm2(f, wo_) * r_.uv_per_area / std::abs(g_.det));
    const double cover = Overlap(alpha, h) * Overlap(beta, h);
    if (cover <= 0) return;
    ++stats_->flakes;
    Vector3 wr;
    if (!field_.Reflect(f, wo_, &wr)) return;
    if (!light_.At(r_, g_.t * wr.x() + g_.b * wr.y() + g_.n * wr.z(), sun_only, l_)) return;
    ++stats_->glints;
    field_.GlintWeight(view_, f, wr, w_);
    light_.Add(r_.weight / r_.uv_per_area * cover, w_, l_, q_);
  }

  const SurfaceRecord& r_;
  const RecordGeometry g_;
  const sparkle::FlakeField& field_;
  const Light& light_;
  std::span<float> q_;
  GlintStats* stats_;
  const Vector3 wo_;
  const sparkle::FlakeField::ViewWay view_;
  double hu_ = 0, hv_ = 0;
  std::vector<double> w_, l_;
};

}  // namespace

StatusOr<GlintImage> ComputeGlints(const RayMap& map, std::span<const sparkle::FlakeField* const> slot_fields,
                                   const std::vector<double>& nm, const GlintOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!map.has_sparkle)
    return Status::Error("the ray map has no glint records; trace it with nacre raymap --sparkle");
  if (slot_fields.size() != map.slots.size())
    return Status::Error("expected " + std::to_string(map.slots.size()) + " flake field(s), got " +
                         std::to_string(slot_fields.size()));
  if (!(options.max_flakes_per_pixel > 0)) return Status::Error("max_flakes_per_pixel must be > 0");
  for (const sparkle::FlakeField* f : slot_fields)
    if (f != nullptr && !f->empty() && f->grid().nm() != nm)
      return Status::Error("the flakes and the paint model need one wavelength grid");
  const size_t n_pixels = size_t(map.width) * map.height, nw = nm.size();
  GlintImage out;
  out.explicit_pixel.assign(n_pixels, 0);
  out.q.assign(n_pixels * nw, 0.0f);
  Light light{map, map.light.channels(), nw, map.light.At(nm)};
  const auto field_of = [&](const SurfaceRecord& r) -> const sparkle::FlakeField* {
    const sparkle::FlakeField* f = slot_fields[r.slot];
    return f != nullptr && !f->empty() ? f : nullptr;
  };
  const std::vector<SurfaceRecord>& records = map.sparkle.records;
  // Each pixel's records, and each record's expected flakes (for its pixel's limit and the median).
  std::vector<size_t> begin;  // the first record of each pixel that has records
  std::vector<double> expected(records.size(), 0.0), counts;  // expected: 0 for a record without flakes
  for (size_t i = 0; i < records.size(); ++i) {
    if (i == 0 || records[i].pixel != records[i - 1].pixel) begin.push_back(i);
    if (const auto* f = field_of(records[i])) {
      expected[i] = ExpectedFlakes(*f, records[i]);
      counts.push_back(expected[i]);
    }
  }
  begin.push_back(records.size());
  if (!counts.empty()) {
    std::nth_element(counts.begin(), counts.begin() + long(counts.size() / 2), counts.end());
    out.stats.median_flakes_per_footprint = counts[counts.size() / 2];
  }
  const size_t groups = begin.size() - 1;
  const int threads = ThreadCount(options.threads);
  std::vector<GlintStats> part(static_cast<size_t>(threads));
  std::atomic<size_t> next{0};
  constexpr size_t kChunk = 64;
  auto work = [&](GlintStats* st) {
    for (size_t c0; (c0 = next.fetch_add(kChunk)) < groups;) {
      for (size_t gi = c0; gi < std::min(groups, c0 + kChunk); ++gi) {
        bool flaky = false, small = true;
        for (size_t i = begin[gi]; i < begin[gi + 1]; ++i) {
          if (field_of(records[i]) != nullptr) {
            flaky = true;
            small = small && expected[i] <= options.max_flakes_per_pixel;
          }
        }
        if (!flaky) continue;
        const uint32_t px = records[begin[gi]].pixel;
        const std::span<float> q = std::span(out.q).subspan(size_t(px) * nw, nw);
        if (small) {
          out.explicit_pixel[px] = 1;
          ++st->explicit_pixels;
        } else {
          ++st->smooth_pixels;
        }
        for (size_t i = begin[gi]; i < begin[gi + 1]; ++i) {
          const sparkle::FlakeField* f = field_of(records[i]);
          if (f == nullptr) continue;
          RecordGlints glints(records[i], *f, light, q, st);
          if (small)
            glints.All();
          else if (options.sun_glints_beyond)
            glints.SunOnly(f->options().cell_um);
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(work, &part[size_t(k)]);
  work(&part[0]);
  for (auto& th : pool) th.join();
  const double median = out.stats.median_flakes_per_footprint;
  for (const GlintStats& p : part) {
    out.stats.explicit_pixels += p.explicit_pixels;
    out.stats.smooth_pixels += p.smooth_pixels;
    out.stats.flakes += p.flakes;
    out.stats.glints += p.glints;
  }
  out.stats.median_flakes_per_footprint = median;
  out.stats.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace nacre::render
