#include "render/raymap.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <iostream>
#include <map>
#include <thread>
#include <unordered_map>

#include "base/geometry.h"
#include "base/hash.h"
#include "base/text_file.h"
#include "base/threads.h"

namespace nacre::render {
namespace {

// SplitMix64 (Steele, Lea & Flood 2014): one stream per pixel, seeded from the seed and the pixel's index,
// so that no pixel depends on the order in which threads take them.
struct Rng {
  uint64_t s;
  Rng(uint64_t seed, uint64_t pixel) : s(seed * 0x9E3779B97F4A7C15ull ^ (pixel + 0x632BE59BD9B4E019ull)) {
    Next();
  }
  uint64_t Next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
};

// n stratified pairs in [0, 1)^2: a Latin hypercube (one sample in each of n rows and n columns).
std::vector<std::array<double, 2>> Stratified(int n, Rng& rng) {
  std::vector<int> perm(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) perm[size_t(i)] = i;
  for (int i = n - 1; i > 0; --i) std::swap(perm[size_t(i)], perm[size_t(rng.Next() % uint64_t(i + 1))]);
  std::vector<std::array<double, 2>> u(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) u[size_t(i)] = {(i + rng.Uniform()) / n, (perm[size_t(i)] + rng.Uniform()) / n};
  return u;
}

// An orthonormal frame (t, b, n) around a unit n (Duff et al. 2017, "Building an orthonormal basis,
// revisited").
void Frame(const Vec3& n, Vec3* t, Vec3* b) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1 / (sign + n.z()), c = n.x() * n.y() * a;
  *t = Vec3(1 + sign * n.x() * n.x() * a, sign * c, -sign * n.x());
  *b = Vec3(c, sign + n.y() * n.y() * a, -n.y());
}

// Key of a pair of local directions: slot, kind and the cell of (theta_h, theta_d, phi_d).
uint64_t BrdfKey(uint32_t slot, const Vec3& wi, const Vec3& wo, double step_rad, double fd, double fp) {
  const Vec3 h = (wi + wo).normalized();
  const double th = std::acos(std::clamp(h.z(), -1.0, 1.0)), ph = std::atan2(h.y(), h.x());
  // wi in the frame of h: rotate by -phi_h about z, then by -theta_h about y.
  const double cp = std::cos(ph), sp = std::sin(ph), ct = std::cos(th), st = std::sin(th);
  const double x1 = cp * wi.x() + sp * wi.y(), y1 = -sp * wi.x() + cp * wi.y(), z1 = wi.z();
  const double dx = ct * x1 - st * z1, dz = st * x1 + ct * z1, dy = y1;
  const double td = std::acos(std::clamp(dz, -1.0, 1.0));
  double pd = std::abs(std::atan2(dy, dx));  // [0, pi]: mirror symmetry
  if (pd > kPi / 2) pd = kPi - pd;           // phi_d and phi_d + pi alike (reciprocity)
  const uint64_t ih = uint64_t(th / step_rad), id = uint64_t(td / (fd * step_rad)),
                 ip = uint64_t(pd / (fp * step_rad));
  return (uint64_t(slot) << 49) | (ih << 32) | (id << 16) | ip;
}
uint64_t MirrorKey(uint32_t slot, const Vec3& wo, double step_rad) {
  const double to = std::acos(std::clamp(wo.z(), -1.0, 1.0));
  return (uint64_t(slot) << 49) | (uint64_t(1) << 48) | uint64_t(to / (step_rad / 4));
}

struct TmpSample {
  uint64_t key;
  std::array<float, kMaxLightChannels> w;
  float wi[3];
  float wo[3];
};
struct RowOut {
  std::vector<float> base;      // K per pixel
  std::vector<uint32_t> count;  // samples per pixel
  std::vector<TmpSample> samples;
  std::vector<SurfaceRecord> records;  // --sparkle
};

static_assert(sizeof(SurfaceRecord) == 88, "SurfaceRecord is written as it lies in memory: no padding");

// The glints' record of a painted hit (raymap.h). d_raw is the camera ray's unnormalised direction and
// d_dx, d_dy its change over one pixel; on the hit's tangent plane the hit moves by
// s (dD - (dD . n) / (D . n) D) for s = t / |D| (Igehy 1999, "Tracing ray differentials"; pbrt-v4's
// camera ray differentials). The ray passes (jx, jy) of a pixel from its centre; the footprint is the
// pixel's, centred where the centre's ray would meet the tangent plane.
SurfaceRecord MakeRecord(const Vec3& d_raw, const Vec3& d_dx, const Vec3& d_dy, double jx, double jy,
                         const Hit& hit, double unit_um) {
  SurfaceRecord r;
  const Vec3& n = hit.normal;
  const int a = LargestAxis(n);
  const int iu = (a + 1) % 3, iv = (a + 2) % 3;
  Vec3 eu = Vec3::Zero(), ev = Vec3::Zero();
  eu[iu] = 1;
  ev[iv] = 1;
  const Vec3 t = (eu - eu.dot(n) * n).normalized(), b = n.cross(t);
  r.u_um = hit.point[iu] * unit_um;
  r.v_um = hit.point[iv] * unit_um;
  const Vec3 d = d_raw.normalized();
  for (int i = 0; i < 3; ++i) {
    r.n[i] = float(n[i]);
    r.t[i] = float(t[i]);
  }
  r.wo[0] = float(-d.dot(t));
  r.wo[1] = float(-d.dot(b));
  r.wo[2] = float(std::max(-d.dot(n), 1e-9));
  const double s = hit.t / d_raw.norm(), dn = d_raw.dot(n);
  const auto edge = [&](const Vec3& dd, float out[2]) {
    const Vec3 dp = std::abs(dn) > 1e-12 ? Vec3(s * (dd - dd.dot(n) / dn * d_raw)) : Vec3(s * dd);
    out[0] = float(dp[iu] * unit_um);
    out[1] = float(dp[iv] * unit_um);
  };
  edge(d_dx, r.dx);
  edge(d_dy, r.dy);
  r.u_um -= jx * r.dx[0] + jy * r.dy[0];
  r.v_um -= jx * r.dx[1] + jy * r.dy[1];
  r.uv_per_area = float(std::abs(n[a]));
  r.flags = AxisFlags(a);
  return r;
}

void ToFloat3(const Vec3& v, float out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = static_cast<float>(v[i]);
}

// A record's projection axis, when it keeps one, is one of its normal's largest components: the tracer
// chose it so on the double normal, and rounding to float keeps the order of the components' sizes.
bool AxisConsistent(const SurfaceRecord& r) {
  const int a = RecordAxis(r);
  if (a < 0) return true;  // not kept (an older file): the glints take the largest component
  return std::abs(r.n[a]) >= std::abs(r.n[LargestAxis(r.n)]);
}

// A footprint the glints can afford: edges of at most kMaxFootprintEdgeUm, and not so thin that its
// bounding box (which the glints search) exceeds kMaxFootprintSkew times its area. A traced ray map's
// footprints reach the skew limit only at a silhouette seen within 0.006° of grazing.
bool FootprintBounded(const SurfaceRecord& r) {
  const double box = (std::abs(double(r.dx[0])) + std::abs(double(r.dy[0]))) *
                     (std::abs(double(r.dx[1])) + std::abs(double(r.dy[1])));
  const double area = std::abs(double(r.dx[0]) * r.dy[1] - double(r.dx[1]) * r.dy[0]);
  for (const float e : {r.dx[0], r.dx[1], r.dy[0], r.dy[1]})
    if (!(std::abs(e) <= kMaxFootprintEdgeUm)) return false;
  return box <= kMaxFootprintSkew * area;
}

struct Builder {
  const Scene& scene;
  const Environment& env;
  const Tracer& tracer;
  const RayMapOptions& opt;
  std::vector<uint32_t> slot_a, slot_b;  // per object
  Vec3 forward, right, upv;
  double tan_half, aspect, step_rad;
  int n_cos = 0, n_env = 0, n_sun = 0;
  double sun_cos_max = 1;

