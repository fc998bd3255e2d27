// Ray intersection with a scene's objects: spheres (a split sphere is one sphere here), rectangular panels
// and triangle meshes (Wavefront OBJ, through tinyobjloader) in a bounding-volume hierarchy.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "base/status.h"
#include "render/scene.h"

namespace nacre::render {

struct Hit {
  double t = 0;
  int object = -1;
  Vec3 point;
  Vec3 normal;  // unit, facing the ray's origin
};

class Tracer {
 public:
  // Loads every mesh of the scene; errors name the file and what is wrong in it.
  static StatusOr<Tracer> Create(const Scene& scene);
  Tracer(Tracer&&) noexcept;
  Tracer& operator=(Tracer&&) noexcept;
  ~Tracer();

  // The nearest hit along origin + t dir (dir unit) with t in (0, t_max).
  bool Intersect(const Vec3& origin, const Vec3& dir, double t_max, Hit* hit) const;
  // Whether anything lies along the ray before t_max.
  bool Occluded(const Vec3& origin, const Vec3& dir, double t_max) const;
  size_t triangle_count() const;

  struct Impl;

 private:
  Tracer();
  std::unique_ptr<Impl> impl_;
};

// A mesh's triangles, read from a Wavefront OBJ file (polygons triangulated): vertex positions and
// three vertex indices per triangle, every index checked against the vertex count.
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};
StatusOr<TriangleMesh> LoadObj(const std::string& path);

}  // namespace nacre::render
