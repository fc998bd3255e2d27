#include "render/glints.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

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

RecordGeometry Geometry(const SurfaceRecord& r) {
  RecordGeometry g;
  g.n = Vec3(r.n[0], r.n[1], r.n[2]).normalized();
  g.t = Vec3(r.t[0], r.t[1], r.t[2]).normalized();
  g.b = g.n.cross(g.t);
  g.wo = Vec3(r.wo[0], r.wo[1], r.wo[2]).normalized();
  int a = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(g.n[i]) > std::abs(g.n[a])) a = i;
  g.iu = (a + 1) % 3;
  g.iv = (a + 2) % 3;
  g.det = double(r.dx[0]) * r.dy[1] - double(r.dx[1]) * r.dy[0];
  return g;
}

double ExpectedFlakes(const sparkle::FlakeField& field, const RecordGeometry& g) {
  return field.FlakesPerMm2() * std::abs(g.det) * 1e-6;
}

struct Light {
  const RayMap& map;
  size_t nk, nw;
  std::vector<double> basis;  // B_k at the model's wavelengths, [k * nw + l]
  // The light arriving along the world direction wr at a hit of record r, into l (K numbers); false when
  // there is none.
  bool At(const SurfaceRecord& r, const Vec3& wr, std::span<double> l) const {
    const SparkleData& sp = map.sparkle;
    std::fill(l.begin(), l.end(), 0.0);
    bool any = false;
    if (r.flags & kMirrorOpen) {
      const float* texel = &sp.env_texels[size_t(LatLongPixel(wr, int(sp.env_width), int(sp.env_height), sp.env_rotation_rad)) * nk];
      for (size_t k = 0; k < nk; ++k) l[k] = texel[k];
      any = true;
    }
    if (sp.sun && (r.flags & kSunVisible) &&
        wr.dot(Vec3(sp.sun_dir[0], sp.sun_dir[1], sp.sun_dir[2])) >= sp.sun_cos_max) {
      for (size_t k = 0; k < nk; ++k) l[k] += sp.sun_radiance[k];
      any = true;
    }
    return any;
  }
};

// The glints of one record into q (nw numbers, added); counts into stats.
void RecordGlints(const SurfaceRecord& r, const RecordGeometry& g, const sparkle::FlakeField& field, const Light& light,
                  std::span<float> q, GlintStats* stats) {
  const double area = std::abs(g.det);
  if (!(area > 0)) return;
  const Vector3 wo(g.wo.x(), g.wo.y(), g.wo.z());
  const double reach = field.MaxApparentShiftUm(wo) + field.MaxDiameterUm();
  const double hu = 0.5 * (std::abs(r.dx[0]) + std::abs(r.dy[0])) + reach;
  const double hv = 0.5 * (std::abs(r.dx[1]) + std::abs(r.dy[1])) + reach;
  // (t, b) on the surface to (u, v): the flakes' apparent shift, which the field gives in (t, b).
  const double tu = g.t[g.iu], tv = g.t[g.iv], bu = g.b[g.iu], bv = g.b[g.iv];
  const double scale = r.weight / r.uv_per_area;
  std::vector<double> w(light.nw), l(light.nk);
  field.ForEachFlake(r.u_um - hu, r.v_um - hv, r.u_um + hu, r.v_um + hv, [&](const sparkle::FlakeInstance& f) {
    double x, y;
    field.ApparentPosition(f, wo, &x, &y);
    const double ou = f.x_um - r.u_um + (x - f.x_um) * tu + (y - f.y_um) * bu;
    const double ov = f.y_um - r.v_um + (x - f.x_um) * tv + (y - f.y_um) * bv;
    // Footprint coordinates: the pixel is [-1/2, 1/2]^2 of its two edges.
    const double alpha = (ou * r.dy[1] - ov * r.dy[0]) / g.det, beta = (double(r.dx[0]) * ov - double(r.dx[1]) * ou) / g.det;
    const double h = 0.5 * std::sqrt(field.ProjectedAreaUm2(f, wo) * r.uv_per_area / area);
    const double cover = Overlap(alpha, h) * Overlap(beta, h);
    if (cover <= 0) return;
    ++stats->flakes;
    Vector3 wr;
    if (!field.Reflect(f, wo, &wr)) return;
    const Vec3 wr_world = g.t * wr.x() + g.b * wr.y() + g.n * wr.z();
    if (!light.At(r, wr_world, l)) return;
    ++stats->glints;
    field.GlintWeight(f, wo, wr, w);
    for (size_t j = 0; j < light.nw; ++j) {
      double lj = 0;
      for (size_t k = 0; k < light.nk; ++k) lj += l[k] * light.basis[k * light.nw + j];
      q[j] += static_cast<float>(scale * cover * w[j] * lj);
    }
  });
}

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
  // Each pixel's records, and whether its footprints are small enough.
  std::vector<size_t> begin;  // the first record of each pixel that has records
  std::vector<double> counts;
  for (size_t i = 0; i < records.size(); ++i) {
    if (i == 0 || records[i].pixel != records[i - 1].pixel) begin.push_back(i);
    if (const auto* f = field_of(records[i])) counts.push_back(ExpectedFlakes(*f, Geometry(records[i])));
  }
  begin.push_back(records.size());
  if (!counts.empty()) {
    std::nth_element(counts.begin(), counts.begin() + long(counts.size() / 2), counts.end());
    out.stats.median_flakes_per_footprint = counts[counts.size() / 2];
  }
  const size_t groups = begin.size() - 1;
  const int threads = options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<GlintStats> part(static_cast<size_t>(threads));
  std::atomic<size_t> next{0};
  constexpr size_t kChunk = 64;
  auto work = [&](GlintStats* st) {
    for (size_t c0; (c0 = next.fetch_add(kChunk)) < groups;) {
      for (size_t gi = c0; gi < std::min(groups, c0 + kChunk); ++gi) {
        bool flaky = false, small = true;
        for (size_t i = begin[gi]; i < begin[gi + 1]; ++i) {
          if (const auto* f = field_of(records[i])) {
            flaky = true;
            small = small && ExpectedFlakes(*f, Geometry(records[i])) <= options.max_flakes_per_pixel;
          }
        }
        if (!flaky) continue;
        if (!small) {
          ++st->smooth_pixels;
          continue;
        }
        const uint32_t px = records[begin[gi]].pixel;
        out.explicit_pixel[px] = 1;
        ++st->explicit_pixels;
        for (size_t i = begin[gi]; i < begin[gi + 1]; ++i)
          if (const auto* f = field_of(records[i]))
            RecordGlints(records[i], Geometry(records[i]), *f, light, std::span(out.q).subspan(size_t(px) * nw, nw), st);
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
