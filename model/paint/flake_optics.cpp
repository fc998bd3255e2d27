#include "model/paint/flake_optics.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "model/optics/fresnel.h"
#include "model/optics/materials.h"

namespace nacre {

// Stacks of more films than this are evaluated with a heap buffer (flakes have 1-7 films).
constexpr size_t kMaxInlineFilms = 16;

StatusOr<FlakeOptics> FlakeOptics::Create(const Flake& flake, const Binder& binder) {
  FlakeOptics o;
  o.kind_ = flake.kind;
  o.binder_ = binder;
  if (flake.kind == FlakeKind::kMirror) {
    if (flake.reflectance.has_value()) {
      o.mirror_reflectance_ = *flake.reflectance;
    } else {
      o.mirror_material_ = FindMaterial(flake.material);
      if (o.mirror_material_ == nullptr) {
        return Status::Error("flake \"" + flake.name + "\": unknown material \"" + flake.material + "\"");
      }
    }
    return o;
  }
  if (flake.stack.empty())
    return Status::Error("flake \"" + flake.name + "\": an interference flake needs films");
  for (const Film& film : flake.stack) {
    const Material* m = FindMaterial(film.material);
    if (m == nullptr) {
      return Status::Error("flake \"" + flake.name + "\": unknown material \"" + film.material + "\"");
    }
    if (!(film.thickness_nm > 0) || !std::isfinite(film.thickness_nm)) {
      return Status::Error("flake \"" + flake.name + "\": film thickness must be > 0 nm");
    }
    o.film_materials_.push_back(m);
    o.film_thickness_nm_.push_back(film.thickness_nm);
  }
  const size_t n = flake.stack.size();
  for (size_t i = 0; i < n; ++i) {
    if (o.film_materials_[i] != o.film_materials_[n - 1 - i] ||
        o.film_thickness_nm_[i] != o.film_thickness_nm_[n - 1 - i]) {
      o.asymmetric_ = true;
    }
  }
  return o;
}

FlakeRT FlakeOptics::Evaluate(double lambda_nm, double cos_theta) const {
  cos_theta = std::clamp(cos_theta, 0.0, 1.0);
  const double n_binder = binder_.n(lambda_nm);
  if (kind_ == FlakeKind::kMirror) {
    if (mirror_material_ == nullptr) return {mirror_reflectance_(lambda_nm), 0.0};
    return {FresnelConductor(cos_theta, mirror_material_->Index(lambda_nm) / n_binder), 0.0};
  }
  const size_t n = film_materials_.size();
  std::array<FilmLayer, kMaxInlineFilms> inline_layers;
  std::vector<FilmLayer> heap_layers;
  FilmLayer* layers = inline_layers.data();
  if (n > kMaxInlineFilms) {
    heap_layers.resize(n);
    layers = heap_layers.data();
  }
  for (size_t i = 0; i < n; ++i) {
    layers[i] = FilmLayer{film_materials_[i]->Index(lambda_nm), film_thickness_nm_[i]};
  }
  const std::span<const FilmLayer> span(layers, n);
  const ThinFilmResult front = ThinFilmRT(n_binder, span, n_binder, lambda_nm, cos_theta, StackSide::kFront);
  FlakeRT rt{front.R_unpolarized(), front.T_unpolarized()};
  if (asymmetric_) {
    const ThinFilmResult back = ThinFilmRT(n_binder, span, n_binder, lambda_nm, cos_theta, StackSide::kBack);
    rt.R = 0.5 * (rt.R + back.R_unpolarized());
    rt.T = 0.5 * (rt.T + back.T_unpolarized());
  }
  // Guard the models against rounding: R, T in [0, 1] and R + T <= 1.
  rt.R = std::clamp(rt.R, 0.0, 1.0);
  rt.T = std::clamp(rt.T, 0.0, 1.0 - rt.R);
  return rt;
}

FlakeOpticsTable FlakeOpticsTable::Build(const FlakeOptics& optics, const WavelengthGrid& grid,
                                         int cos_count) {
  NACRE_CHECK_GE(cos_count, 2);
  FlakeOpticsTable table(grid, static_cast<size_t>(cos_count));
  const size_t nc = table.cos_count_;
  table.cos_.resize(nc);
  for (size_t j = 0; j < nc; ++j) {
    const double u = static_cast<double>(j) / static_cast<double>(nc - 1);
    table.cos_[j] = u * u;
  }
  table.R_.resize(grid.size() * nc);
  table.T_.resize(grid.size() * nc);
  for (size_t i = 0; i < grid.size(); ++i) {
    for (size_t j = 0; j < nc; ++j) {
      const FlakeRT rt = optics.Evaluate(grid[i], table.cos_[j]);
      table.R_[i * nc + j] = rt.R;
      table.T_[i * nc + j] = rt.T;
    }
  }
  return table;
}

std::vector<double> FlakeNormalReflectance(const FlakeOptics& optics, const WavelengthGrid& grid) {
  std::vector<double> r(grid.size());
  for (size_t i = 0; i < grid.size(); ++i) r[i] = optics.Evaluate(grid[i], 1.0).R;
  return r;
}

}  // namespace nacre
