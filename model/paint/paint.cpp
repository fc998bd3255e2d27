#include "model/paint/paint.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "base/text_file.h"
#include "model/optics/materials.h"
#include "model/paint/paint_internal.h"
#include "model/paint/spectrum_library.h"

namespace nacre::embedded {
extern const char* const kPaintSchemaJson;
}  // namespace nacre::embedded

namespace nacre {

const char* ToString(FlakeKind kind) {
  switch (kind) {
    case FlakeKind::kMirror:
      return "mirror";
    case FlakeKind::kInterference:
      return "interference";
  }
  return "?";
}

const char* ToString(SubstrateKind kind) {
  switch (kind) {
    case SubstrateKind::kLambertian:
      return "lambertian";
    case SubstrateKind::kBlack:
      return "black";
    case SubstrateKind::kConductor:
      return "conductor";
    case SubstrateKind::kTransparent:
      return "transparent";
  }
  return "?";
}

std::string_view PaintSchemaJson() { return embedded::kPaintSchemaJson; }

namespace {

using namespace paint_internal;  // NOLINT: the shared helpers of this folder

// Documents nested deeper than this are refused (a paint is 5 levels deep; this keeps a hostile input
// from exhausting the stack in recursive code).
constexpr int kMaxDepth = 32;

// ---------------------------------------------------------------------------------------------------
// JSON syntax: nlohmann's parser with a callback that refuses duplicate keys (which would silently drop
// data) and excessive nesting.

struct ParseRefusal {
  std::string message;
};

class DuplicateKeyGuard {
 public:
  bool operator()(int depth, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        if (depth > kMaxDepth) {
          throw ParseRefusal{Where(PathString()) + ": nested deeper than " + std::to_string(kMaxDepth) +
                             " levels; expected a paint document"};
        }
        StartElement();
        frames_.push_back(Frame{event == json::parse_event_t::object_start, {}, "", 0});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case json::parse_event_t::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          throw ParseRefusal{PathString() + ": duplicate field; each field may appear once"};
        }
        break;
      }
      case json::parse_event_t::value:
        StartElement();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool is_object;
    std::set<std::string> keys;
    std::string key;
    size_t next_index;
  };
  void StartElement() {
    if (!frames_.empty() && !frames_.back().is_object) ++frames_.back().next_index;
  }
  std::string PathString() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.is_object) {
        if (!f.key.empty()) p = Key(p, f.key);
      } else if (f.next_index > 0) {
        p = Index(p, f.next_index - 1);
      }
    }
    return p;
  }
  std::vector<Frame> frames_;
};

StatusOr<json> ParseJson(std::string_view text) {
  DuplicateKeyGuard guard;
  try {
    json doc = json::parse(
        text.begin(), text.end(),
        [&guard](int depth, json::parse_event_t event, json& parsed) { return guard(depth, event, parsed); });
    return doc;
  } catch (const ParseRefusal& r) {
    return Status::Error(r.message);
  } catch (const json::parse_error& e) {
    return Status::Error(JsonSyntaxError(text, e.byte, e.what()));
  } catch (const json::out_of_range& e) {
    return Status::Error(JsonNumberOutOfRange(text, e.what()));
  } catch (const json::exception& e) {
    return Status::Error(std::string("JSON error: ") + e.what());
  }
}

// ---------------------------------------------------------------------------------------------------
// Semantic checks and conversion to the C++ structs. The schema has already fixed every type and range
// it can express; what follows checks the rest and resolves spectra.

Status Err(const std::string& path, const std::string& what) {
  return Status::Error(Where(path) + ": " + what);
}

std::string LibraryNames() {
  std::string s;
  for (const LibrarySpectrum& e : LibrarySpectra()) s += (s.empty() ? "" : ", ") + e.name;
  return s;
}