  struct Light {
    Vec3 dir;
    LightValues w;
  };

  void TraceRow(int y, RowOut* out) const {
    const Camera& cam = scene.camera;
    const size_t nk = env.channels();
    out->base.assign(size_t(cam.width) * nk, 0);
    out->count.assign(size_t(cam.width), 0);
    out->samples.clear();
    out->records.clear();
    std::vector<TmpSample> pixel;
    std::vector<Light> lights;
    for (int x = 0; x < cam.width; ++x) {
      Rng rng(opt.seed, uint64_t(y) * uint64_t(cam.width) + uint64_t(x));
      // The pixel's light numbers, shared by its camera samples (so that their samples merge).
      const auto u_cos = Stratified(n_cos, rng), u_env = Stratified(n_env, rng),
                 u_sun = Stratified(n_sun, rng);
      const auto u_cam = Stratified(cam.samples_per_pixel, rng);
      const double inv_spp = 1.0 / cam.samples_per_pixel;
      float* base = &out->base[size_t(x) * nk];
      pixel.clear();
      for (const auto& uc : u_cam) {
        const double px = (2 * (x + uc[0]) / cam.width - 1) * tan_half * aspect;
        const double py = (1 - 2 * (y + uc[1]) / cam.height) * tan_half;
        const Vec3 d_raw = forward + px * right + py * upv, d = d_raw.normalized();
        Hit hit;
        if (!tracer.Intersect(cam.position, d, std::numeric_limits<double>::infinity(), &hit)) {
          const LightValues l = env.Radiance(d);
          for (size_t c = 0; c < nk; ++c) base[c] += static_cast<float>(l[c] * inv_spp);
          continue;
        }
        const Object& ob = scene.objects[size_t(hit.object)];
        if (ob.material == Material::kBlack) continue;
        const Vec3 n = hit.normal;
        Vec3 t, b;
        Frame(n, &t, &b);
        const Vec3 origin = hit.point + n * (1e-7 * (1 + hit.point.norm()));
        lights.clear();
        const auto visible = [&](const Vec3& l) {
          return !tracer.Occluded(origin, l, std::numeric_limits<double>::infinity());
        };
        for (const auto& u : u_cos) {
          const double r = std::sqrt(u[0]), phi = 2 * kPi * u[1];
          const Vec3 l =
              t * (r * std::cos(phi)) + b * (r * std::sin(phi)) + n * std::sqrt(std::max(0.0, 1 - u[0]));
          if (l.dot(n) <= 1e-6 || !visible(l)) continue;
          const LightValues& c = env.constant();
          Light light{l, {}};
          for (size_t k = 0; k < nk; ++k) light.w[k] = kPi * c[k] / n_cos;
          lights.push_back(light);
        }
        for (const auto& u : u_env) {
          const Environment::Sample s = env.SampleResidual(u[0], u[1]);
          const double cos = s.dir.dot(n);
          if (cos <= 1e-6 || !(s.pdf > 0) || !visible(s.dir)) continue;
          const double k = cos / (s.pdf * n_env);
          Light light{s.dir, {}};
          for (size_t c = 0; c < nk; ++c) light.w[c] = s.residual[c] * k;
          lights.push_back(light);
        }
        if (n_sun > 0) {
          const SunSpec& sun = scene.light.sun;
          Vec3 st, sb;
          Frame(sun.direction, &st, &sb);
          for (const auto& u : u_sun) {
            const double ca = 1 - u[0] * (1 - sun_cos_max), sa = std::sqrt(std::max(0.0, 1 - ca * ca));
            const double phi = 2 * kPi * u[1];
            const Vec3 l =
                (st * (sa * std::cos(phi)) + sb * (sa * std::sin(phi)) + sun.direction * ca).normalized();
            const double cos = l.dot(n);
            if (cos <= 1e-6 || !visible(l)) continue;
            lights.push_back({l, env.White(sun.illuminance_lux * cos / n_sun)});
          }
        }
        if (ob.material == Material::kGrey) {
          for (const Light& l : lights)
            for (size_t c = 0; c < nk; ++c)
              base[c] += static_cast<float>(kGreyAlbedo / kPi * l.w[c] * inv_spp);
          continue;
        }
        const bool side_b = ob.shape == Shape::kSplitSphere && (hit.point - ob.center).dot(right) > 0;
        const uint32_t slot = side_b ? slot_b[size_t(hit.object)] : slot_a[size_t(hit.object)];
        const Vec3 wo(-d.dot(t), -d.dot(b), std::max(-d.dot(n), 1e-9));
        for (const Light& l : lights) {
          const Vec3 wi(l.dir.dot(t), l.dir.dot(b), l.dir.dot(n));
          TmpSample s{BrdfKey(slot, wi, wo, step_rad, opt.theta_d_factor, opt.phi_d_factor), {}, {}, {}};
          for (size_t c = 0; c < nk; ++c) s.w[c] = static_cast<float>(l.w[c] * inv_spp);
          ToFloat3(wi, s.wi);
          ToFloat3(wo, s.wo);
          pixel.push_back(s);
        }
        const Vec3 mirror = d - 2 * d.dot(n) * n;
        const bool mirror_open = visible(mirror);
        if (opt.sparkle) {
          SurfaceRecord r = MakeRecord(d_raw, right * (2 * tan_half * aspect / cam.width),
                                       upv * (-2 * tan_half / cam.height), uc[0] - 0.5, uc[1] - 0.5, hit,
                                       scene.unit_mm * 1000);
          // A footprint past the bounds the reader accepts (a silhouette seen at grazing) shows no flakes.
          if (!FootprintBounded(r)) r.dx[0] = r.dx[1] = r.dy[0] = r.dy[1] = 0;
          r.pixel = uint32_t(y) * uint32_t(cam.width) + uint32_t(x);
          r.slot = slot;
          r.weight = float(inv_spp);
          const SunSpec& sun = scene.light.sun;
          if (n_sun > 0 && sun.direction.dot(n) > 0 && visible(sun.direction)) r.flags |= kSunVisible;
          if (mirror_open) r.flags |= kMirrorOpen;
          out->records.push_back(r);
        }
        if (mirror_open) {
          const LightValues l = env.Radiance(mirror);
          TmpSample s{MirrorKey(slot, wo, step_rad), {}, {0, 0, 1}, {}};
          for (size_t c = 0; c < nk; ++c) s.w[c] = static_cast<float>(l[c] * inv_spp);
          ToFloat3(wo, s.wo);
          pixel.push_back(s);
        }
      }
      // Merge the pixel's samples of one cell (the first one's directions stand for them).
      std::stable_sort(pixel.begin(), pixel.end(),
                       [](const TmpSample& a, const TmpSample& b) { return a.key < b.key; });
      uint32_t count = 0;
      for (size_t i = 0; i < pixel.size(); ++i) {
        if (count > 0 && out->samples.back().key == pixel[i].key) {
          for (size_t c = 0; c < nk; ++c) out->samples.back().w[c] += pixel[i].w[c];
        } else {
          out->samples.push_back(pixel[i]);
          ++count;
        }
      }
      out->count[size_t(x)] = count;
    }
  }
};

}  // namespace

