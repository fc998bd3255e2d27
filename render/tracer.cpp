#include "render/tracer.h"

#include <tiny_obj_loader.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

namespace nacre::render {
namespace {

struct Box {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void Grow(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void Grow(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  // Whether the ray enters the box before t_max (inv: 1 / dir per component).
  bool Hit(const Vec3& o, const Vec3& inv, double t_max) const {
    double t0 = 0, t1 = t_max;
    for (int a = 0; a < 3; ++a) {
      double n = (lo[a] - o[a]) * inv[a], f = (hi[a] - o[a]) * inv[a];
      if (n > f) std::swap(n, f);
      t0 = std::max(t0, n);
      t1 = std::min(t1, f);
      if (t0 > t1) return false;
    }
    return true;
  }
};

// A bounding-volume hierarchy over one mesh's triangles: median split of the centroids along the box's
// longest axis, up to 4 triangles a leaf.
struct Bvh {
  struct Node {
    Box box;
    int first = 0;  // leaf: first triangle in `order`; inner: index of the left child (right = left + 1)
    int count = 0;  // triangles in a leaf, 0 for an inner node
  };
  std::vector<Node> nodes;
  std::vector<int> order;
  const TriangleMesh* mesh = nullptr;

  Vec3 V(int tri, int k) const { return mesh->vertices[size_t(mesh->triangles[size_t(tri)][size_t(k)])]; }

  void Build(const TriangleMesh& m) {
    mesh = &m;
    order.resize(m.triangles.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<Vec3> centroid(m.triangles.size());
    for (size_t t = 0; t < m.triangles.size(); ++t)
      centroid[t] = (V(int(t), 0) + V(int(t), 1) + V(int(t), 2)) / 3;
    nodes.clear();
    nodes.reserve(2 * m.triangles.size() / 4 + 2);
    nodes.push_back({});
    struct Task {
      int node, begin, end;
    };
    std::vector<Task> stack{{0, 0, int(order.size())}};
    while (!stack.empty()) {
      const Task task = stack.back();
      stack.pop_back();
      Box box, cbox;
      for (int i = task.begin; i < task.end; ++i) {
        for (int k = 0; k < 3; ++k) box.Grow(V(order[size_t(i)], k));
        cbox.Grow(centroid[size_t(order[size_t(i)])]);
      }
      nodes[size_t(task.node)].box = box;
      const int n = task.end - task.begin;
      const Vec3 extent = cbox.hi - cbox.lo;
      int axis = 0;
      extent.maxCoeff(&axis);
      if (n <= 4 || !(extent[axis] > 0)) {
        nodes[size_t(task.node)].first = task.begin;
        nodes[size_t(task.node)].count = n;
        continue;
      }
      const int mid = task.begin + n / 2;
      std::nth_element(order.begin() + task.begin, order.begin() + mid, order.begin() + task.end,
                       [&](int a, int b) { return centroid[size_t(a)][axis] < centroid[size_t(b)][axis]; });
      const int left = int(nodes.size());
      nodes.push_back({});
      nodes.push_back({});
      nodes[size_t(task.node)].first = left;
      nodes[size_t(task.node)].count = 0;
      stack.push_back({left, task.begin, mid});
      stack.push_back({left + 1, mid, task.end});
    }
  }

  // Möller & Trumbore (1997), "Fast, minimum storage ray/triangle intersection".
  bool Triangle(int tri, const Vec3& o, const Vec3& d, double t_max, double* t_out) const {
    const Vec3 a = V(tri, 0), e1 = V(tri, 1) - a, e2 = V(tri, 2) - a;
    const Vec3 p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-300) return false;
    const double inv = 1 / det;
    const Vec3 s = o - a;
    const double u = s.dot(p) * inv;
    if (u < 0 || u > 1) return false;
    const Vec3 q = s.cross(e1);
    const double v = d.dot(q) * inv;
    if (v < 0 || u + v > 1) return false;
    const double t = e2.dot(q) * inv;
    if (!(t > 1e-9 && t < t_max)) return false;
    *t_out = t;
    return true;
  }

  // Nearest hit (any hit when `any`): its t and triangle.
  bool Trace(const Vec3& o, const Vec3& d, double t_max, bool any, double* t_hit, int* tri_hit) const {
    const Vec3 inv(1 / d.x(), 1 / d.y(), 1 / d.z());
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    bool found = false;
    while (top > 0) {
      const Node& node = nodes[size_t(stack[--top])];
      if (!node.box.Hit(o, inv, t_max)) continue;
      if (node.count > 0) {
        for (int i = node.first; i < node.first + node.count; ++i) {
          double t;
          if (Triangle(order[size_t(i)], o, d, t_max, &t)) {
            t_max = t;
            *t_hit = t;
            *tri_hit = order[size_t(i)];
            found = true;
            if (any) return true;
          }
        }
      } else if (top + 2 <= 128) {
        stack[top++] = node.first;
        stack[top++] = node.first + 1;
      }
    }
    return found;
  }
};

}  // namespace

struct Tracer::Impl {
  const Scene* scene = nullptr;
  std::vector<Object> objects;
  std::vector<Vec3> panel_u, panel_v;  // per object: the panel's in-plane axes (unit)
  std::vector<std::unique_ptr<TriangleMesh>> meshes;
  std::vector<Bvh> bvh;  // per object (empty for other shapes)

