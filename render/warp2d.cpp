#include "render/warp2d.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace nacre::render {
namespace {

// pbrt's float samples stay in [2^-24, 1 - 2^-24] (its OneMinusEpsilon), away from the table's edges.
constexpr double kSampleMargin = 0x1.0p-24;
// A cell edge counts as flat, and its linear density is sampled as a constant, below this relative slope
// (the threshold of pbrt-v4's PiecewiseLinear2D::Sample): the quadratic's root loses its digits there.
constexpr double kFlatSlope = 1e-4;

// The largest i in [0, n - 2] with pred(i), or 0 if there is none; pred is true then false along i (a
// CDF below a sample), so the search halves the range (as pbrt's FindInterval).
template <typename Pred>
size_t FindInterval(size_t n, const Pred& pred) {
  size_t lo = 0, hi = n - 1;  // pred holds at lo (or lo = 0), fails from hi on (or hi = n - 1)
  while (hi - lo > 1) {
    const size_t mid = lo + (hi - lo) / 2;
    if (pred(mid))
      lo = mid;
    else
      hi = mid;
  }
  return lo;
}

// The cell [i, i + 1] of n grid points that holds position `pos` (in units of cells), the border cells
// extended outward.
size_t CellOf(double pos, size_t n) {
  if (!(pos > 0)) return 0;
  if (pos >= double(n - 2)) return n - 2;
  return static_cast<size_t>(pos);
}

// t in [0, 1] with integral_0^t ((1 - s) a + s b) ds = area: the inverse of a linear density's CDF over
// one cell whose ends have densities a and b.
double InvertLinear(double area, double a, double b) {
  if (std::abs(a - b) < kFlatSlope * (a + b)) return 2 * area / (a + b);
  return (a - std::sqrt(std::max(0.0, a * a - 2 * area * (a - b)))) / (a - b);
}

std::string IndexString(const std::vector<size_t>& index) {
  std::string s = "[";
  for (size_t i = 0; i < index.size(); ++i) s += (i ? ", " : "") + std::to_string(index[i]);
  return s + "]";
}

Status CheckGrids(const std::vector<std::vector<float>>& grids) {
  if (grids.size() > kMaxWarpParameters)
    return Status::Error(std::to_string(grids.size()) + " parameters; at most " +
                         std::to_string(kMaxWarpParameters));
  for (size_t d = 0; d < grids.size(); ++d) {
    const std::string where = "parameter " + std::to_string(d);
    if (grids[d].empty()) return Status::Error(where + ": no grid values; expected at least one");
    for (size_t i = 0; i < grids[d].size(); ++i) {
      if (!std::isfinite(grids[d][i]))
        return Status::Error(where + ": value " + std::to_string(i) + " is not finite");
      if (i > 0 && !(grids[d][i] > grids[d][i - 1]))
        return Status::Error(where + ": value " + std::to_string(i) + " (" + std::to_string(grids[d][i]) +
                             ") does not exceed the one before (" + std::to_string(grids[d][i - 1]) +
                             "); expected increasing values");
    }
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Warp2D> Warp2D::Create(Kind kind, std::span<const float> values, size_t height, size_t width,
                                std::vector<std::vector<float>> grids) {
  if (height < 2 || width < 2)
    return Status::Error("a " + std::to_string(height) + " x " + std::to_string(width) +
                         " table; expected at least 2 rows and 2 columns");
  NACRE_RETURN_IF_ERROR(CheckGrids(grids));
  Warp2D warp;
  warp.kind_ = kind;
  warp.height_ = height;
  warp.width_ = width;
  size_t slices = 1;
  warp.slice_stride_.resize(grids.size());
  for (size_t d = grids.size(); d-- > 0;) {
    warp.slice_stride_[d] = slices;
    slices *= grids[d].size();
  }
  warp.grids_ = std::move(grids);
  const size_t slice_size = height * width;
  if (values.size() / slice_size != slices || values.size() % slice_size != 0)
    return Status::Error(std::to_string(values.size()) + " values; " + std::to_string(slices) +
                         " slices of " + std::to_string(height) + " x " + std::to_string(width) + " need " +
                         std::to_string(slices * slice_size));
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) return Status::Error("value " + std::to_string(i) + " is not finite");
    if (kind == Kind::kDensity && values[i] < 0)
      return Status::Error("value " + std::to_string(i) + " (" + std::to_string(values[i]) +
                           ") is negative; a density must be at least 0");
  }
  if (kind == Kind::kInterpolant) {
    warp.data_.assign(values.begin(), values.end());
    return warp;
  }
  if (const size_t s = warp.BuildCdfs(values, slices); s < slices) {
    std::vector<size_t> index(warp.grids_.size());
    for (size_t d = 0; d < index.size(); ++d) index[d] = s / warp.slice_stride_[d] % warp.grids_[d].size();
    return Status::Error("the slice at parameter indices " + IndexString(index) +
                         " integrates to 0; a density needs a positive integral");
  }
  return warp;
}

// Per slice, as pbrt-v4's PiecewiseLinear2D constructor (normalize = true, build_cdf = true): along each
// row the trapezoid sums of the values (cells of unit width), then over the rows the trapezoid sums of the
// row totals; both in double, stored in float, then all three tables divided by the slice's total.
// Returns the first slice whose total is not positive (which stays unnormalised), or `slices`.
size_t Warp2D::BuildCdfs(std::span<const float> values, size_t slices) {
  const size_t slice_size = height_ * width_;
  data_.resize(slices * slice_size);
  conditional_cdf_.resize(slices * slice_size);
  marginal_cdf_.resize(slices * height_);
  size_t first_empty = slices;
  for (size_t s = 0; s < slices; ++s) {
    const float* v = values.data() + s * slice_size;
    float* conditional = conditional_cdf_.data() + s * slice_size;
    float* marginal = marginal_cdf_.data() + s * height_;
    for (size_t r = 0; r < height_; ++r) {
      double sum = 0;
      conditional[r * width_] = 0;
      for (size_t c = 0; c + 1 < width_; ++c) {
        sum += 0.5 * (double(v[r * width_ + c]) + double(v[r * width_ + c + 1]));
        conditional[r * width_ + c + 1] = float(sum);
      }
    }
    double sum = 0;
    marginal[0] = 0;
    for (size_t r = 0; r + 1 < height_; ++r) {
      sum += 0.5 * (double(conditional[r * width_ + width_ - 1]) +
                    double(conditional[(r + 1) * width_ + width_ - 1]));
      marginal[r + 1] = float(sum);
    }
    const float total = marginal[height_ - 1];
    if (!(total > 0)) {
      first_empty = std::min(first_empty, s);
      continue;
    }
    const float normalization = 1.0f / total;
    for (size_t i = 0; i < slice_size; ++i) {
      conditional[i] *= normalization;
      data_[s * slice_size + i] = v[i] * normalization;
    }
    for (size_t r = 0; r < height_; ++r) marginal[r] *= normalization;
  }
  return first_empty;
}

Warp2D::Blend Warp2D::BlendFor(std::span<const double> params) const {
  NACRE_CHECK_EQ(params.size(), grids_.size());
  Blend blend;
  blend.slice[0] = 0;
  blend.weight[0] = 1;
  blend.count = 1;
  for (size_t d = 0; d < grids_.size(); ++d) {
    const std::vector<float>& grid = grids_[d];
    if (grid.size() == 1) continue;
    const double p = params[d];
    const size_t i = FindInterval(grid.size(), [&](size_t k) { return double(grid[k]) <= p; });
    const double w1 = std::clamp((p - grid[i]) / (double(grid[i + 1]) - grid[i]), 0.0, 1.0);
    // Each slice so far splits into its neighbours i and i + 1 along d.
    for (size_t k = 0; k < blend.count; ++k) {
      blend.slice[blend.count + k] = blend.slice[k] + (i + 1) * slice_stride_[d];
      blend.weight[blend.count + k] = blend.weight[k] * w1;
      blend.slice[k] += i * slice_stride_[d];
      blend.weight[k] *= 1 - w1;
    }
    blend.count *= 2;
  }
  return blend;
}

double Warp2D::Lookup(const std::vector<float>& table, size_t stride, size_t index, const Blend& blend) {
  double v = 0;
  for (size_t k = 0; k < blend.count; ++k) v += blend.weight[k] * table[blend.slice[k] * stride + index];
  return v;
}

Warp2DSample Warp2D::Sample(std::array<double, 2> u, std::span<const double> params) const {
  NACRE_CHECK(kind_ == Kind::kDensity) << "Sample needs a density";
  const Blend b = BlendFor(params);
  double ux = std::clamp(u[0], kSampleMargin, 1 - kSampleMargin);
  double uy = std::clamp(u[1], kSampleMargin, 1 - kSampleMargin);

  // The row: invert the marginal CDF, then within the row's cell the linear blend of its two row totals.
  const size_t row = FindInterval(height_, [&](size_t r) { return Marginal(r, b) < uy; });
  const double r0 = Conditional(row, width_ - 1, b), r1 = Conditional(row + 1, width_ - 1, b);
  const double ty = InvertLinear(uy - Marginal(row, b), r0, r1);

  // The column: the conditional CDF at that height, the blend of the two rows' CDFs.
  ux *= (1 - ty) * r0 + ty * r1;
  const auto conditional_at = [&](size_t c) {
    return (1 - ty) * Conditional(row, c, b) + ty * Conditional(row + 1, c, b);
  };
  const size_t col = FindInterval(width_, [&](size_t c) { return conditional_at(c) < ux; });
  const double c0 = (1 - ty) * Value(row, col, b) + ty * Value(row + 1, col, b);
  const double c1 = (1 - ty) * Value(row, col + 1, b) + ty * Value(row + 1, col + 1, b);
  const double tx = InvertLinear(ux - conditional_at(col), c0, c1);

  const double cells = double(width_ - 1) * double(height_ - 1);
  return {{(double(col) + tx) / double(width_ - 1), (double(row) + ty) / double(height_ - 1)},
          ((1 - tx) * c0 + tx * c1) * cells};
}

Warp2DSample Warp2D::Invert(std::array<double, 2> point, std::span<const double> params) const {
  NACRE_CHECK(kind_ == Kind::kDensity) << "Invert needs a density";
  const Blend b = BlendFor(params);
  const double px = point[0] * double(width_ - 1), py = point[1] * double(height_ - 1);
  const size_t col = CellOf(px, width_), row = CellOf(py, height_);
  const double tx = px - double(col), ty = py - double(row);

  // The column's u: the integral along the row (at height ty) up to tx, over the row's total.
  const double c0 = (1 - ty) * Value(row, col, b) + ty * Value(row + 1, col, b);
  const double c1 = (1 - ty) * Value(row, col + 1, b) + ty * Value(row + 1, col + 1, b);
  const double density = (1 - tx) * c0 + tx * c1;
  const double before = (1 - ty) * Conditional(row, col, b) + ty * Conditional(row + 1, col, b);
  const double r0 = Conditional(row, width_ - 1, b), r1 = Conditional(row + 1, width_ - 1, b);
  const double ux = (tx * (c0 + 0.5 * tx * (c1 - c0)) + before) / ((1 - ty) * r0 + ty * r1);

  // The row's u: the marginal CDF up to the row, plus the integral of the row totals up to ty.
  const double uy = ty * (r0 + 0.5 * ty * (r1 - r0)) + Marginal(row, b);
  return {{ux, uy}, density * double(width_ - 1) * double(height_ - 1)};
}

double Warp2D::Evaluate(std::array<double, 2> point, std::span<const double> params) const {
  const Blend b = BlendFor(params);
  const double px = point[0] * double(width_ - 1), py = point[1] * double(height_ - 1);
  const size_t col = CellOf(px, width_), row = CellOf(py, height_);
  const double tx = px - double(col), ty = py - double(row);
  const double v = (1 - ty) * ((1 - tx) * Value(row, col, b) + tx * Value(row, col + 1, b)) +
                   ty * ((1 - tx) * Value(row + 1, col, b) + tx * Value(row + 1, col + 1, b));
  // A density per unit area of the square: the table's integral is 1 over cells of unit side.
  return kind_ == Kind::kDensity ? v * double(width_ - 1) * double(height_ - 1) : v;
}

}  // namespace nacre::render
