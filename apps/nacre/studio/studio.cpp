#include "apps/nacre/studio/studio.h"

#include <fcntl.h>
#include <png.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "apps/nacre/split_sphere_view.h"
#include "base/text_file.h"
#include "model/fast/fast_model.h"
#include "model/fit/samples.h"
#include "model/paint/formulation.h"
#include "model/paint/paint.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"
#include "render/environment.h"
#include "render/scene.h"
#include "render/shade.h"
#include "render/tracer.h"

namespace nacre::studio {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

json* At(json& doc, const std::vector<std::string>& tokens) {
  json* v = &doc;
  for (const std::string& t : tokens) v = v->is_array() ? &(*v)[std::stoul(t)] : &(*v)[t];
  return v;
}

// A BRDF of nothing: the slots that a partial shade leaves out.
class ZeroBrdf : public SpectralBrdf {
 public:
  explicit ZeroBrdf(std::vector<double> nm) : nm_(std::move(nm)) {}
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    std::fill(f.begin(), f.end(), 0.0);
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "zero"; }

 private:
  std::vector<double> nm_;
};

void PngWrite(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}

Status WriteInDir(int dir_fd, const std::string& name, const std::string& text) {
  struct stat st {};
  if (fstatat(dir_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && !S_ISREG(st.st_mode))
    return Status::Error(name + ": exists and is not a regular file (a symbolic link or a folder): refused");
  const std::string tmp = "." + name + ".tmp" + std::to_string(::getpid());
  const int fd = openat(dir_fd, tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) return Status::Error(name + ": cannot create its temporary file");
  size_t done = 0;
  bool ok = true;
  while (ok && done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    ok = n > 0;
    if (ok) done += static_cast<size_t>(n);
  }
  ok = ok && ::fsync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (!ok || renameat(dir_fd, tmp.c_str(), dir_fd, name.c_str()) != 0) {
    unlinkat(dir_fd, tmp.c_str(), 0);
    return Status::Error(name + ": cannot be written");
  }
  return Status::Ok();
}

dashboard::Reply JsonReply(int status, const std::string& body) { return {status, "application/json", body}; }
dashboard::Reply ErrorReply(const Status& s) { return JsonReply(400, json{{"error", s.message()}}.dump()); }

}  // namespace

StatusOr<std::vector<Field>> NumericFields(const std::string& paint_json) {
  NACRE_ASSIGN_OR_RETURN(const std::vector<PaintNumberField> numbers, PaintNumberFields(paint_json));
  std::vector<Field> out;
  for (const PaintNumberField& n : numbers) {
    Field f;
    f.path = n.path;
    f.tokens = n.tokens;
    f.value = n.value;
    f.min = n.min;
    f.max = n.max;
    f.min_exclusive = n.min_exclusive;
    f.max_exclusive = n.max_exclusive;
    const double lo = f.min.value_or(std::min(0.0, f.value));
    const double hi = f.max ? *f.max : std::max(lo + 1, 4 * std::max(std::abs(f.value), lo));
    f.slider_lo = f.min_exclusive ? lo + 1e-3 * (hi - lo) : lo;
    f.slider_hi = f.max_exclusive ? hi - 1e-3 * (hi - lo) : hi;
    out.push_back(std::move(f));
  }
  return out;
}

Status CheckFileName(const std::string& name) {
  if (name.empty()) return Status::Error("file name: empty");
  if (name.size() > 128) return Status::Error("file name: longer than 128 characters");
  if (name[0] == '/')
    return Status::Error("file name '" + name + "': an absolute path; give a name in the studio's folder");
  if (name.find('/') != std::string::npos || name.find("..") != std::string::npos)
    return Status::Error("file name '" + name + "': leaves the studio's folder (no '/' or '..')");
  if (name[0] == '.') return Status::Error("file name '" + name + "': starts with '.'");
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
      return Status::Error("file name '" + name + "': only letters, digits, '.', '_' and '-'");
  return Status::Ok();
}