StatusOr<PiecewiseLinearSpectrum> ReadSpectrum(const json& v, const std::string& path, double max_value) {
  PiecewiseLinearSpectrum spectrum;
  if (v.is_number()) {
    spectrum = PiecewiseLinearSpectrum::Constant(v.get<double>());
  } else if (v.is_string()) {
    const LibrarySpectrum* e = FindLibrarySpectrum(v.get<std::string>());
    if (e == nullptr) {
      return Err(path, Show(v) + " is not a library spectrum; expected one of: " + LibraryNames());
    }
    spectrum = e->spectrum;
  } else if (v.is_object() && v.contains("nm") && v.contains("values")) {
    const auto nm = v["nm"].get<std::vector<double>>();
    const auto values = v["values"].get<std::vector<double>>();
    if (nm.size() != values.size()) {
      return Err(Key(path, "values"), std::to_string(values.size()) + " values for " +
                                          std::to_string(nm.size()) + " wavelengths; expected as many");
    }
    for (size_t i = 1; i < nm.size(); ++i) {
      if (!(nm[i] > nm[i - 1])) {
        return Err(Index(Key(path, "nm"), i), Num(nm[i]) + " is not greater than the previous " +
                                                  Num(nm[i - 1]) + "; expected increasing wavelengths");
      }
    }
    auto created = PiecewiseLinearSpectrum::Create(nm, values);
    if (!created.ok()) return created.status().WithContext(Where(path));
    spectrum = std::move(created).value();
  } else {
    return Err(path, "expected a spectrum");
  }
  const double lo = spectrum.MinValue(), hi = spectrum.MaxValue();
  if (lo < 0 || hi > max_value) {
    const std::string range = std::isinf(max_value) ? "[0, inf)" : "[0, " + Num(max_value) + "]";
    return Err(path, "values from " + Num(lo) + " to " + Num(hi) + " are outside " + range);
  }
  return spectrum;
}

constexpr double kUnbounded = std::numeric_limits<double>::infinity();

// A library material, or the error naming the path and the known names.
StatusOr<const Material*> ReadMaterial(const json& v, const std::string& path, bool conductor_only) {
  const std::string name = v.get<std::string>();
  const Material* m = FindMaterial(name);
  std::string known;
  for (const std::string& n : MaterialNames()) {
    const Material* mm = FindMaterial(n);
    if (conductor_only && (mm == nullptr || mm->kind() != MaterialKind::kConductor)) continue;
    known += (known.empty() ? "" : ", ") + n;
  }
  if (m == nullptr) return Err(path, Show(v) + " is not a known material; expected one of: " + known);
  if (conductor_only && m->kind() != MaterialKind::kConductor) {
    return Err(path, Show(v) + " is not a conductor; expected one of: " + known);
  }
  return m;
}

StatusOr<Binder> ReadBinder(const json& v, const std::string& path) {
  Binder b;
  const bool has_n = v.contains("n"), has_cauchy = v.contains("cauchy");
  if (has_n == has_cauchy) {
    return Err(
        path,
        has_n ? "give either \"n\" or \"cauchy\", not both"
              : "missing the index; expected \"n\" (a number) or \"cauchy\" ({\"a\", \"b_um2\", \"c_um4\"})");
  }
  if (has_n) {
    b.cauchy_a = v["n"].get<double>();
  } else {
    const json& c = v["cauchy"];
    b.cauchy_a = c["a"].get<double>();
    b.cauchy_b_um2 = c.value("b_um2", 0.0);
    b.cauchy_c_um4 = c.value("c_um4", 0.0);
    // The index must stay physical over every wavelength the tools compute on (the CIE tables' range).
    for (double nm = 360; nm <= 830; nm += 10) {
      const double n = b.n(nm);
      if (!(n >= 1 && n <= 4)) {
        return Err(Key(path, "cauchy"), "n(" + Num(nm) + " nm) = " + Short(n) + " is outside [1, 4]");
      }
    }
  }
  if (v.contains("density_kg_m3")) b.density_kg_m3 = v["density_kg_m3"].get<double>();
  return b;
}

