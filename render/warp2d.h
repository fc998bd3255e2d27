// A piecewise-bilinear function on the unit square, optionally depending on up to three parameters, as
// the tables of an RGL measured BSDF (render/tensor_file.h) are interpolated and sampled by pbrt-v4
// (src/pbrt/util/sampling.h, PiecewiseLinear2D) and Mitsuba 3 (include/mitsuba/core/distr_2d.h). Our own
// implementation of their semantics, so that Nacre predicts what a renderer makes of a table it writes:
// the same normalisation, the same interpolation, the same sample warp (Dupuy & Jakob 2018, sec. 5).
//
// Conventions:
// - The table holds values[n_0, ..., n_{D-1}, H, W], row-major (the last index fastest). A point of the
//   square is (x, y): x runs along the W columns, y along the H rows, with column c at x = c / (W - 1) and
//   row r at y = r / (H - 1). Between them the function is bilinear.
// - Parameter d takes the values grids[d] (increasing). For a query the function is the multilinear blend
//   of the 2^D neighbouring slices (weights from the parameter's position in its cell, clamped to [0, 1]
//   outside the grid). A parameter with one value is constant.
// - kDensity (pbrt's normalize = true, build_cdf = true): each slice is divided by its integral over the
//   square, so that every slice, and so every blend, is a probability density on [0, 1]^2. Evaluate gives
//   that density; Sample warps uniform u into it by inversion, the marginal over rows (y) first, then the
//   conditional over columns (x) in that row; Invert is the inverse map. The blend of slices is sampled as
//   the blend of their CDFs, which is exact: a blend of densities has the blend of their CDFs.
// - kInterpolant (normalize = false, build_cdf = false): the values as they are; Evaluate only.
//
// Arithmetic is in double; the normalised table and CDFs are rounded to float as pbrt stores them.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "base/status.h"

namespace nacre::render {

inline constexpr size_t kMaxWarpParameters = 3;

struct Warp2DSample {
  std::array<double, 2> point = {0, 0};  // (x, y)
  double pdf = 0;                        // the density at `point`, per unit area of the square
};

class Warp2D {
 public:
  enum class Kind { kDensity, kInterpolant };

  // `values` has product(grid sizes) x height x width entries. Errors (naming what is wrong): fewer than
  // 2 rows or columns, more than kMaxWarpParameters parameters, an empty or non-increasing grid, a size
  // that does not match, a value that is not finite; for kDensity also a negative value or a slice whose
  // integral is 0 (a renderer would divide by it), named by its parameter indices.
  static StatusOr<Warp2D> Create(Kind kind, std::span<const float> values, size_t height, size_t width,
                                 std::vector<std::vector<float>> grids = {});

  // u in [0, 1]^2 (clamped away from 0 and 1 by 2^-24 as pbrt's float samples are) to a point distributed
  // with the density, and that density. kDensity only; params.size() == parameters().
  Warp2DSample Sample(std::array<double, 2> u, std::span<const double> params = {}) const;
  // The u that Sample maps to `point`, and the density at `point`. kDensity only.
  Warp2DSample Invert(std::array<double, 2> point, std::span<const double> params = {}) const;
  // The density (kDensity) or the interpolated value (kInterpolant) at `point`. Outside the square the
  // border cell's bilinear function extends (as pbrt's).
  double Evaluate(std::array<double, 2> point, std::span<const double> params = {}) const;

  Kind kind() const { return kind_; }
  size_t height() const { return height_; }
  size_t width() const { return width_; }
  size_t parameters() const { return grids_.size(); }

 private:
  // The slices blended for one query: slice indices and weights (at most 2^kMaxWarpParameters).
  struct Blend {
    std::array<size_t, size_t(1) << kMaxWarpParameters> slice{};
    std::array<double, size_t(1) << kMaxWarpParameters> weight{};
    size_t count = 0;
  };

  Warp2D() = default;
  size_t BuildCdfs(std::span<const float> values, size_t slices);
  Blend BlendFor(std::span<const double> params) const;
  // The blend of table[slice * stride + index] over the blended slices.
  static double Lookup(const std::vector<float>& table, size_t stride, size_t index, const Blend& blend);
  double Value(size_t row, size_t col, const Blend& b) const {
    return Lookup(data_, height_ * width_, row * width_ + col, b);
  }
  double Conditional(size_t row, size_t col, const Blend& b) const {
    return Lookup(conditional_cdf_, height_ * width_, row * width_ + col, b);
  }
  double Marginal(size_t row, const Blend& b) const { return Lookup(marginal_cdf_, height_, row, b); }

  Kind kind_ = Kind::kDensity;
  size_t height_ = 0, width_ = 0;
  std::vector<std::vector<float>> grids_;
  std::vector<size_t> slice_stride_;    // slice index = sum of index_d x slice_stride_[d]
  std::vector<float> data_;             // per slice H x W: normalised (kDensity) or as given
  std::vector<float> conditional_cdf_;  // per slice H x W: along each row, the integral from column 0
  std::vector<float> marginal_cdf_;     // per slice H: the integral over the rows above
};

}  // namespace nacre::render