StatusOr<std::string> EncodePng(int width, int height, const std::vector<unsigned char>& rgb8) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return Status::Error("PNG: out of memory");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return Status::Error("PNG: encoding failed");
  }
  png_set_write_fn(png, &out, PngWrite, nullptr);
  png_set_compression_level(png, 1);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y)
    png_write_row(
        png, const_cast<png_bytep>(rgb8.data() + static_cast<size_t>(y) * static_cast<size_t>(width) * 3));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

struct Studio::Impl {
  StudioOptions options;
  int dir_fd = -1;
  json doc;
  std::vector<Field> fields;
  render::RayMap map;
  std::vector<bool> edited_slot;
  std::unique_ptr<ZeroBrdf> zero;
  std::unique_ptr<SpectralBrdf> start_model, reference_model, edited;
  render::Image fixed;  // the base light and the other slots, shaded once
  double ev = 0;
  std::string reference_kind, reference_name;
  std::vector<Geometry> geometries;
  std::vector<std::string> geometry_labels;
  std::vector<double> aspecular;
  std::vector<double> ref_nm;
  std::vector<std::vector<double>> ref_f;
  std::vector<Lab> ref_lab;
  std::vector<std::vector<double>> f;
  std::vector<Lab> lab;
  std::string png;
  int version = 0;
  Timing timing;
};

Studio::~Studio() {
  if (impl_ && impl_->dir_fd >= 0) ::close(impl_->dir_fd);
}

namespace {

StatusOr<std::unique_ptr<SpectralBrdf>> Model(const Paint& paint, const StudioOptions& o) {
  fast::FastModelOptions opt;
  opt.threads = o.threads;
  if (o.quadrature > 0) opt.SetQuadrature(o.quadrature);
  opt.wavelengths = WavelengthGrid::Uniform(380, 780, o.wavelength_step_nm);
  if (o.polar_nodes > 0) {
    opt.polar_nodes = o.polar_nodes;
    opt.max_exact_polar_angles = 2;  // the least it takes: every batch of more than one direction
  }
  return fast::MakeFastModel(paint, opt);
}

// CIELAB of R = pi f under D65 / 10°, per geometry (f: one spectrum per geometry on nm).
StatusOr<std::vector<Lab>> LabOf(const std::vector<double>& nm, const std::vector<std::vector<double>>& f) {
  NACRE_ASSIGN_OR_RETURN(auto grid, WavelengthGrid::FromValues(nm));
  NACRE_ASSIGN_OR_RETURN(auto c, Colorimetry::Create(grid, Illuminant::kD65, Observer::k10Deg));
  std::vector<Lab> out;
  for (const auto& s : f) {
    std::vector<double> r(s.size());
    for (size_t i = 0; i < s.size(); ++i) r[i] = M_PI * s[i];
    out.push_back(XyzToLab(c.ToXyz(r), c.white()));
  }
  return out;
}

std::vector<std::vector<double>> EvalAt(const SpectralBrdf& m, const std::vector<Geometry>& g) {
  const size_t nw = m.wavelengths_nm().size();
  std::vector<double> flat(nw * g.size());
  const auto q = QueriesFor(g);
  m.EvalBatch(q, flat, {});
  std::vector<std::vector<double>> out;
  for (size_t i = 0; i < g.size(); ++i)
    out.emplace_back(flat.begin() + static_cast<long>(i * nw),
                     flat.begin() + static_cast<long>((i + 1) * nw));
  return out;
}

}  // namespace