StatusOr<Pigment> ReadPigment(const json& v, const std::string& path) {
  Pigment p;
  p.name = v["name"].get<std::string>();
  p.pvc = v["pvc"].get<double>();
  p.g = v.value("g", 0.0);
  const bool has_km = v.contains("km");
  const bool has_rt = v.contains("absorption_per_um") || v.contains("scattering_per_um");
  if (has_km && has_rt) {
    return Err(Key(path, "km"), "give either km or absorption_per_um/scattering_per_um, not both");
  }
  if (!has_km && !has_rt) {
    return Err(path, "missing the optics; expected absorption_per_um and/or scattering_per_um, or km");
  }
  if (has_km) {
    // Kubelka-Munk to transport coefficients (docs/composition.md): K = 2 sigma_a,
    // S = (3/4) sigma_s (1 - g) - (1/4) sigma_a, i.e. sigma_a = K/2, sigma_s = (4/3)(S + K/8)/(1 - g).
    const std::string km_path = Key(path, "km");
    NACRE_ASSIGN_OR_RETURN(auto K, ReadSpectrum(v["km"]["K_per_um"], Key(km_path, "K_per_um"), kUnbounded));
    NACRE_ASSIGN_OR_RETURN(auto S, ReadSpectrum(v["km"]["S_per_um"], Key(km_path, "S_per_um"), kUnbounded));
    std::vector<double> nm = K.nm();
    nm.insert(nm.end(), S.nm().begin(), S.nm().end());
    std::sort(nm.begin(), nm.end());
    nm.erase(std::unique(nm.begin(), nm.end()), nm.end());
    std::vector<double> sa(nm.size()), ss(nm.size());
    for (size_t i = 0; i < nm.size(); ++i) {
      const double k = (K)(nm[i]), s = (S)(nm[i]);
      sa[i] = k / 2;
      ss[i] = (4.0 / 3.0) * (s + k / 8) / (1 - p.g);
    }
    p.absorption_per_um = PiecewiseLinearSpectrum::Create(nm, sa).value();
    p.scattering_per_um = PiecewiseLinearSpectrum::Create(nm, ss).value();
  } else {
    p.absorption_per_um = PiecewiseLinearSpectrum::Constant(0);
    p.scattering_per_um = PiecewiseLinearSpectrum::Constant(0);
    if (v.contains("absorption_per_um")) {
      NACRE_ASSIGN_OR_RETURN(
          auto a, ReadSpectrum(v["absorption_per_um"], Key(path, "absorption_per_um"), kUnbounded));
      p.absorption_per_um = std::move(a);
    }
    if (v.contains("scattering_per_um")) {
      NACRE_ASSIGN_OR_RETURN(
          auto s, ReadSpectrum(v["scattering_per_um"], Key(path, "scattering_per_um"), kUnbounded));
      p.scattering_per_um = std::move(s);
    }
  }
  p.density_is_default = !v.contains("density_kg_m3");
  p.density_kg_m3 = v.value("density_kg_m3", kDefaultPigmentDensityKgM3);
  return p;
}

