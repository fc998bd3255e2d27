#include "model/core/brdf_cache.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "base/geometry.h"
#include "base/hash.h"

namespace nacre {
namespace {

constexpr char kHeader[] = "nacre.brdf-cache/1";

std::string Hex16(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

StatusOr<std::unique_ptr<DiskCachedBrdf>> DiskCachedBrdf::Create(std::shared_ptr<const SpectralBrdf> inner,
                                                                 BrdfCacheOptions options) {
  if (!inner) return Status::Error("cache: no model to cache");
  if (options.dir.empty()) return Status::Error("cache: no directory given");
  if (!(options.snap_deg >= 0 && options.snap_deg <= 5)) {
    return Status::Error("cache: snap step " + std::to_string(options.snap_deg) + " deg is outside [0, 5]");
  }
  std::error_code ec;
  std::filesystem::create_directories(options.dir, ec);
  if (ec)
    return Status::Error("cache directory " + options.dir + ": cannot be created (" + ec.message() + ")");
  if (access(options.dir.c_str(), W_OK | X_OK) != 0) {
    return Status::Error("cache directory " + options.dir + ": not writable (" + std::strerror(errno) + ")");
  }
  return std::unique_ptr<DiskCachedBrdf>(new DiskCachedBrdf(std::move(inner), std::move(options)));
}

namespace {

// A direction's cell on the (theta, phi) grid of step s degrees: theta's row, and phi's column taken in
// [0, 360) and wrapped (0 at the pole, where phi is undefined).
std::pair<long long, long long> GridCell(const Vector3& w, double s) {
  const AnglesDeg a = AnglesFromDirection(w);
  const long long row = std::llround(a.theta_deg / s);
  const double phi = a.phi_deg < 0 ? a.phi_deg + 360 : a.phi_deg;
  long long col = std::llround(phi / s);
  if (std::abs(static_cast<double>(col) * s - 360) < 1e-9 * s) col = 0;
  return {row, row == 0 ? 0 : col};
}

}  // namespace

Vector3 DiskCachedBrdf::Snap(const Vector3& w) const {
  if (options_.snap_deg == 0) return w;
  const double s = options_.snap_deg;
  const auto [row, col] = GridCell(w, s);
  const double theta = static_cast<double>(row) * s;
  if (theta >= 90) return w;  // the grid's row at the horizon is outside the BRDF's domain
  return DirectionFromAngles(Radians(theta), Radians(static_cast<double>(col) * s));
}

std::string DiskCachedBrdf::Key(const Query& q) const {
  std::ostringstream key;
  key.precision(17);
  key << options_.identity;
  const double s = options_.snap_deg;
  const auto [ri, ci] = s > 0 ? GridCell(q.wi, s) : std::pair<long long, long long>{};
  const auto [ro, co] = s > 0 ? GridCell(q.wo, s) : std::pair<long long, long long>{};
  if (s > 0 && static_cast<double>(ri) * s < 90 && static_cast<double>(ro) * s < 90) {
    // The grid cells (Snap moves both directions to their cells' centres), so that the two names of one
    // direction (phi = 180 and -180) share an entry.
    key << "\ncells of " << s << " deg: wi " << ri << ' ' << ci << " wo " << ro << ' ' << co;
  } else {
    key << "\nwi " << q.wi.x() << ' ' << q.wi.y() << ' ' << q.wi.z() << "\nwo " << q.wo.x() << ' ' << q.wo.y()
        << ' ' << q.wo.z();
  }
  return key.str();
}

std::string DiskCachedBrdf::PathOf(const std::string& key) const {
  return options_.dir + "/" + Hex16(Fnv1a64(key)) + ".brdf";
}

std::string DiskCachedBrdf::EntryPath(const Vector3& wi, const Vector3& wo) const {
  return PathOf(Key(Query{wi, wo}));
}

DiskCachedBrdf::Found DiskCachedBrdf::Load(const std::string& key, const std::string& path,
                                           std::span<double> f, std::span<double> u) const {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Found::kNone;
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  // Layout: header line, "key <bytes>" line, the key's bytes, newline, "values <n>" line, n lines "f u".
  std::istringstream s(text);
  std::string line;
  if (!std::getline(s, line) || line != kHeader) return Found::kOther;
  size_t key_bytes = 0;
  if (!std::getline(s, line) || std::sscanf(line.c_str(), "key %zu", &key_bytes) != 1 ||
      key_bytes != key.size()) {
    return Found::kOther;
  }
  std::string stored(key_bytes, '\0');
  if (!s.read(stored.data(), static_cast<std::streamsize>(key_bytes)) || stored != key || s.get() != '\n') {
    return Found::kOther;
  }
  size_t n = 0;
  if (!std::getline(s, line) || std::sscanf(line.c_str(), "values %zu", &n) != 1 || n != f.size())
    return Found::kOther;
  for (size_t l = 0; l < n; ++l) {
    double fv = 0, uv = 0;
    if (!(s >> fv >> uv) || !std::isfinite(fv) || !std::isfinite(uv) || uv < 0) return Found::kOther;
    f[l] = fv;
    if (!u.empty()) u[l] = uv;
  }
  std::string end;
  if (!(s >> end) || end != "end") return Found::kOther;  // a file cut short is not an entry
  return Found::kEntry;
}

void DiskCachedBrdf::Store(const std::string& key, const std::string& path, std::span<const double> f,
                           std::span<const double> u) const {
  std::ostringstream text;
  text.precision(17);
  text << kHeader << "\nkey " << key.size() << '\n' << key << "\nvalues " << f.size() << '\n';
  for (size_t l = 0; l < f.size(); ++l) text << f[l] << ' ' << (u.empty() ? 0.0 : u[l]) << '\n';
  text << "end\n";
  const std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." +
                          std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text.str();
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      ++write_errors_;
      return;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    ++write_errors_;
  }
}

void DiskCachedBrdf::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  const Query q{wi, wo};
  EvalBatch(std::span<const Query>(&q, 1), f_out, {});
}

void DiskCachedBrdf::EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                               std::span<double> u_out) const {
  const size_t nw = wavelengths_nm().size();
  std::vector<Query> missing;
  std::vector<size_t> missing_index;
  std::vector<std::string> keys(queries.size()), paths(queries.size());
  for (size_t q = 0; q < queries.size(); ++q) {
    keys[q] = Key(queries[q]);
    paths[q] = PathOf(keys[q]);
    std::span<double> f = f_out.subspan(q * nw, nw);
    std::span<double> u = u_out.empty() ? std::span<double>() : u_out.subspan(q * nw, nw);
    const Found found = Load(keys[q], paths[q], f, u);
    if (found == Found::kEntry) {
      ++hits_;
      continue;
    }
    if (found == Found::kOther) ++replaced_;
    ++misses_;
    missing.push_back(Query{Snap(queries[q].wi), Snap(queries[q].wo)});
    missing_index.push_back(q);
  }
  if (missing.empty()) return;
  std::vector<double> f(missing.size() * nw), u(missing.size() * nw);
  inner_->EvalBatch(missing, f, u);
  for (size_t m = 0; m < missing.size(); ++m) {
    const size_t q = missing_index[m];
    const std::span<const double> fm(f.data() + m * nw, nw), um(u.data() + m * nw, nw);
    Store(keys[q], paths[q], fm, um);
    std::copy(fm.begin(), fm.end(), f_out.begin() + static_cast<long>(q * nw));
    if (!u_out.empty()) std::copy(um.begin(), um.end(), u_out.begin() + static_cast<long>(q * nw));
  }
}

DiskCachedBrdf::Counters DiskCachedBrdf::counters() const {
  return Counters{hits_.load(), misses_.load(), replaced_.load(), write_errors_.load()};
}

}  // namespace nacre
