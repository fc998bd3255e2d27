#include "model/fit/parameters.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

namespace nacre {
namespace {

using json = nlohmann::ordered_json;
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

bool ParseDouble(const std::string& s, double* v) {
  if (s == "inf" || s == "+inf") {
    *v = kInf;
    return true;
  }
  if (s == "-inf") {
    *v = -kInf;
    return true;
  }
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, *v);
  return ec == std::errc() && ptr == end;
}

std::string Num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

StatusOr<std::vector<PathStep>> ParseParameterPath(std::string_view path) {
  std::vector<PathStep> steps;
  size_t i = 0;
  const auto err = [&](const std::string& what) {
    std::string m = "\"";
    m.append(path);
    m.append("\": ").append(what).append(" at character ").append(std::to_string(i + 1));
    return Status::Error(m);
  };
  if (path.empty()) return Status::Error("empty parameter path; expected e.g. layers[0].pigments[0].pvc");
  bool expect_key = true;
  while (i < path.size()) {
    const char c = path[i];
    if (c == '[') {
      if (steps.empty()) return err("an index needs a key before it");
      const size_t close = path.find(']', i);
      if (close == std::string_view::npos) return err("unclosed '['");
      const std::string digits(path.substr(i + 1, close - i - 1));
      long index = -1;
      auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
      if (digits.empty() || ec != std::errc() || ptr != digits.data() + digits.size() || index < 0) {
        return err("expected a non-negative integer index in [...]");
      }
      steps.push_back({"", index});
      i = close + 1;
      expect_key = false;
    } else if (c == '.') {
      if (steps.empty() || expect_key) return err("unexpected '.'");
      ++i;
      expect_key = true;
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      if (!expect_key) return err("expected '.' or '[' before a key");
      size_t j = i;
      while (j < path.size() && (std::isalnum(static_cast<unsigned char>(path[j])) || path[j] == '_')) ++j;
      steps.push_back({std::string(path.substr(i, j - i)), -1});
      i = j;
      expect_key = false;
    } else {
      return err(std::string("unexpected character '") + c + "'");
    }
  }
  if (expect_key) return err("the path ends after '.'");
  return steps;
}

std::string ToJsonPointer(const std::vector<PathStep>& steps) {
  std::string p;
  for (const PathStep& s : steps) {
    p += '/';
    if (s.key.empty()) {
      p += std::to_string(s.index);
    } else {
      for (char c : s.key)
        p += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
    }
  }
  return p;
}

StatusOr<std::pair<double, double>> DefaultBounds(const std::vector<PathStep>& steps) {
  // The last named key decides; an index into "values" (a tabulated spectrum) looks at the spectrum's key.
  std::string key, parent;
  bool in_values = false;
  for (size_t i = steps.size(); i-- > 0;) {
    if (steps[i].key.empty()) continue;
    if (key.empty()) {
      key = steps[i].key;
      if (key == "values" && i + 1 < steps.size()) in_values = true;
    } else if (parent.empty()) {
      parent = steps[i].key;
    }
  }
  if (in_values) key = parent;
  // Open physical bounds (x > 0) are closed a small step inside so that the model stays defined.
  if (key == "pvc") return std::pair{0.0, 0.5};
  if (key == "thickness_um") return std::pair{1e-3, kInf};
  if (key == "diameter_um") return std::pair{0.5, 200.0};
  if (key == "diameter_sigma_um") return std::pair{0.0, 100.0};
  if (key == "orientation_sigma_deg") return std::pair{0.2, 60.0};
  if (key == "thickness_nm") return std::pair{10.0, 1000.0};
  if (key == "g") return std::pair{-0.95, 0.95};
  if (key == "pvc_scale_top" || key == "pvc_scale_bottom") return std::pair{0.0, 5.0};
  if (key == "n" || key == "a") return std::pair{1.0, 2.5};  // binder index, Cauchy a, transparent substrate
  if (key == "b_um2") return std::pair{0.0, 0.05};
  if (key == "c_um4") return std::pair{0.0, 0.01};
  if (key == "albedo" || key == "reflectance") return std::pair{0.0, 1.0};
  if (key == "absorption_per_um" || key == "scattering_per_um" || key == "K_per_um" || key == "S_per_um") {
    return std::pair{0.0, kInf};
  }
  if (key == "density_kg_m3") return std::pair{100.0, 25000.0};
  return Status::Error("no default bounds for a parameter named \"" + key +
                       "\"; give them with --bounds PATH=LO:HI");
}

std::vector<std::string> SplitList(std::string_view text, char separator) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(separator, start);
    if (end == std::string_view::npos) end = text.size();
    std::string item = Trim(text.substr(start, end - start));
    if (!item.empty()) out.push_back(std::move(item));
    start = end + 1;
  }
  return out;
}