StatusOr<std::unique_ptr<Studio>> Studio::Create(const StudioOptions& options) {
  std::unique_ptr<Studio> s(new Studio);
  s->impl_ = std::make_unique<Impl>();
  Impl& m = *s->impl_;
  m.options = options;
  m.dir_fd = ::open(options.dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (m.dir_fd < 0) return Status::Error("--dir '" + options.dir + "': not a folder that can be opened");
  NACRE_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(options.paint_path));
  m.doc = json::parse(text, nullptr, false);
  if (m.doc.is_discarded()) return Status::Error(options.paint_path + ": not JSON");
  auto start = ParsePaint(text);
  if (!start.ok()) return start.status().WithContext(options.paint_path);
  NACRE_ASSIGN_OR_RETURN(m.fields, NumericFields(text));
  NACRE_ASSIGN_OR_RETURN(m.start_model, Model(*start, options));

  // The reference: a paint, measured samples, or the start paint.
  const std::string& ref = options.reference_path;
  const bool samples = ref.size() > 4 && ref.substr(ref.size() - 4) == ".csv";
  if (samples) {
    NACRE_ASSIGN_OR_RETURN(SampleSet set, ReadSamples(ref));
    m.reference_kind = "samples";
    m.ref_nm = set.wavelengths_nm;
    for (const BrdfSample& b : set.samples) {
      m.geometries.push_back(b.geometry);
      m.ref_f.push_back(b.f);
    }
  } else {
    if (!ref.empty()) {
      NACRE_ASSIGN_OR_RETURN(const Paint rp, LoadPaint(ref));
      auto rm = Model(rp, options);
      if (!rm.ok()) return rm.status().WithContext(ref);
      m.reference_model = std::move(rm).value();
      m.reference_kind = "paint";
    } else {
      m.reference_kind = "start paint";
    }
    for (const AspecularGeometry& a : AstmE2194Geometries()) {
      m.geometries.push_back(a.geometry);
      m.aspecular.push_back(a.aspecular_deg);
    }
    const SpectralBrdf& r = m.reference_model ? *m.reference_model : *m.start_model;
    m.ref_nm = r.wavelengths_nm();
    m.ref_f = EvalAt(r, m.geometries);
  }
  m.reference_name = ref.empty() ? options.paint_path : ref;
  if (m.aspecular.empty())
    for (const Geometry& g : m.geometries) {
      const Vector3 mirror = MirrorAboutZ(DirectionFromDeg(g.in));
      const double c = std::clamp(mirror.dot(DirectionFromDeg(g.out)), -1.0, 1.0);
      m.aspecular.push_back(std::acos(c) * 180 / M_PI);
    }
  for (const Geometry& g : m.geometries) {
    char b[96];
    std::snprintf(b, sizeof b, "%g/%g -> %g/%g", g.in.theta_deg, g.in.phi_deg, g.out.theta_deg,
                  g.out.phi_deg);
    m.geometry_labels.push_back(b);
  }
  NACRE_ASSIGN_OR_RETURN(m.ref_lab, LabOf(m.ref_nm, m.ref_f));

  // The scene, traced once.
  render::RayMapOptions ro;
  ro.threads = options.threads;
  ro.resolution_deg = options.resolution_deg;
  ro.seed = options.seed;
  if (options.scene_path.empty()) {
    const std::string paint_abs = std::filesystem::absolute(options.paint_path).string();
    NACRE_ASSIGN_OR_RETURN(
        auto scene,
        render::ParseScene(cli::SplitSphereSceneJson(paint_abs, paint_abs, cli::kStudioFraming), "."));
    NACRE_ASSIGN_OR_RETURN(auto env, render::Environment::Create(scene.light));
    NACRE_ASSIGN_OR_RETURN(auto tracer, render::Tracer::Create(scene));
    NACRE_ASSIGN_OR_RETURN(m.map, render::BuildRayMap(scene, env, tracer, ro));
  } else {
    NACRE_ASSIGN_OR_RETURN(m.map, render::TraceSceneFile(options.scene_path, ro));
  }
  // Left halves and whole objects: the edited paint; right halves: the reference paint (or the start).
  const SpectralBrdf* other = m.reference_model ? m.reference_model.get() : m.start_model.get();
  m.zero = std::make_unique<ZeroBrdf>(m.start_model->wavelengths_nm());
  std::vector<const SpectralBrdf*> fixed_models, none;
  for (const render::PaintSlot& slot : m.map.slots) {
    m.edited_slot.push_back(!slot.is_b);
    fixed_models.push_back(slot.is_b ? other : m.zero.get());
    none.push_back(m.zero.get());
  }
  NACRE_ASSIGN_OR_RETURN(m.fixed, render::Shade(m.map, fixed_models, options.threads));
  // The fixed part holds the base light once; the edited slots' shade adds it again: subtract it there.
  NACRE_ASSIGN_OR_RETURN(const render::Image base, render::Shade(m.map, none, options.threads));
  for (size_t i = 0; i < m.fixed.rgb.size(); ++i) m.fixed.rgb[i] -= base.rgb[i];
  // The exposure: the start image's, kept, so that a change of the paint shows as a change of brightness.
  {
    std::vector<const SpectralBrdf*> all;
    for (const render::PaintSlot& slot : m.map.slots) all.push_back(slot.is_b ? other : m.start_model.get());
    NACRE_ASSIGN_OR_RETURN(const render::Image first, render::Shade(m.map, all, options.threads));
    render::ToneMap(first, nullptr, &m.ev);
  }
  std::lock_guard<std::mutex> lock(s->mutex_);
  NACRE_RETURN_IF_ERROR(s->Apply(text, nullptr));
  return s;
}

