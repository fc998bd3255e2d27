#include "render/scene.h"

#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/text_file.h"

namespace nacre::render {
namespace {

using json = nlohmann::json;

// Thrown inside this file only; ParseScene turns it into a Status.
struct SceneError {
  std::string message;
};
[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw SceneError{(path.empty() ? std::string("(document)") : path) + ": " + what};
}

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string TypeName(const json& v) {
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

std::string Show(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

// v must be an object whose keys are all in `known`.
const json& CheckFields(const json& v, const std::string& path, std::initializer_list<const char*> known) {
  if (!v.is_object()) Fail(path, "expected an object, got " + TypeName(v));
  for (const auto& [k, child] : v.items()) {
    bool ok = false;
    std::string list;
    for (const char* n : known) {
      ok = ok || k == n;
      list += (list.empty() ? "" : ", ") + std::string(n);
    }
    if (!ok) Fail(Join(path, k), "unknown field; expected one of: " + list);
  }
  return v;
}

struct Range {
  double lo, hi;
  bool lo_open = false, hi_open = false;
  std::string Text() const {
    return (lo_open ? "(" : "[") + Show(lo) + ", " + Show(hi) + (hi_open ? ")" : "]");
  }
  bool Contains(double x) const {
    return std::isfinite(x) && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
};

double Number(const json& obj, const std::string& path, const char* key, Range r, double fallback,
              bool required = false) {
  const std::string p = Join(path, key);
  if (!obj.contains(key)) {
    if (required) Fail(p, "missing; expected a number in " + r.Text());
    return fallback;
  }
  const json& v = obj[key];
  if (!v.is_number()) Fail(p, "expected a number in " + r.Text() + ", got " + TypeName(v));
  const double x = v.get<double>();
  if (!r.Contains(x)) Fail(p, Show(x) + " is outside " + r.Text());
  return x;
}

int Integer(const json& obj, const std::string& path, const char* key, int lo, int hi, int fallback) {
  const double x = Number(obj, path, key, {double(lo), double(hi)}, fallback);
  if (x != std::floor(x))
    Fail(Join(path, key), Show(x) + " is not an integer in [" + Show(lo) + ", " + Show(hi) + "]");
  return static_cast<int>(x);
}

Vec3 Vector(const json& obj, const std::string& path, const char* key, const Vec3& fallback, bool required,
            bool nonzero) {
  const std::string p = Join(path, key);
  const char* what = nonzero ? "an array of 3 finite numbers, not all 0" : "an array of 3 finite numbers";
  if (!obj.contains(key)) {
    if (required) Fail(p, std::string("missing; expected ") + what);
    return fallback;
  }
  const json& v = obj[key];
  if (!v.is_array() || v.size() != 3) Fail(p, std::string("expected ") + what + ", got " + TypeName(v));
  Vec3 out;
  for (int i = 0; i < 3; ++i) {
    const json& c = v[static_cast<size_t>(i)];
    if (!c.is_number() || !std::isfinite(c.get<double>()))
      Fail(p + "[" + std::to_string(i) + "]", "expected a finite number, got " + TypeName(c));
    out[i] = c.get<double>();
  }
  if (nonzero && !(out.norm() > 0)) Fail(p, std::string("expected ") + what);
  return out;
}

std::string String(const json& obj, const std::string& path, const char* key, bool required) {
  const std::string p = Join(path, key);
  if (!obj.contains(key)) {
    if (required) Fail(p, "missing; expected a non-empty string");
    return "";
  }
  const json& v = obj[key];
  if (!v.is_string() || v.get<std::string>().empty())
    Fail(p, "expected a non-empty string, got " + TypeName(v));
  return v.get<std::string>();
}

std::string OneOf(const json& obj, const std::string& path, const char* key,
                  std::initializer_list<const char*> options, const char* fallback) {
  std::string list;
  for (const char* o : options) list += (list.empty() ? "" : ", ") + std::string(o);
  if (!obj.contains(key)) {
    if (fallback == nullptr) Fail(Join(path, key), "missing; expected one of: " + list);
    return fallback;
  }
  const json& v = obj[key];
  if (v.is_string())
    for (const char* o : options)
      if (v.get<std::string>() == o) return o;
  Fail(Join(path, key), (v.is_string() ? "'" + v.get<std::string>() + "'" : TypeName(v)) +
                            " is not one of the expected " + list);
}

std::string Resolve(const std::string& base_dir, const std::string& file) {
  const std::filesystem::path p(file);
  return p.is_absolute() || base_dir.empty() ? file : (std::filesystem::path(base_dir) / p).string();
}

Camera ParseCamera(const json& v) {
  const std::string path = "camera";
  CheckFields(v, path, {"position", "target", "up", "fov_deg", "width", "height", "samples_per_pixel"});
  Camera c;
  c.position = Vector(v, path, "position", c.position, false, false);
  c.target = Vector(v, path, "target", c.target, false, false);
  c.up = Vector(v, path, "up", c.up, false, true);
  c.fov_deg = Number(v, path, "fov_deg", {0, 170, true, false}, c.fov_deg);
  c.width = Integer(v, path, "width", 1, kMaxImageSide, c.width);
  c.height = Integer(v, path, "height", 1, kMaxImageSide, c.height);
  c.samples_per_pixel = Integer(v, path, "samples_per_pixel", 1, kMaxSamplesPerPixel, c.samples_per_pixel);
  const Vec3 forward = c.target - c.position;
  if (!(forward.norm() > 0)) Fail(path + ".target", "equals camera.position; expected another point");
  if (!(forward.normalized().cross(c.up.normalized()).norm() > 1e-6))
    Fail(path + ".up", "is parallel to the viewing direction; expected another direction");
  return c;
}

EnvironmentSpec ParseEnvironment(const json& v, const std::string& base_dir) {
  const std::string path = "light.environment";
  if (!v.is_object()) Fail(path, "expected an object, got " + TypeName(v));
  EnvironmentSpec e;
  if (v.contains("file")) {
    CheckFields(v, path, {"file", "scale", "rotation_deg"});
    e.builtin = Builtin::kNone;
    e.file = Resolve(base_dir, String(v, path, "file", true));
  } else {
    CheckFields(v, path, {"builtin", "radiance", "scale", "rotation_deg"});
    const std::string b = OneOf(v, path, "builtin", {"booth", "sky", "uniform"}, nullptr);
    e.builtin = b == "booth" ? Builtin::kBooth : b == "sky" ? Builtin::kSky : Builtin::kUniform;
    if (v.contains("radiance") && e.builtin != Builtin::kUniform)
      Fail(path + ".radiance", "only for the builtin uniform environment");
    e.radiance = Number(v, path, "radiance", {0, 1e9}, 1);
  }
  e.scale = Number(v, path, "scale", {0, 1e9}, 1);
  e.rotation_deg = Number(v, path, "rotation_deg", {-360, 360}, 0);
  return e;
}

LightSpec ParseLight(const json& v, const std::string& base_dir) {
  const std::string path = "light";
  CheckFields(v, path, {"environment", "sun", "samples"});
  LightSpec l;
  if (!v.contains("environment")) Fail(path + ".environment", "missing; expected an object");
  l.environment = ParseEnvironment(v["environment"], base_dir);
  l.samples = Integer(v, path, "samples", 1, kMaxLightSamples, l.samples);
  if (v.contains("sun")) {
    const std::string sp = "light.sun";
    const json& s = CheckFields(v["sun"], sp, {"direction", "angular_diameter_deg", "illuminance_lux"});
    l.sun.present = true;
    l.sun.direction = Vector(s, sp, "direction", l.sun.direction, true, true).normalized();
    l.sun.angular_diameter_deg = Number(s, sp, "angular_diameter_deg", {0, 20, true, false}, 0.53);
    l.sun.illuminance_lux = Number(s, sp, "illuminance_lux", {0, 1e7}, 1e5);
  }
  return l;
}

Object ParseObject(const json& v, const std::string& path, const std::string& base_dir) {
  if (!v.is_object()) Fail(path, "expected an object, got " + TypeName(v));
  const std::string shape = OneOf(v, path, "shape", {"sphere", "split_sphere", "panel", "mesh"}, nullptr);
  Object o;
  if (shape == "sphere" || shape == "split_sphere") {
    if (shape == "sphere") {
      o.shape = Shape::kSphere;
      CheckFields(v, path, {"shape", "center", "radius", "paint", "material"});
    } else {
      o.shape = Shape::kSplitSphere;
      CheckFields(v, path, {"shape", "center", "radius", "paint", "paint_b"});
    }
    o.center = Vector(v, path, "center", o.center, false, false);
    o.radius = Number(v, path, "radius", {0, 1e6, true, false}, 1);
  } else if (shape == "panel") {
    o.shape = Shape::kPanel;
    CheckFields(v, path, {"shape", "center", "normal", "size", "paint", "material"});
    o.center = Vector(v, path, "center", o.center, false, false);
    o.normal = Vector(v, path, "normal", o.normal, false, true).normalized();
    if (v.contains("size")) {
      const json& s = v["size"];
      if (!s.is_array() || s.size() != 2)
        Fail(path + ".size", "expected an array of 2 numbers in (0, 1e6], got " + TypeName(s));
      for (size_t i = 0; i < 2; ++i) {
        const json wrap = {{"v", s[i]}};
        o.size[i] = Number(wrap, path + ".size[" + std::to_string(i) + "]", "v", {0, 1e6, true, false}, 1);
      }
    }
  } else {
    o.shape = Shape::kMesh;
    CheckFields(v, path, {"shape", "file", "paint", "material"});
    o.file = Resolve(base_dir, String(v, path, "file", true));
  }
  if (v.contains("paint")) {
    if (v.contains("material")) Fail(path + ".material", "not with a paint; give one of paint and material");
    o.paint = Resolve(base_dir, String(v, path, "paint", true));
  } else {
    if (o.shape == Shape::kSplitSphere)
      Fail(path + ".paint", "missing; expected a paint file (nacre.paint/1)");
    o.material = OneOf(v, path, "material", {"grey", "black"}, "grey") == std::string("black")
                     ? Material::kBlack
                     : Material::kGrey;
  }
  if (o.shape == Shape::kSplitSphere) o.paint_b = Resolve(base_dir, String(v, path, "paint_b", true));
  return o;
}

}  // namespace

StatusOr<Scene> ParseScene(std::string_view text, const std::string& base_dir) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    return Status::Error(JsonSyntaxError(text, e.byte, e.what()));
  } catch (const json::out_of_range& e) {  // a number literal beyond a double, found by scene_fuzzer
    return Status::Error(JsonNumberOutOfRange(text, e.what()));
  } catch (const json::exception& e) {
    return Status::Error(std::string("JSON error: ") + e.what());
  }
  try {
    CheckFields(doc, "", {"schema", "unit_mm", "camera", "light", "objects"});
    if (!doc.contains("schema")) Fail("schema", "missing; expected \"nacre.scene/1\"");
    if (doc["schema"] != "nacre.scene/1")
      Fail("schema", doc["schema"].dump() + " is not the expected \"nacre.scene/1\"");
    Scene scene;
    scene.unit_mm = Number(doc, "", "unit_mm", {1e-3, 1e7}, scene.unit_mm);
    scene.camera = doc.contains("camera") ? ParseCamera(doc["camera"]) : Camera{};
    if (!doc.contains("light")) Fail("light", "missing; expected an object");
    scene.light = ParseLight(doc["light"], base_dir);
    if (!doc.contains("objects") || !doc["objects"].is_array() || doc["objects"].empty())
      Fail("objects", "expected an array of at least 1 object");
    for (size_t i = 0; i < doc["objects"].size(); ++i)
      scene.objects.push_back(ParseObject(doc["objects"][i], "objects[" + std::to_string(i) + "]", base_dir));
    const Camera& c = scene.camera;
    const double samples = double(c.width) * c.height * c.samples_per_pixel * (scene.light.samples + 2.0);
    if (samples > kMaxRayMapSamples)
      Fail("camera", "width x height x samples_per_pixel x (light.samples + 2) = " + Show(samples) +
                         " light samples is more than the ray map's limit of " + Show(kMaxRayMapSamples));
    return scene;
  } catch (const SceneError& e) {
    return Status::Error(e.message);
  }
}

StatusOr<Scene> LoadScene(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(auto text, ReadTextFile(path));
  const std::string dir = std::filesystem::path(path).parent_path().string();
  auto scene = ParseScene(text, dir);
  if (!scene.ok()) return scene.status().WithContext(path);
  return scene;
}

}  // namespace nacre::render