StatusOr<RayMap> BuildRayMap(const Scene& scene, const Environment& env, const Tracer& tracer,
                             const RayMapOptions& options) {
  if (!(options.resolution_deg >= 0.01 && options.resolution_deg <= 10))
    return Status::Error("resolution: " + std::to_string(options.resolution_deg) +
                         " is outside [0.01, 10] degrees");
  const Camera& cam = scene.camera;
  RayMap map;
  map.width = uint32_t(cam.width);
  map.height = uint32_t(cam.height);
  map.samples_per_pixel = uint32_t(cam.samples_per_pixel);
  map.light_samples = uint32_t(scene.light.samples);
  map.seed = options.seed;
  map.resolution_deg = options.resolution_deg;

  Builder b{scene, env, tracer, options, {}, {}, {}, {}, {}, 0, 0, Radians(options.resolution_deg)};
  std::map<std::pair<std::string, bool>, uint32_t> slot_of;
  auto slot = [&](const std::string& path, bool is_b) {
    auto [it, inserted] = slot_of.emplace(std::make_pair(path, is_b), uint32_t(map.slots.size()));
    if (inserted) map.slots.push_back({path, is_b});
    return it->second;
  };
  for (const Object& ob : scene.objects) {
    b.slot_a.push_back(ob.material == Material::kPaint ? slot(ob.paint, false) : 0);
    b.slot_b.push_back(ob.shape == Shape::kSplitSphere ? slot(ob.paint_b, true) : 0);
  }
  if (map.slots.size() > 255) return Status::Error("objects: more than 255 paints");
  b.forward = (cam.target - cam.position).normalized();
  b.right = b.forward.cross(cam.up.normalized()).normalized();
  b.upv = b.right.cross(b.forward);
  b.tan_half = std::tan(Radians(cam.fov_deg) / 2);
  b.aspect = double(cam.width) / cam.height;
  const int n = scene.light.samples;
  const bool has_constant = env.has_constant();
  b.n_cos = has_constant ? (env.has_residual() ? std::max(1, n / 4) : n) : 0;
  b.n_env = env.has_residual() ? n - b.n_cos : 0;
  if (b.n_env == 0 && env.has_residual()) b.n_env = 1;
  if (scene.light.sun.present && scene.light.sun.illuminance_lux > 0) {
    b.n_sun = std::max(1, n / 4);
    b.sun_cos_max = std::cos(Radians(scene.light.sun.angular_diameter_deg) / 2);
  }

  if (options.sparkle) {
    map.has_sparkle = true;
    SparkleData& sp = map.sparkle;
    sp.unit_mm = scene.unit_mm;
    sp.env_width = uint32_t(env.width());
    sp.env_height = uint32_t(env.height());
    sp.env_rotation_rad = env.rotation_rad();
    sp.env_texels = env.texels();
    if (b.n_sun > 0) {
      sp.sun = true;
      for (int i = 0; i < 3; ++i) sp.sun_dir[i] = scene.light.sun.direction.normalized()[i];
      sp.sun_cos_max = b.sun_cos_max;
      // The disc's solid angle 2 pi (1 - cos a) = 4 pi sin^2(a / 2): exact even for a disc so small that
      // its cosine rounds to 1.
      const double half = Radians(scene.light.sun.angular_diameter_deg) / 2, s2 = std::sin(half / 2);
      const LightValues l = env.White(scene.light.sun.illuminance_lux / (4 * kPi * s2 * s2));
      sp.sun_radiance.assign(l.begin(), l.begin() + long(env.channels()));
    }
  }
  const int threads = ThreadCount(options.threads);
  const size_t n_pixels = size_t(cam.width) * cam.height;
  map.light = env.basis();
  const size_t nk = env.channels();
  map.base.resize(n_pixels * nk);
  map.pixel_begin.reserve(n_pixels + 1);
  map.pixel_begin.push_back(0);
  std::unordered_map<uint64_t, uint32_t> entry_of;
  const int band = std::max(1, 4 * threads);
  std::vector<RowOut> rows(static_cast<size_t>(band));
  int next_report = 10;
  for (int y0 = 0; y0 < cam.height; y0 += band) {
    const int y1 = std::min(cam.height, y0 + band);
    std::atomic<int> next{y0};
    auto work = [&] {
      for (int y = next++; y < y1; y = next++) b.TraceRow(y, &rows[size_t(y - y0)]);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < threads; ++k) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
    for (int y = y0; y < y1; ++y) {
      const RowOut& row = rows[size_t(y - y0)];
      std::copy(row.base.begin(), row.base.end(), map.base.begin() + long(size_t(y) * cam.width * nk));
      size_t k = 0;
      map.sparkle.records.insert(map.sparkle.records.end(), row.records.begin(), row.records.end());
      for (int x = 0; x < cam.width; ++x) {
        for (uint32_t i = 0; i < row.count[size_t(x)]; ++i, ++k) {
          const TmpSample& s = row.samples[k];
          auto [it, inserted] = entry_of.emplace(s.key, uint32_t(map.entries.size()));
          if (inserted) {
            DirectionEntry e;
            e.slot = uint32_t(s.key >> 49);
            e.kind = (s.key >> 48) & 1 ? EntryKind::kMirror : EntryKind::kBrdf;
            std::memcpy(e.wi, s.wi, sizeof e.wi);
            std::memcpy(e.wo, s.wo, sizeof e.wo);
            map.entries.push_back(e);
          }
          map.sample_entry.push_back(it->second);
          map.sample_w.insert(map.sample_w.end(), s.w.begin(), s.w.begin() + long(nk));
        }
        map.pixel_begin.push_back(map.sample_entry.size());
      }
    }
    if (options.progress && 100 * y1 / cam.height >= next_report) {
      std::cerr << "raymap: traced " << 100 * y1 / cam.height << " % of " << cam.height << " rows\n";
      next_report = 100 * y1 / cam.height / 10 * 10 + 10;
    }
  }
  return map;
}