StatusOr<Flake> ReadFlake(const json& v, const std::string& path, const Layer& layer) {
  Flake f;
  f.name = v["name"].get<std::string>();
  f.kind = v["kind"].get<std::string>() == "mirror" ? FlakeKind::kMirror : FlakeKind::kInterference;
  f.pvc = v["pvc"].get<double>();
  f.thickness_um = v["thickness_um"].get<double>();
  f.diameter_um = v["diameter_um"].get<double>();
  f.diameter_sigma_um = v.value("diameter_sigma_um", 0.0);
  f.orientation_sigma_deg = v["orientation_sigma_deg"].get<double>();
  if (!(f.thickness_um < f.diameter_um)) {
    return Err(Key(path, "thickness_um"), Num(f.thickness_um) + " is not less than diameter_um " +
                                              Num(f.diameter_um) + "; expected a platelet");
  }
  if (!(f.thickness_um < layer.thickness_um)) {
    return Err(Key(path, "thickness_um"),
               Num(f.thickness_um) + " is not less than the layer's thickness_um " + Num(layer.thickness_um));
  }
  const char* kind = ToString(f.kind);
  if (f.kind == FlakeKind::kMirror) {
    if (v.contains("stack")) {
      return Err(Key(path, "stack"), "only interference flakes have a stack; this flake is a mirror");
    }
    const bool has_material = v.contains("material"), has_r = v.contains("reflectance");
    if (has_material == has_r) {
      return Err(path, has_material ? "give either material or reflectance, not both"
                                    : "missing the optics; expected material (a conductor) or reflectance");
    }
    if (has_material) {
      NACRE_ASSIGN_OR_RETURN(auto m,
                             ReadMaterial(v["material"], Key(path, "material"), /*conductor_only=*/true));
      f.material = (m)->name();
      f.density_kg_m3 = (m)->density_kg_m3();
    } else {
      NACRE_ASSIGN_OR_RETURN(auto r, ReadSpectrum(v["reflectance"], Key(path, "reflectance"), 1.0));
      f.reflectance = std::move(r);
      f.density_kg_m3 = kDefaultMirrorFlakeDensityKgM3;
      f.density_is_default = !v.contains("density_kg_m3");
    }
  } else {
    for (const char* k : {"material", "reflectance"}) {
      if (v.contains(k)) {
        return Err(Key(path, k),
                   std::string("not used by an ") + kind + " flake; give its films in \"stack\"");
      }
    }
    if (!v.contains("stack")) return Err(Key(path, "stack"), "missing; expected the films of the flake");
    const json& stack = v["stack"];
    double mass_per_area = 0;  // kg/m³ · nm
    for (size_t i = 0; i < stack.size(); ++i) {
      const std::string fp = Index(Key(path, "stack"), i);
      NACRE_ASSIGN_OR_RETURN(
          auto m, ReadMaterial(stack[i]["material"], Key(fp, "material"), /*conductor_only=*/false));
      Film film{(m)->name(), stack[i]["thickness_nm"].get<double>()};
      mass_per_area += (m)->density_kg_m3() * film.thickness_nm;
      f.stack.push_back(std::move(film));
    }
    const double stack_nm = f.StackThicknessNm();
    const double flake_nm = f.thickness_um * 1000;
    if (stack_nm > flake_nm * (1 + 1e-6)) {
      return Err(Key(path, "thickness_um"), Num(f.thickness_um) + " is less than its stack's total " +
                                                Short(stack_nm / 1000) +
                                                " um; expected at least the films' sum");
    }
    mass_per_area += layer.binder.density_kg_m3 * (flake_nm - stack_nm);
    f.density_kg_m3 = mass_per_area / flake_nm;
  }
  if (v.contains("density_kg_m3")) {
    f.density_kg_m3 = v["density_kg_m3"].get<double>();
    f.density_is_default = false;
  }
  return f;
}

StatusOr<Layer> ReadLayer(const json& v, const std::string& path) {
  Layer layer;
  layer.name = v["name"].get<std::string>();
  layer.thickness_um = v["thickness_um"].get<double>();
  NACRE_ASSIGN_OR_RETURN(auto binder, ReadBinder(v["binder"], Key(path, "binder")));
  layer.binder = binder;
  if (v.contains("pigments")) {
    for (size_t i = 0; i < v["pigments"].size(); ++i) {
      NACRE_ASSIGN_OR_RETURN(auto p, ReadPigment(v["pigments"][i], Index(Key(path, "pigments"), i)));
      layer.pigments.push_back(std::move(p));
    }
  }
  if (v.contains("flakes")) {
    for (size_t i = 0; i < v["flakes"].size(); ++i) {
      NACRE_ASSIGN_OR_RETURN(auto f, ReadFlake(v["flakes"][i], Index(Key(path, "flakes"), i), layer));
      layer.flakes.push_back(std::move(f));
    }
  }
  if (v.contains("depth_profile")) {
    layer.depth_profile.pvc_scale_top = v["depth_profile"].value("pvc_scale_top", 1.0);
    layer.depth_profile.pvc_scale_bottom = v["depth_profile"].value("pvc_scale_bottom", 1.0);
  }
  const double total = layer.TotalPvc();
  const double top = total * layer.depth_profile.pvc_scale_top;
  const double bottom = total * layer.depth_profile.pvc_scale_bottom;
  if (!(top < 1) || !(bottom < 1)) {
    const bool at_top = !(top < 1);
    std::string what = "total pvc of pigments and flakes " + Short(at_top ? top : bottom);
    if (!layer.depth_profile.IsUniform() || layer.depth_profile.pvc_scale_top != 1) {
      what += " at the layer's " + std::string(at_top ? "top" : "bottom") + " (" + Short(total) +
              " scaled by the depth profile's " +
              Num(at_top ? layer.depth_profile.pvc_scale_top : layer.depth_profile.pvc_scale_bottom) + ")";
    }
    return Err(path, what + " is outside [0, 1)");
  }
  return layer;
}

