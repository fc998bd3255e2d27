// The ray map (docs/render.md): a scene traced once. Per pixel, the light reaching the painted surfaces it
// sees, as a list of (direction entry, light weight) pairs, and the light that needs no paint (the background
// and unpainted objects) as one light value. A light value is K coefficients over the environment's K basis
// spectra, which the ray map holds (render/light_spectra.h; RGB for an RGB environment, K = 3). A direction
// entry is one paint and one pair of directions in the local frame of the surface (z the normal,
// docs/conventions.md), or one mirror-reflection direction of a painted surface; reshading a ray map with a
// new paint evaluates the paint at its entries only, then sums.
//
// Entries are merged on a grid of Rusinkiewicz's (1998) half/difference angles (theta_h, theta_d, phi_d)
// with steps (r, 2 r, 4 r), r = resolution_deg: two light samples whose directions fall in one cell of the
// same paint share an entry, whose directions are those of the first sample (in pixel order) in the cell.
// phi_d is folded into [0°, 90°] (isotropy, reciprocity and the paints' mirror symmetry). Mirror entries
// are merged on theta_o with the step r / 4.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"
#include "render/environment.h"
#include "render/scene.h"
#include "render/tracer.h"

namespace nacre::render {

// 3: the glints' records (--sparkle); 2: the light's basis and K numbers a light value (1: RGB only).
inline constexpr uint32_t kRayMapVersion = 3;

struct RayMapOptions {
  double resolution_deg = 0.5;
  // The steps in theta_d and phi_d as multiples of resolution_deg (measured against others in
  // docs/benchmarks/render.md; bench_render --factors).
  double theta_d_factor = 2, phi_d_factor = 4;
  uint64_t seed = 1;
  int threads = 0;  // 0: all hardware threads
  bool progress = false;
  // Also keep what the glints need (SparkleData): nacre raymap --sparkle.
  bool sparkle = false;
};

struct PaintSlot {
  std::string path;
  bool is_b = false;  // the right half of a split sphere
  bool operator==(const PaintSlot&) const = default;
};

enum class EntryKind : uint32_t { kBrdf = 0, kMirror = 1 };

struct DirectionEntry {
  uint32_t slot = 0;
  EntryKind kind = EntryKind::kBrdf;
  float wi[3] = {0, 0, 1};  // toward the light (kMirror: unused)
  float wo[3] = {0, 0, 1};  // toward the camera
  bool operator==(const DirectionEntry&) const = default;
};

// One camera ray's painted hit, as the glints see it (render/glints.h). The flakes live in a plane of
// surface coordinates (u, v): the hit's world coordinates on the two axes other than the one its normal
// is closest to (a triplanar projection, in µm), so that they stay where they are when the camera moves.
struct SurfaceRecord {
  double u_um = 0, v_um = 0;
  uint32_t pixel = 0, slot = 0;
  float n[3] = {0, 0, 1};   // world normal: the flakes' z
  float t[3] = {1, 0, 0};   // world tangent: the flakes' x, the u axis on the surface (y = n x t)
  float wo[3] = {0, 0, 1};  // toward the camera in (t, n x t, n)
  // The pixel's footprint in (u, v), µm: its two edges (the hit's change over one pixel in x and y, ray
  // differentials on the tangent plane).
  float dx[2] = {0, 0}, dy[2] = {0, 0};
  float uv_per_area = 1;  // (u, v) area per surface area: |n . the projection axis|
  float weight = 1;       // 1 / the pixel's camera samples
  uint32_t flags = 0;     // kSunVisible, kMirrorOpen, the projection axis (kAxisBits)
  bool operator==(const SurfaceRecord&) const = default;
};
inline constexpr uint32_t kSunVisible = 1, kMirrorOpen = 2;
// Bits 2 and 3 of flags: the projection axis (0 x, 1 y, 2 z) plus 1, as the tracer chose it from the hit's
// double normal, so that the glints project on the same axis at a tie (a 45° face), where the float
// normal n may pick another. 0: not kept (a version-3 file traced before the axis was; the glints then take
// n's largest component). The reader refuses an axis that is not one of n's largest components.
// The projection axis of a normal n (Eigen's vector or float[3]): the index of its component largest in
// magnitude, the first at a tie. A hit projects along it onto the plane of the other two.
template <typename V>
int LargestAxis(const V& n) {
  int a = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(n[i]) > std::abs(n[a])) a = i;
  return a;
}
inline constexpr uint32_t kAxisShift = 2, kAxisBits = 3u << kAxisShift;
inline constexpr uint32_t AxisFlags(int axis) { return static_cast<uint32_t>(axis + 1) << kAxisShift; }
// The record's projection axis (0, 1, 2), or -1 when the record does not keep it.
inline constexpr int RecordAxis(const SurfaceRecord& r) {
  return static_cast<int>((r.flags & kAxisBits) >> kAxisShift) - 1;
}
// The footprints a ray map may hold (the reader refuses others; the tracer gives a record past them a
// footprint of no area, which shows no flakes): edges up to 1 km, a bounding box up to 1e4 x the area.
inline constexpr double kMaxFootprintEdgeUm = 1e9, kMaxFootprintSkew = 1e4;