StatusOr<RayMap> TraceSceneFile(const std::string& scene_path, const RayMapOptions& options) {
  NACRE_ASSIGN_OR_RETURN(auto scene, LoadScene(scene_path));
  auto env = Environment::Create(scene.light);
  if (!env.ok()) return env.status().WithContext(scene_path + ": light.environment.file");
  auto tracer = Tracer::Create(scene);
  if (!tracer.ok()) return tracer.status().WithContext(scene_path);
  return BuildRayMap(scene, *env, *tracer, options);
}

namespace {

constexpr char kMagic[8] = {'N', 'A', 'C', 'R', 'E', 'R', 'A', 'Y'};
constexpr size_t kHeaderBytes = 32;

struct Writer {
  std::string out;
  template <typename T>
  void Put(const T& v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <typename T>
  void PutVector(const std::vector<T>& v) {
    Put(uint64_t(v.size()));
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
};

struct Reader {
  std::string_view in;
  size_t pos = 0;
  bool ok = true;
  template <typename T>
  T Get() {
    T v{};
    if (in.size() - pos < sizeof v) {
      ok = false;
      return v;
    }
    std::memcpy(&v, in.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  template <typename T>
  std::vector<T> GetVector() {
    const uint64_t n = Get<uint64_t>();
    if (!ok || n > (in.size() - pos) / sizeof(T)) {
      ok = false;
      return {};
    }
    std::vector<T> v(n);
    if (n > 0)
      std::memcpy(v.data(), in.data() + pos, n * sizeof(T));  // no null pointer to memcpy (raymap_fuzzer)
    pos += n * sizeof(T);
    return v;
  }
};

// The glints' data of a parsed ray map: sizes that match, finite numbers, unit vectors, records of
// existing pixels and slots in pixel order, footprints the glints can afford.
bool SparkleConsistent(const RayMap& map, size_t nk) {
  const SparkleData& sp = map.sparkle;
  const auto finite = [](std::initializer_list<double> v) {
    for (const double x : v)
      if (!std::isfinite(x)) return false;
    return true;
  };
  const auto unit = [](const float v[3]) {
    const double n2 = double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2];
    return std::isfinite(n2) && std::abs(n2 - 1) < 1e-3;
  };
  bool ok =
      sp.unit_mm >= 1e-3 && sp.unit_mm <= 1e7 && sp.env_width >= 1 && sp.env_height >= 1 &&
      sp.env_width <= 1u << 16 && sp.env_height <= 1u << 16 && std::isfinite(sp.env_rotation_rad) &&
      sp.env_texels.size() == size_t(sp.env_width) * sp.env_height * nk &&
      (!sp.sun || (sp.sun_radiance.size() == nk && finite({sp.sun_dir[0], sp.sun_dir[1], sp.sun_dir[2]}) &&
                   std::abs(sp.sun_dir[0] * sp.sun_dir[0] + sp.sun_dir[1] * sp.sun_dir[1] +
                            sp.sun_dir[2] * sp.sun_dir[2] - 1) < 1e-6 &&
                   sp.sun_cos_max > 0 && sp.sun_cos_max <= 1));
  for (const float v : sp.env_texels) ok = ok && std::isfinite(v);
  for (const float v : sp.sun_radiance) ok = ok && std::isfinite(v);
  const size_t n_pixels = size_t(map.width) * map.height;
  for (size_t i = 0; ok && i < sp.records.size(); ++i) {
    const SurfaceRecord& r = sp.records[i];
    ok = r.pixel < n_pixels && (i == 0 || r.pixel >= sp.records[i - 1].pixel) && r.slot < map.slots.size() &&
         finite({r.u_um, r.v_um, r.dx[0], r.dx[1], r.dy[0], r.dy[1], r.weight, r.uv_per_area}) && unit(r.n) &&
         unit(r.t) && unit(r.wo) && r.wo[2] > 0 && r.weight > 0 && r.weight <= 1 && r.uv_per_area > 0.5 &&
         r.uv_per_area <= 1.001f && std::abs(r.u_um) < 1e15 && std::abs(r.v_um) < 1e15 &&
         r.flags <= (kSunVisible | kMirrorOpen | kAxisBits) && AxisConsistent(r) && FootprintBounded(r);
  }
  return ok;
}

}  // namespace

std::string SerializeRayMap(const RayMap& map) {
  Writer w;
  w.Put(map.width);
  w.Put(map.height);
  w.Put(map.samples_per_pixel);
  w.Put(map.light_samples);
  w.Put(map.seed);
  w.Put(map.resolution_deg);
  w.Put(uint64_t(map.slots.size()));
  for (const PaintSlot& s : map.slots) {
    w.Put(uint8_t(s.is_b));
    w.PutVector(std::vector<char>(s.path.begin(), s.path.end()));
  }
  w.PutVector(map.entries);
  w.PutVector(map.light.nm);
  w.PutVector(map.light.spectra);
  w.Put(map.light.residual);
  w.PutVector(map.base);
  w.PutVector(map.pixel_begin);
  w.PutVector(map.sample_entry);
  w.PutVector(map.sample_w);
  w.Put(uint8_t(map.has_sparkle));
  if (map.has_sparkle) {
    const SparkleData& sp = map.sparkle;
    w.Put(sp.unit_mm);
    w.Put(sp.env_width);
    w.Put(sp.env_height);
    w.Put(sp.env_rotation_rad);
    w.PutVector(sp.env_texels);
    w.Put(uint8_t(sp.sun));
    for (const double c : sp.sun_dir) w.Put(c);
    w.Put(sp.sun_cos_max);
    w.PutVector(sp.sun_radiance);
    w.PutVector(sp.records);
  }
  std::string file(kMagic, sizeof kMagic);
  Writer h;
  h.Put(kRayMapVersion);
  h.Put(uint32_t(0));
  h.Put(uint64_t(w.out.size()));
  h.Put(Fnv1a64(w.out));
  return file + h.out + w.out;
}

StatusOr<RayMap> ParseRayMap(std::string_view bytes, const std::string& name) {
  const auto error = [&](const std::string& what) { return Status::Error(name + ": " + what); };
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    return error("not a Nacre ray map (no NACRERAY header); expected a file written by nacre raymap");
  if (bytes.size() < kHeaderBytes)
    return error("truncated: " + std::to_string(bytes.size()) + " bytes, less than the 32-byte header");
  Reader h{bytes.substr(sizeof kMagic)};
  const uint32_t version = h.Get<uint32_t>();
  h.Get<uint32_t>();
  const uint64_t size = h.Get<uint64_t>(), checksum = h.Get<uint64_t>();
  if (version != kRayMapVersion)
    return error("ray map version " + std::to_string(version) + "; this nacre reads version " +
                 std::to_string(kRayMapVersion) + " (rebuild it with nacre raymap)");
  const std::string_view payload = bytes.substr(kHeaderBytes);
  if (payload.size() != size)
    return error(payload.size() < size ? "truncated: " + std::to_string(payload.size()) +
                                             " bytes of data, the header announces " + std::to_string(size)
                                       : "corrupt: " + std::to_string(payload.size()) +
                                             " bytes of data, the header announces " + std::to_string(size));
  if (Fnv1a64(payload) != checksum) return error("corrupt: the checksum does not match the data");
  Reader r{payload};
  RayMap map;
  map.width = r.Get<uint32_t>();
  map.height = r.Get<uint32_t>();
  map.samples_per_pixel = r.Get<uint32_t>();
  map.light_samples = r.Get<uint32_t>();
  map.seed = r.Get<uint64_t>();
  map.resolution_deg = r.Get<double>();
  const uint64_t n_slots = r.Get<uint64_t>();
  if (!r.ok || n_slots > 255 || map.width < 1 || map.height < 1 || map.width > uint32_t(kMaxImageSide) ||
      map.height > uint32_t(kMaxImageSide))
    return error("corrupt: bad sizes in the data");
  for (uint64_t i = 0; i < n_slots && r.ok; ++i) {
    PaintSlot s;
    s.is_b = r.Get<uint8_t>() != 0;
    const auto path = r.GetVector<char>();
    s.path.assign(path.begin(), path.end());
    map.slots.push_back(s);
  }
  map.entries = r.GetVector<DirectionEntry>();
  map.light.nm = r.GetVector<double>();
  map.light.spectra = r.GetVector<double>();
  map.light.residual = r.Get<double>();
  map.base = r.GetVector<float>();
  map.pixel_begin = r.GetVector<uint64_t>();
  map.sample_entry = r.GetVector<uint32_t>();
  map.sample_w = r.GetVector<float>();
  map.has_sparkle = r.Get<uint8_t>() != 0;
  if (map.has_sparkle) {
    SparkleData& sp = map.sparkle;
    sp.unit_mm = r.Get<double>();
    sp.env_width = r.Get<uint32_t>();
    sp.env_height = r.Get<uint32_t>();
    sp.env_rotation_rad = r.Get<double>();
    sp.env_texels = r.GetVector<float>();
    sp.sun = r.Get<uint8_t>() != 0;
    for (double& c : sp.sun_dir) c = r.Get<double>();
    sp.sun_cos_max = r.Get<double>();
    sp.sun_radiance = r.GetVector<float>();
    sp.records = r.GetVector<SurfaceRecord>();
  }
  const size_t n_pixels = size_t(map.width) * map.height;
  // The basis: RGB (no spectra), or 1 to kMaxLightChannels finite spectra at at least 2 increasing
  // wavelengths.
  const LightBasis& lb = map.light;
  bool consistent = r.ok && (lb.rgb() ? lb.nm.empty()
                                      : lb.nm.size() >= 2 && lb.spectra.size() % lb.nm.size() == 0 &&
                                            lb.channels() <= kMaxLightChannels);
  for (size_t i = 0; consistent && i < lb.nm.size(); ++i)
    consistent = std::isfinite(lb.nm[i]) && (i == 0 || lb.nm[i] > lb.nm[i - 1]);
  for (const double v : lb.spectra) consistent = consistent && std::isfinite(v);
  const size_t nk = consistent ? lb.channels() : 0;
  consistent = consistent && std::isfinite(lb.residual) && r.pos == payload.size() &&
               map.base.size() == nk * n_pixels && map.pixel_begin.size() == n_pixels + 1 &&
               map.pixel_begin.front() == 0 && map.pixel_begin.back() == map.sample_entry.size() &&
               map.sample_w.size() == nk * map.sample_entry.size();
  for (size_t i = 0; consistent && i < n_pixels; ++i)
    consistent = map.pixel_begin[i] <= map.pixel_begin[i + 1];
  // Directions the models can take (finite, in the upper hemisphere) and finite weights: a file whose
  // checksum was made to match bad data must not reach a model with them.
  const auto upper = [](const float w[3]) {
    return std::isfinite(w[0]) && std::isfinite(w[1]) && std::isfinite(w[2]) && w[2] > 0;
  };
  for (const DirectionEntry& e : map.entries)
    consistent = consistent && e.slot < map.slots.size() &&
                 (e.kind == EntryKind::kMirror || (e.kind == EntryKind::kBrdf && upper(e.wi))) && upper(e.wo);
  for (const uint32_t e : map.sample_entry) consistent = consistent && e < map.entries.size();
  for (const float w : map.sample_w) consistent = consistent && std::isfinite(w);
  for (const float b : map.base) consistent = consistent && std::isfinite(b);
  if (consistent && map.has_sparkle) consistent = SparkleConsistent(map, nk);
  if (!consistent) return error("corrupt: the data is inconsistent");
  return map;
}

Status WriteRayMap(const RayMap& map, const std::string& path) {
  return WriteWholeFile(path, SerializeRayMap(map));
}

StatusOr<RayMap> ReadRayMap(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(auto bytes, ReadTextFile(path));
  return ParseRayMap(bytes, path);
}

}  // namespace nacre::render
