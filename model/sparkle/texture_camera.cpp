#include "model/sparkle/texture_camera.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

namespace nacre::sparkle {
namespace {

// Polar cosine nodes for the directional-hemispherical integral seen from the normal, u = mu^2 on a
// midpoint rule: int f cos dw = pi int_0^1 f du for a view along the normal of an isotropic paint.
constexpr int kHemisphereNodes = 256;

// The source's disc as directions with weights: the integral over the disc of g(w) cos(theta_w) dw,
// divided by Omega cos(theta_l), is sum_k weight_k g(w_k). Rings of equal solid angle (a midpoint rule in
// the cosine of the angle to the centre), 16 azimuths each.
void DiscNodes(const Vector3& centre, double half_angle, std::vector<Vector3>* dirs,
               std::vector<double>* weights) {
  constexpr int kRings = 6, kAz = 16;
  const Vector3 a = std::abs(centre.z()) < 0.9 ? centre.cross(Vector3(0, 0, 1)).normalized()
                                               : centre.cross(Vector3(1, 0, 0)).normalized();
  const Vector3 b = centre.cross(a);
  const double cmin = std::cos(half_angle);
  for (int r = 0; r < kRings; ++r) {
    const double c = 1 - (1 - cmin) * (r + 0.5) / kRings, s = std::sqrt(std::max(0.0, 1 - c * c));
    for (int q = 0; q < kAz; ++q) {
      const double ph = 2 * kPi * (q + 0.5) / kAz;
      const Vector3 w = (c * centre + s * (std::cos(ph) * a + std::sin(ph) * b)).normalized();
      if (w.z() <= 0) continue;  // below the horizon: no light
      dirs->push_back(w);
      weights->push_back(w.z() / (kRings * kAz * centre.z()));
    }
  }
}

// Adds `value` x the overlap of a square of side `side` centred at (cx, cy) (µm) with each pixel, as a
// fraction of the pixel.
void Splat(std::vector<float>* xyz, int w, int h, double pixel, double cx, double cy, double side,
           const Xyz& v) {
  const double x0 = (cx - side / 2) / pixel, x1 = (cx + side / 2) / pixel;
  const double y0 = (cy - side / 2) / pixel, y1 = (cy + side / 2) / pixel;
  const int i0 = std::max(0, static_cast<int>(std::floor(x0))),
            i1 = std::min(w - 1, static_cast<int>(std::floor(x1)));
  const int j0 = std::max(0, static_cast<int>(std::floor(y0))),
            j1 = std::min(h - 1, static_cast<int>(std::floor(y1)));
  for (int j = j0; j <= j1; ++j) {
    const double oy = std::min(y1, j + 1.0) - std::max(y0, static_cast<double>(j));
    if (oy <= 0) continue;
    for (int i = i0; i <= i1; ++i) {
      const double ox = std::min(x1, i + 1.0) - std::max(x0, static_cast<double>(i));
      if (ox <= 0) continue;
      float* p = &(*xyz)[3 * (static_cast<size_t>(j) * w + i)];
      const double f = ox * oy;
      p[0] += static_cast<float>(f * v.X);
      p[1] += static_cast<float>(f * v.Y);
      p[2] += static_cast<float>(f * v.Z);
    }
  }
}

Xyz Scaled(const Colorimetry& c, std::span<const double> beta) {
  Xyz v = c.ToXyz(beta);
  v.X /= 100;
  v.Y /= 100;
  v.Z /= 100;
  return v;
}

}  // namespace

int TextureCamera::Side() const { return static_cast<int>(std::lround(field_mm * 1000 / pixel_um)); }

StatusOr<TextureImage> SimulateTexture(const FlakeField& field, const SpectralBrdf& model,
                                       const Colorimetry& colorimetry, const TextureCamera& camera,
                                       const Illumination& light, int threads) {
  const size_t nw = field.grid().size();
  if (model.wavelengths_nm().size() != nw || !(colorimetry.grid() == field.grid()))
    return Status::Error(
        "sparkle: the paint model, the colorimetry and the flake field need one wavelength grid");
  if (!(camera.pixel_um > 0) || !(camera.field_mm > 0))
    return Status::Error("sparkle: pixel and field sizes must be > 0");
  const int side = camera.Side();
  if (side < 1 || side > kMaxTextureSide)
    return Status::Error("sparkle: the field is " + std::to_string(side) + " pixels across; expected 1 to " +
                         std::to_string(kMaxTextureSide) + " (field / pixel)");
  if (!light.diffuse && !(light.incidence_deg >= 0 && light.incidence_deg < 90 && light.half_angle_deg > 0 &&
                          light.half_angle_deg <= 10))
    return Status::Error("sparkle: the source needs incidence in [0, 90) and half-angle in (0, 10] degrees");
  threads = std::max(1, threads);

  TextureImage img;
  img.width = img.height = side;
  img.pixel_um = camera.pixel_um;
  const Vector3 wo(0, 0, 1);
  const Vector3 wl = DirectionFromAngles(Radians(light.incidence_deg), 0);
  const double half = Radians(light.half_angle_deg), cos_half = std::cos(half);
  const double omega = 2 * kPi * (1 - cos_half);

  // The smooth part and what the glints carry on average, per wavelength (luminance factor).
  std::vector<double> model_beta(nw, 0.0), glint_beta(nw, 0.0), v(nw);
  // Directional: the disc's nodes; diffuse: cos^2(theta_i) on a midpoint rule (int f cos dw = pi int f du
  // for a view along the normal of an isotropic paint). One batch, so that the model solves once.
  std::vector<Vector3> dirs;
  std::vector<double> weights;
  if (!light.diffuse) {
    DiscNodes(wl, half, &dirs, &weights);
  } else {
    for (int i = 0; i < kHemisphereNodes; ++i) {
      dirs.push_back(DirectionFromAngles(std::acos(std::sqrt((i + 0.5) / kHemisphereNodes)), 0));
      weights.push_back(1.0 / kHemisphereNodes);
    }
  }
  std::vector<SpectralBrdf::Query> q;
  for (const Vector3& w : dirs) q.push_back({w, wo});
  std::vector<double> fm(q.size() * nw);
  model.EvalBatch(q, fm, {});
  for (size_t k = 0; k < q.size(); ++k) {
    field.ExpectedBrdf(q[k].wi, wo, v);
    for (size_t l = 0; l < nw; ++l) {
      model_beta[l] += kPi * weights[k] * fm[k * nw + l];
      glint_beta[l] += kPi * weights[k] * v[l];
    }
  }
  std::vector<double> smooth(nw);
  for (size_t l = 0; l < nw; ++l) {
    smooth[l] = model_beta[l] - glint_beta[l];
    if (smooth[l] < 0) {
      img.smooth_clamped = true;
      smooth[l] = 0;
    }
  }
  const Xyz s = Scaled(colorimetry, smooth);
  img.smooth_y = s.Y;
  img.model_y = Scaled(colorimetry, model_beta).Y;
  img.glint_expected_y = Scaled(colorimetry, glint_beta).Y;
  img.xyz.resize(3 * static_cast<size_t>(side) * side);
  for (size_t p = 0; p < img.xyz.size(); p += 3) {
    img.xyz[p] = static_cast<float>(s.X);
    img.xyz[p + 1] = static_cast<float>(s.Y);
    img.xyz[p + 2] = static_cast<float>(s.Z);
  }

  // The glints, in a fixed number of horizontal bands of the field whatever the thread count, each into
  // its own rows (with a margin for the flakes that spill over), merged in band order: the image is the
  // same on any number of threads.
  const double extent = side * camera.pixel_um;
  const double scale = light.diffuse ? 1.0 : kPi / (omega * wl.z());
  const int bands = std::min(side, 16);
  const int margin = static_cast<int>(std::ceil(field.MaxDiameterUm() / camera.pixel_um)) + 2;
  struct Band {
    int row0 = 0, rows = 0;
    std::vector<float> xyz;
    size_t glints = 0, flakes = 0;
    double sum = 0, sum_sq = 0;
  };
  std::vector<Band> out(static_cast<size_t>(bands));
  const FlakeField::ViewWay view(field, wo);
  std::atomic<int> next{0};
  auto work = [&] {
    std::vector<double> w(nw);
    for (int b; (b = next++) < bands;) {
      Band& band = out[static_cast<size_t>(b)];
      const int r0 = side * b / bands, r1 = side * (b + 1) / bands;
      band.row0 = r0 - margin;
      band.rows = r1 - r0 + 2 * margin;
      band.xyz.assign(3 * static_cast<size_t>(band.rows) * side, 0.0f);
      field.ForEachFlake(0, r0 * camera.pixel_um, extent, r1 * camera.pixel_um, [&](const FlakeInstance& f) {
        ++band.flakes;
        Vector3 wr;
        if (!field.Reflect(f, wo, &wr)) return;
        if (!light.diffuse && wr.dot(wl) < cos_half) return;
        field.GlintWeight(view, f, wr, w);
        const double area = field.ProjectedAreaUm2(f, wo);
        for (double& x : w) x *= scale;
        const Xyz g = Scaled(colorimetry, w);
        double x, y;
        field.ApparentPosition(f, wo, &x, &y);
        Splat(&band.xyz, side, band.rows, camera.pixel_um, x, y - band.row0 * camera.pixel_um,
              std::sqrt(area), g);
        ++band.glints;
        band.sum += g.Y * area;
        band.sum_sq += (g.Y * area) * (g.Y * area);
      });
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  double sum_glint = 0, sum_sq = 0;
  for (const Band& band : out) {
    for (int r = 0; r < band.rows; ++r) {
      const int row = band.row0 + r;
      if (row < 0 || row >= side) continue;
      const float* src = &band.xyz[3 * static_cast<size_t>(r) * side];
      float* dst = &img.xyz[3 * static_cast<size_t>(row) * side];
      for (int i = 0; i < 3 * side; ++i) dst[i] += src[i];
    }
    img.glints += band.glints;
    img.flakes += band.flakes;
    sum_glint += band.sum;
    sum_sq += band.sum_sq;
  }
  img.glint_mean_y = sum_glint / (extent * extent);
  // A compound Poisson sum: its variance is the sum of the squared terms' expectation.
  img.glint_mean_y_stderr = std::sqrt(sum_sq) / (extent * extent);
  double sum = 0;
  for (size_t p = 1; p < img.xyz.size(); p += 3) sum += img.xyz[p];
  img.mean_y = sum / (static_cast<double>(side) * side);
  return img;
}

double MedianY(const TextureImage& image) {
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (n == 0) return 0;
  std::vector<float> y(n);
  for (size_t i = 0; i < n; ++i) y[i] = image.xyz[3 * i + 1];
  std::nth_element(y.begin(), y.begin() + static_cast<long>(n / 2), y.end());
  return y[n / 2];
}

SparkleFigures MeasureSparkle(const TextureImage& image) {
  SparkleFigures fig;
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (n == 0) return fig;
  std::vector<float> y(n);
  for (size_t i = 0; i < n; ++i) y[i] = image.xyz[3 * i + 1];
  fig.background_y = MedianY(image);
  const double thr = std::max(kSparkleContrast * fig.background_y, 1.0);
  const double a_pix = image.pixel_um * image.pixel_um;
  std::vector<uint8_t> seen(n, 0);
  std::vector<size_t> stack;
  size_t sparkling = 0;
  double intensity_sum = 0;
  for (size_t i = 0; i < n; ++i) {
    if (seen[i] || y[i] < thr) continue;
    // One sparkle point: its 8-connected sparkle pixels.
    double excess = 0;
    stack.assign(1, i);
    seen[i] = 1;
    while (!stack.empty()) {
      const size_t p = stack.back();
      stack.pop_back();
      ++sparkling;
      excess += (y[p] - fig.background_y) * a_pix;
      const int px = static_cast<int>(p % image.width), py = static_cast<int>(p / image.width);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = px + dx, qy = py + dy;
          if (qx < 0 || qy < 0 || qx >= image.width || qy >= image.height) continue;
          const size_t q = static_cast<size_t>(qy) * image.width + qx;
          if (!seen[q] && y[q] >= thr) {
            seen[q] = 1;
            stack.push_back(q);
          }
        }
      }
    }
    ++fig.points;
    intensity_sum += std::log10(std::max(excess, 1.0));
  }
  fig.area_pct = 100.0 * static_cast<double>(sparkling) / static_cast<double>(n);
  fig.intensity = fig.points ? intensity_sum / static_cast<double>(fig.points) : 0;
  fig.points_per_mm2 = static_cast<double>(fig.points) / (static_cast<double>(n) * a_pix * 1e-6);
  fig.grade = fig.points_per_mm2 * fig.intensity;
  return fig;
}

double MeasureGraininess(const TextureImage& image, double cell_um) {
  const int b = std::max(1, static_cast<int>(std::lround(cell_um / image.pixel_um)));
  const int nx = image.width / b, ny = image.height / b;
  if (nx * ny < 2) return 0;
  double s1 = 0, s2 = 0;
  for (int cy = 0; cy < ny; ++cy) {
    for (int cx = 0; cx < nx; ++cx) {
      double m = 0;
      for (int j = 0; j < b; ++j)
        for (int i = 0; i < b; ++i) m += image.Y(cx * b + i, cy * b + j);
      m /= b * b;
      s1 += m;
      s2 += m * m;
    }
  }
  const double cells = static_cast<double>(nx) * ny, mean = s1 / cells;
  const double var = std::max(0.0, s2 / cells - mean * mean) * cells / (cells - 1);
  return mean > 0 ? 100 * std::sqrt(var) / mean : 0;
}

}  // namespace nacre::sparkle
