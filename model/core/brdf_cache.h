// DiskCachedBrdf: a slow BRDF (the full Monte Carlo model takes seconds to minutes a direction pair)
// behind a cache on disk, so that what was computed once is read back by every later run.
//
// An entry is one (wi, wo) pair: its values f and standard errors u at the inner model's wavelengths,
// under a key made of `identity` (what else the values depend on: the model, its options, the paint, the
// instrument's aperture) and the pair's angles. Its file is <dir>/<FNV-1a 64 of the key, 16 hex>.brdf and
// holds the whole key, so a hash collision, a foreign or a damaged file is never read as a hit: it is
// recomputed and rewritten. Files are written to a temporary name and renamed, so a crash or a second
// process never leaves a half-written entry under a valid name.
//
// With snap_deg > 0 the directions are first moved to the nearest (theta, phi) of a grid of that step
// (degrees) and the model is evaluated there: a rig's arm stops within its backlash of the commanded
// angle, and the pairs of one scan, measured again, then share their entries.
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "base/status.h"
#include "model/core/brdf.h"

namespace nacre {

struct BrdfCacheOptions {
  std::string dir;       // created when missing
  std::string identity;  // everything the values depend on besides the directions
  double snap_deg = 0;   // [0, 5]; 0: the directions as given
};

class DiskCachedBrdf : public SpectralBrdf {
 public:
  // Refuses a directory that cannot be created or written to.
  static StatusOr<std::unique_ptr<DiskCachedBrdf>> Create(std::shared_ptr<const SpectralBrdf> inner,
                                                          BrdfCacheOptions options);

  const std::vector<double>& wavelengths_nm() const override { return inner_->wavelengths_nm(); }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  // The misses of a batch go to the inner model in one batch (a Monte Carlo model shares its paths
  // between the pairs of one incidence).
  void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                 std::span<double> u_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override {
    inner_->SurfaceReflectance(cos_theta, r_out);
  }
  std::string Name() const override { return "cached(" + inner_->Name() + ")"; }

  // The direction the model is evaluated at for `w` (w itself when snap_deg is 0).
  Vector3 Snap(const Vector3& w) const;
  // The file of the entry for a pair.
  std::string EntryPath(const Vector3& wi, const Vector3& wo) const;

  struct Counters {
    uint64_t hits = 0, misses = 0;
    uint64_t replaced = 0;      // files found under an entry's name but not holding it (damaged, foreign)
    uint64_t write_errors = 0;  // entries that could not be stored (the values were still returned)
  };
  Counters counters() const;

 private:
  DiskCachedBrdf(std::shared_ptr<const SpectralBrdf> inner, BrdfCacheOptions options)
      : inner_(std::move(inner)), options_(std::move(options)) {}
  // The entry's key for a pair as asked (its grid cells when snapping, else its exact directions).
  std::string Key(const Query& q) const;
  std::string PathOf(const std::string& key) const;
  // Reads the entry: kEntry, or kNone when there is no file, kOther when the file does not hold exactly
  // this key (damaged, cut short, foreign).
  enum class Found { kEntry, kNone, kOther };
  Found Load(const std::string& key, const std::string& path, std::span<double> f, std::span<double> u) const;
  void Store(const std::string& key, const std::string& path, std::span<const double> f,
             std::span<const double> u) const;

  std::shared_ptr<const SpectralBrdf> inner_;
  BrdfCacheOptions options_;
  mutable std::atomic<uint64_t> hits_{0}, misses_{0}, replaced_{0}, write_errors_{0};
};

}  // namespace nacre