// What the flakes reflect: the environment as traced (K numbers a texel) and the sun's disc.
struct SparkleData {
  double unit_mm = 1000;  // the scene's
  uint32_t env_width = 0, env_height = 0;
  double env_rotation_rad = 0;
  std::vector<float> env_texels;  // K per texel
  bool sun = false;
  double sun_dir[3] = {0, 1, 0};       // world, unit, toward the sun
  double sun_cos_max = 1;              // cosine of the disc's angular radius
  std::vector<float> sun_radiance;     // K numbers: the disc's radiance (illuminance / solid angle)
  std::vector<SurfaceRecord> records;  // in pixel order
  bool operator==(const SparkleData&) const = default;
};

struct RayMap {
  uint32_t width = 0, height = 0;
  uint32_t samples_per_pixel = 1, light_samples = 0;
  uint64_t seed = 1;
  double resolution_deg = 0.5;
  std::vector<PaintSlot> slots;
  std::vector<DirectionEntry> entries;
  LightBasis light;                   // what the light values mean; K = light.channels()
  std::vector<float> base;            // K per pixel, rows from the top
  std::vector<uint64_t> pixel_begin;  // width * height + 1 offsets into the samples
  // Per light sample: its entry, and K numbers: radiance x cos(theta_i) / pdf / count, already divided by
  // the pixel's camera samples (cd/m^2 x sr, as D65-relative light); kMirror: the mirrored radiance (cd/m^2)
  // over the camera samples.
  std::vector<uint32_t> sample_entry;
  std::vector<float> sample_w;
  bool has_sparkle = false;  // traced with RayMapOptions::sparkle
  SparkleData sparkle;
  bool operator==(const RayMap&) const = default;
};

// Traces the scene. Deterministic for a seed, whatever the number of threads.
StatusOr<RayMap> BuildRayMap(const Scene& scene, const Environment& env, const Tracer& tracer,
                             const RayMapOptions& options);

// LoadScene, the environment, the meshes and BuildRayMap: a scene file traced.
StatusOr<RayMap> TraceSceneFile(const std::string& scene_path, const RayMapOptions& options);

// The file: "NACRERAY", version (uint32), 0 (uint32), payload size and its FNV-1a 64 checksum (uint64
// each), then the payload (little-endian, as written by this machine): sizes, slots, entries, the light's
// basis (wavelengths, spectra, residual), base, pixel offsets, sample entries and weights, then a byte
// that says whether the glints' data follows (unit, environment texels, sun, surface records).
std::string SerializeRayMap(const RayMap& map);
// `name` prefixes the messages: a bad magic, another version, a truncated or corrupt payload.
StatusOr<RayMap> ParseRayMap(std::string_view bytes, const std::string& name);
Status WriteRayMap(const RayMap& map, const std::string& path);
StatusOr<RayMap> ReadRayMap(const std::string& path);

}  // namespace nacre::render