Status Studio::Apply(const std::string& doc_text, Timing* timing) {
  Impl& m = *impl_;
  Timing t;
  const auto t0 = Clock::now();
  NACRE_ASSIGN_OR_RETURN(const Paint paint, ParsePaint(doc_text));
  t.parse_ms = Ms(t0);
  auto t1 = Clock::now();
  NACRE_ASSIGN_OR_RETURN(std::unique_ptr<SpectralBrdf> model, Model(paint, m.options));
  t.model_ms = Ms(t1);
  t1 = Clock::now();
  std::vector<const SpectralBrdf*> slot_models;
  for (size_t i = 0; i < m.map.slots.size(); ++i)
    slot_models.push_back(m.edited_slot[i] ? model.get() : m.zero.get());
  NACRE_ASSIGN_OR_RETURN(auto image, render::Shade(m.map, slot_models, m.options.threads));
  for (size_t i = 0; i < image.rgb.size(); ++i) image.rgb[i] += m.fixed.rgb[i];
  t.shade_ms = Ms(t1);
  t1 = Clock::now();
  const auto rgb8 = render::ToneMap(image, &m.ev);
  t.tonemap_ms = Ms(t1);
  t1 = Clock::now();
  NACRE_ASSIGN_OR_RETURN(auto png, EncodePng(image.width, image.height, rgb8));
  t.png_ms = Ms(t1);
  t1 = Clock::now();
  auto f = EvalAt(*model, m.geometries);
  NACRE_ASSIGN_OR_RETURN(auto lab, LabOf(model->wavelengths_nm(), f));
  t.lab_ms = Ms(t1);
  t.total_ms = Ms(t0);
  m.edited = std::move(model);
  m.png = std::move(png);
  m.f = std::move(f);
  m.lab = std::move(lab);
  m.version++;
  m.timing = t;
  if (timing) *timing = t;
  return Status::Ok();
}

Status Studio::Set(const std::string& request_json, Timing* timing) {
  const json req = json::parse(request_json, nullptr, false);
  if (req.is_discarded() || !req.is_object())
    return Status::Error("expected a JSON object {\"path\": ..., \"value\": ...}");
  if (!req.contains("path") || !req["path"].is_string())
    return Status::Error("path: missing; expected a field's path");
  if (!req.contains("value") || !req["value"].is_number())
    return Status::Error("value: missing; expected a number");
  const std::string path = req["path"].get<std::string>();
  const double value = req["value"].get<double>();
  std::lock_guard<std::mutex> lock(mutex_);
  Impl& m = *impl_;
  auto it = std::find_if(m.fields.begin(), m.fields.end(), [&](const Field& f) { return f.path == path; });
  if (it == m.fields.end()) return Status::Error("path '" + path + "': not a numeric field of the paint");
  json doc = m.doc;
  *At(doc, it->tokens) = value;
  NACRE_RETURN_IF_ERROR(Apply(doc.dump(), timing));
  m.doc = std::move(doc);
  it->value = value;
  return Status::Ok();
}