  bool IntersectObject(size_t k, const Vec3& o, const Vec3& d, double t_max, bool any, Hit* hit) const {
    const Object& ob = objects[k];
    if (ob.shape == Shape::kSphere || ob.shape == Shape::kSplitSphere) {
      const Vec3 oc = o - ob.center;
      const double b = oc.dot(d), c = oc.squaredNorm() - ob.radius * ob.radius;
      const double disc = b * b - c;
      if (disc < 0) return false;
      const double sq = std::sqrt(disc);
      double t = -b - sq;
      if (!(t > 1e-9 * ob.radius)) t = -b + sq;
      if (!(t > 1e-9 * ob.radius && t < t_max)) return false;
      hit->t = t;
      hit->point = o + t * d;
      hit->normal = (hit->point - ob.center) / ob.radius;
    } else if (ob.shape == Shape::kPanel) {
      const double dn = d.dot(ob.normal);
      if (std::abs(dn) < 1e-12) return false;
      const double t = (ob.center - o).dot(ob.normal) / dn;
      if (!(t > 1e-9 && t < t_max)) return false;
      const Vec3 p = o + t * d, r = p - ob.center;
      if (std::abs(r.dot(panel_u[k])) > ob.size[0] / 2 || std::abs(r.dot(panel_v[k])) > ob.size[1] / 2)
        return false;
      hit->t = t;
      hit->point = p;
      hit->normal = ob.normal;
    } else {
      double t;
      int tri;
      if (!bvh[k].Trace(o, d, t_max, any, &t, &tri)) return false;
      const Bvh& b = bvh[k];
      hit->t = t;
      hit->point = o + t * d;
      hit->normal = (b.V(tri, 1) - b.V(tri, 0)).cross(b.V(tri, 2) - b.V(tri, 0)).normalized();
    }
    if (hit->normal.dot(d) > 0) hit->normal = -hit->normal;
    hit->object = int(k);
    return true;
  }
};

Tracer::Tracer() : impl_(std::make_unique<Impl>()) {}
Tracer::Tracer(Tracer&&) noexcept = default;
Tracer& Tracer::operator=(Tracer&&) noexcept = default;
Tracer::~Tracer() = default;

StatusOr<TriangleMesh> LoadObj(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return Status::Error(path + ": is a directory; expected a file");
  if (!std::filesystem::exists(path, ec)) return Status::Error(path + ": cannot open the file");
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = std::filesystem::path(path).parent_path().string();
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config)) {
    std::string what = reader.Error();
    std::replace(what.begin(), what.end(), '\n', ' ');
    while (!what.empty() && what.back() == ' ') what.pop_back();
    return Status::Error(path + ": cannot read the OBJ file: " + what);
  }
  TriangleMesh mesh;
  const auto& v = reader.GetAttrib().vertices;
  const int nv = int(v.size() / 3);
  mesh.vertices.reserve(size_t(nv));
  for (int i = 0; i < nv; ++i) {
    const Vec3 p(v[size_t(3 * i)], v[size_t(3 * i + 1)], v[size_t(3 * i + 2)]);
    if (!p.allFinite()) return Status::Error(path + ": vertex " + std::to_string(i + 1) + " is not finite");
    mesh.vertices.push_back(p);
  }
  size_t face = 0;
  for (const auto& shape : reader.GetShapes()) {
    size_t offset = 0;
    for (const unsigned char fv : shape.mesh.num_face_vertices) {
      ++face;
      if (fv != 3)
        return Status::Error(path + ": face " + std::to_string(face) +
                             " is not a triangle after triangulation");
      std::array<int, 3> tri{};
      for (size_t k = 0; k < 3; ++k) {
        const int idx = shape.mesh.indices[offset + k].vertex_index;
        if (idx < 0 || idx >= nv)
          return Status::Error(path + ": face " + std::to_string(face) + " uses vertex " +
                               std::to_string(idx + 1) + "; expected an index in [1, " + std::to_string(nv) +
                               "]");
        tri[k] = idx;
      }
      offset += 3;
      mesh.triangles.push_back(tri);
    }
  }
  if (mesh.triangles.empty()) return Status::Error(path + ": no faces; expected a triangle mesh");
  return mesh;
}

StatusOr<Tracer> Tracer::Create(const Scene& scene) {
  Tracer tracer;
  Impl& m = *tracer.impl_;
  m.objects = scene.objects;
  m.panel_u.resize(scene.objects.size());
  m.panel_v.resize(scene.objects.size());
  m.meshes.resize(scene.objects.size());
  m.bvh.resize(scene.objects.size());
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const Object& ob = scene.objects[k];
    if (ob.shape == Shape::kPanel) {
      // In-plane axes: size[0] along the projection of world x (or z, for a panel facing x), size[1] across.
      const Vec3 ref = std::abs(ob.normal.x()) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 0, 1);
      m.panel_u[k] = (ref - ref.dot(ob.normal) * ob.normal).normalized();
      m.panel_v[k] = ob.normal.cross(m.panel_u[k]);
    } else if (ob.shape == Shape::kMesh) {
      auto mesh = LoadObj(ob.file);
      if (!mesh.ok()) return mesh.status().WithContext("objects[" + std::to_string(k) + "].file");
      m.meshes[k] = std::make_unique<TriangleMesh>(std::move(mesh).value());
      m.bvh[k].Build(*m.meshes[k]);
    }
  }
  return tracer;
}

bool Tracer::Intersect(const Vec3& origin, const Vec3& dir, double t_max, Hit* hit) const {
  bool found = false;
  Hit h;
  for (size_t k = 0; k < impl_->objects.size(); ++k) {
    if (impl_->IntersectObject(k, origin, dir, t_max, false, &h)) {
      t_max = h.t;
      *hit = h;
      found = true;
    }
  }
  return found;
}

bool Tracer::Occluded(const Vec3& origin, const Vec3& dir, double t_max) const {
  Hit h;
  for (size_t k = 0; k < impl_->objects.size(); ++k)
    if (impl_->IntersectObject(k, origin, dir, t_max, true, &h)) return true;
  return false;
}

size_t Tracer::triangle_count() const {
  size_t n = 0;
  for (const auto& mesh : impl_->meshes)
    if (mesh) n += mesh->triangles.size();
  return n;
}

}  // namespace nacre::render