StatusOr<Substrate> ReadSubstrate(const json& v, const std::string& path) {
  Substrate s;
  const std::string kind = v["kind"].get<std::string>();
  const char* needs = nullptr;
  if (kind == "lambertian") {
    s.kind = SubstrateKind::kLambertian;
    needs = "albedo";
  } else if (kind == "black") {
    s.kind = SubstrateKind::kBlack;
  } else if (kind == "conductor") {
    s.kind = SubstrateKind::kConductor;
    needs = "material";
  } else {
    s.kind = SubstrateKind::kTransparent;
    needs = "n";
  }
  for (const char* k : {"albedo", "material", "n"}) {
    const bool needed = needs != nullptr && std::string(k) == needs;
    if (needed && !v.contains(k)) {
      return Err(Key(path, k),
                 "missing; a \"" + kind + "\" substrate needs " +
                     (s.kind == SubstrateKind::kLambertian  ? "an albedo spectrum in [0, 1]"
                      : s.kind == SubstrateKind::kConductor ? "a conductor material"
                                                            : "the index n >= 1 of the medium below"));
    }
    if (!needed && v.contains(k)) return Err(Key(path, k), "not used by a \"" + kind + "\" substrate");
  }
  if (s.kind == SubstrateKind::kLambertian) {
    NACRE_ASSIGN_OR_RETURN(auto a, ReadSpectrum(v["albedo"], Key(path, "albedo"), 1.0));
    s.albedo = std::move(a);
  } else if (s.kind == SubstrateKind::kConductor) {
    NACRE_ASSIGN_OR_RETURN(auto m,
                           ReadMaterial(v["material"], Key(path, "material"), /*conductor_only=*/true));
    s.material = (m)->name();
  } else if (s.kind == SubstrateKind::kTransparent) {
    s.n = v["n"].get<double>();
  }
  return s;
}

StatusOr<Paint> ReadPaint(const json& doc) {
  Paint paint;
  paint.name = doc["name"].get<std::string>();
  const json& layers = doc["layers"];
  for (size_t i = 0; i < layers.size(); ++i) {
    NACRE_ASSIGN_OR_RETURN(auto layer, ReadLayer(layers[i], Index("layers", i)));
    paint.layers.push_back(std::move(layer));
  }
  NACRE_ASSIGN_OR_RETURN(auto substrate, ReadSubstrate(doc["substrate"], "substrate"));
  paint.substrate = std::move(substrate);
  return paint;
}

}  // namespace

StatusOr<Paint> ParsePaint(std::string_view json_text) {
  NACRE_ASSIGN_OR_RETURN(auto doc, ParseJson(json_text));
  try {
    NACRE_RETURN_IF_ERROR(ValidatePaintSchema(doc));
    return ReadPaint(doc);
  } catch (const std::exception& e) {
    // The schema has fixed every type the reader relies on, so this is a bug, reported as such.
    return Status::Error(std::string("internal error while reading the paint: ") + e.what());
  }
}

StatusOr<std::vector<PaintNumberField>> PaintNumberFields(std::string_view json_text) {
  NACRE_ASSIGN_OR_RETURN(auto doc, ParseJson(json_text));
  return NumberFieldsOf(doc);
}

StatusOr<Paint> LoadPaint(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  auto paint = ParsePaint(text);
  if (!paint.ok()) return paint.status().WithContext(path);
  return paint;
}

}  // namespace nacre