StatusOr<std::string> Studio::Save(const std::string& request_json) {
  const json req = json::parse(request_json, nullptr, false);
  if (req.is_discarded() || !req.is_object() || !req.contains("file") || !req["file"].is_string())
    return Status::Error("expected a JSON object {\"file\": NAME, \"what\": \"paint\" or \"formulation\"}");
  const std::string name = req["file"].get<std::string>();
  const std::string what = req.value("what", "paint");
  NACRE_RETURN_IF_ERROR(CheckFileName(name));
  std::lock_guard<std::mutex> lock(mutex_);
  Impl& m = *impl_;
  std::string text;
  if (what == "paint") {
    text = m.doc.dump(2) + "\n";
  } else if (what == "formulation") {
    NACRE_ASSIGN_OR_RETURN(const Paint paint, ParsePaint(m.doc.dump()));
    NACRE_ASSIGN_OR_RETURN(const Formulation f, ComputeFormulation(paint));
    const bool as_json = name.size() > 5 && name.substr(name.size() - 5) == ".json";
    text = as_json ? FormulationJson(f) : FormulationText(f);
  } else {
    return Status::Error("what: '" + what + "'; expected paint or formulation");
  }
  NACRE_RETURN_IF_ERROR(WriteInDir(m.dir_fd, name, text));
  return name;
}

std::string Studio::Png() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return impl_->png;
}

size_t Studio::EntryCount() const { return impl_->map.entries.size(); }

std::string Studio::StateJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return StateJsonLocked();
}

std::string Studio::StateJsonLocked() const {
  const Impl& m = *impl_;
  json fields = json::array();
  for (const Field& f : m.fields) {
    json j = {{"path", f.path}, {"value", f.value}, {"lo", f.slider_lo}, {"hi", f.slider_hi}};
    j["min"] = f.min ? json(*f.min) : json(nullptr);
    j["max"] = f.max ? json(*f.max) : json(nullptr);
    j["min_exclusive"] = f.min_exclusive;
    j["max_exclusive"] = f.max_exclusive;
    fields.push_back(j);
  }
  json rows = json::array();
  double sum = 0, worst = 0;
  for (size_t i = 0; i < m.geometries.size(); ++i) {
    const double de = DeltaE2000(m.lab[i], m.ref_lab[i]);
    sum += de;
    worst = std::max(worst, de);
    rows.push_back({{"geometry", m.geometry_labels[i]},
                    {"aspecular_deg", m.aspecular[i]},
                    {"lab", {m.lab[i].L, m.lab[i].a, m.lab[i].b}},
                    {"reference_lab", {m.ref_lab[i].L, m.ref_lab[i].a, m.ref_lab[i].b}},
                    {"dE00", de},
                    {"f", m.f[i]},
                    {"reference_f", m.ref_f[i]}});
  }
  const Timing& t = m.timing;
  json out = {{"paint", m.options.paint_path},
              {"name", m.doc.value("name", "")},
              {"reference", {{"kind", m.reference_kind}, {"file", m.reference_name}}},
              {"version", m.version},
              {"image",
               {{"url", "/image.png?v=" + std::to_string(m.version)},
                {"width", m.map.width},
                {"height", m.map.height},
                {"ev", m.ev}}},
              {"nm", m.edited->wavelengths_nm()},
              {"reference_nm", m.ref_nm},
              {"fields", fields},
              {"rows", rows},
              {"mean_dE00", rows.empty() ? 0.0 : sum / static_cast<double>(rows.size())},
              {"max_dE00", worst},
              {"timing_ms",
               {{"parse", t.parse_ms},
                {"model", t.model_ms},
                {"shade", t.shade_ms},
                {"tonemap", t.tonemap_ms},
                {"png", t.png_ms},
                {"lab", t.lab_ms},
                {"total", t.total_ms}}}};
  return out.dump();
}

std::vector<dashboard::Route> Studio::Routes() {
  std::vector<dashboard::Route> r;
  r.push_back({"GET", "/studio.json", [this](const std::string&) { return JsonReply(200, StateJson()); }});
  r.push_back({"GET", "/image.png", [this](const std::string&) {
                 return dashboard::Reply{200, "image/png", Png()};
               }});
  r.push_back({"POST", "/set", [this](const std::string& body) {
                 const Status s = Set(body);
                 return s.ok() ? JsonReply(200, StateJson()) : ErrorReply(s);
               }});
  r.push_back({"POST", "/save", [this](const std::string& body) {
                 auto s = Save(body);
                 return s.ok() ? JsonReply(200, json{{"saved", *s}}.dump()) : ErrorReply(s.status());
               }});
  return r;
}

}  // namespace nacre::studio
