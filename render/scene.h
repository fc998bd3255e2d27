// The scene of a rendering: a "nacre.scene/1" JSON document (docs/render.md). ParseScene() validates it
// like a paint (unknown fields are errors; each message names the JSON path and the expected range) and
// resolves every file path against the scene file's folder; it opens no file itself.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"

namespace nacre::render {

using Vec3 = Eigen::Vector3d;

// Largest accepted camera width and height, samples and total light samples (so that every size is
// refused before anything is allocated).
inline constexpr int kMaxImageSide = 16384;
inline constexpr int kMaxSamplesPerPixel = 256;
inline constexpr int kMaxLightSamples = 1024;
inline constexpr double kMaxRayMapSamples = 1u << 28;  // 4 GiB of light samples at 16 bytes

struct Camera {
  Vec3 position{0, 0.6, 4};
  Vec3 target{0, 0, 0};
  Vec3 up{0, 1, 0};
  double fov_deg = 30;  // vertical
  int width = 640;
  int height = 480;
  int samples_per_pixel = 1;
};

enum class Builtin { kNone, kBooth, kSky, kUniform };

struct EnvironmentSpec {
  Builtin builtin = Builtin::kUniform;  // kNone: `file`
  double radiance = 1;                  // kUniform, cd/m^2
  std::string file;                     // OpenEXR latitude-longitude, resolved
  double scale = 1;
  double rotation_deg = 0;  // about the world's up axis (+y)
};

struct SunSpec {
  bool present = false;
  Vec3 direction{0.3, 0.8, 0.5};  // unit, toward the sun
  double angular_diameter_deg = 0.53;
  double illuminance_lux = 1e5;
};

struct LightSpec {
  EnvironmentSpec environment;
  SunSpec sun;
  int samples = 16;  // light directions per hit
};

enum class Shape { kSphere, kSplitSphere, kPanel, kMesh };
enum class Material { kPaint, kGrey, kBlack };
// The diffuse reflectance of the grey material.
inline constexpr double kGreyAlbedo = 0.5;

struct Object {
  Shape shape = Shape::kSphere;
  Vec3 center{0, 0, 0};
  double radius = 1;
  Vec3 normal{0, 1, 0};  // panel, unit
  double size[2] = {1, 1};
  std::string file;  // mesh, resolved
  Material material = Material::kPaint;
  std::string paint;    // resolved
  std::string paint_b;  // split_sphere: the right half as the camera sees it
};

struct Scene {
  // Millimetres per scene length unit: only the glints (nacre render --sparkle) need an absolute size,
  // to know how many flakes a pixel's footprint holds. 1000: the scene is in metres.
  double unit_mm = 1000;
  Camera camera;
  LightSpec light;
  std::vector<Object> objects;
};

// `base_dir`: the folder the document's relative paths are relative to.
StatusOr<Scene> ParseScene(std::string_view json_text, const std::string& base_dir);
// Reads and parses a file; errors start with its name.
StatusOr<Scene> LoadScene(const std::string& path);

}  // namespace nacre::render