StatusOr<std::vector<FreeParameter>> ResolveFreeParameters(std::string_view paint_json,
                                                           const std::vector<std::string>& paths,
                                                           std::string_view bounds_spec,
                                                           const std::string& free_option,
                                                           const std::string& bounds_option) {
  json doc = json::parse(paint_json, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return Status::Error("the start composition is not valid JSON");
  if (paths.empty()) return Status::Error(free_option + ": no parameter paths given");
  std::vector<FreeParameter> params;
  std::set<std::string> seen;
  std::vector<std::string> pointers;
  for (const std::string& path : paths) {
    auto steps = ParseParameterPath(path);
    if (!steps.ok()) return steps.status().WithContext(free_option);
    const std::string ptr = ToJsonPointer(*steps);
    if (!seen.insert(ptr).second) return Status::Error(free_option + ": \"" + path + "\" is given twice");
    const json::json_pointer jp(ptr);
    if (!doc.contains(jp))
      return Status::Error(free_option + ": \"" + path + "\" does not exist in the composition");
    const json& v = doc.at(jp);
    if (!v.is_number()) {
      return Status::Error(free_option + ": \"" + path + "\" is " + std::string(v.type_name()) +
                           " in the composition; expected a number");
    }
    auto bounds = DefaultBounds(*steps);
    if (!bounds.ok()) return bounds.status().WithContext(free_option + ": \"" + path + "\"");
    FreeParameter p;
    p.path = path;
    p.start = v.get<double>();
    p.lower = bounds->first;
    p.upper = bounds->second;
    params.push_back(p);
    pointers.push_back(ptr);
  }
  for (const std::string& item : SplitList(bounds_spec)) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      return Status::Error(bounds_option + ": \"" + item + "\": expected PATH=LO:HI");
    }
    const std::string path = Trim(item.substr(0, eq));
    const std::string range = Trim(item.substr(eq + 1));
    auto steps = ParseParameterPath(path);
    if (!steps.ok()) return steps.status().WithContext(bounds_option);
    const std::string ptr = ToJsonPointer(*steps);
    size_t k = 0;
    while (k < pointers.size() && pointers[k] != ptr) ++k;
    if (k == pointers.size()) {
      return Status::Error(bounds_option + ": \"" + path + "\" is not one of the " + free_option +
                           " parameters");
    }
    const size_t colon = range.find(':');
    if (colon == std::string::npos) {
      return Status::Error(bounds_option + ": \"" + item + "\": expected LO:HI after '='");
    }
    const std::string lo = Trim(range.substr(0, colon)), hi = Trim(range.substr(colon + 1));
    FreeParameter& p = params[k];
    if (!lo.empty() && !ParseDouble(lo, &p.lower)) {
      return Status::Error(bounds_option + ": \"" + item + "\": lower bound \"" + lo + "\" is not a number");
    }
    if (!hi.empty() && !ParseDouble(hi, &p.upper)) {
      return Status::Error(bounds_option + ": \"" + item + "\": upper bound \"" + hi + "\" is not a number");
    }
    if (std::isnan(p.lower) || std::isnan(p.upper) || !(p.lower < p.upper)) {
      return Status::Error(bounds_option + ": \"" + item + "\": expected LO < HI, got " + Num(p.lower) + ":" +
                           Num(p.upper));
    }
    p.bounds_from_user = true;
  }
  for (FreeParameter& p : params) p.start = std::clamp(p.start, p.lower, p.upper);
  return params;
}

}  // namespace nacre
