#include "model/fast/internal/specular_env.h"

#include <cmath>
#include <utility>

#include "model/optics/fresnel.h"

namespace nacre::fast {

SpecularEnv MakeSpecularEnv(double mu_air, std::span<const double> mu_layer, std::vector<double> k,
                            std::span<const double> n_layer, double r_substrate,
                            const std::vector<LayerSpec>& layers, const StackIndex& index) {
  SpecularEnv env;
  SpecularEnvScratch scratch;
  FillSpecularEnv(mu_air, mu_layer, k, n_layer, r_substrate, layers, index, &scratch, &env);
  return env;
}

void FillSpecularEnv(double mu_air, std::span<const double> mu_layer, std::span<const double> k,
                     std::span<const double> n_layer, double r_substrate,
                     const std::vector<LayerSpec>& layers, const StackIndex& index,
                     SpecularEnvScratch* scratch, SpecularEnv* out) {
  const int num_sub = static_cast<int>(index.layer_of.size());
  SpecularEnv& env = *out;
  env.a_down.resize(num_sub);
  env.a_up.resize(num_sub);
  env.k.assign(k.begin(), k.end());
  std::vector<double>& t = scratch->t;
  std::vector<double>& t_top = scratch->t_top;
  std::vector<double>& r_up = scratch->r_up;
  std::vector<double>& r_down = scratch->r_down;
  t.resize(num_sub);
  t_top.resize(num_sub);
  r_up.resize(num_sub);
  r_down.resize(num_sub);
  for (int q = 0; q < num_sub; ++q) {
    const int L = index.layer_of[q];
    const double d = layers[L].sublayers[q - index.first[L]].thickness_um;
    t[q] = std::isinf(d) ? 0.0 : std::exp(-k[q] * d);
  }
  // Down: transmission from air to the top of each sublayer, reflectance looking up.
  double tt = 0, ru = 0;
  for (int q = 0; q < num_sub; ++q) {
    const int L = index.layer_of[q];
    if (q == index.first[L]) {
      const double n_above = L == 0 ? 1.0 : n_layer[L - 1];
      const double mu_above = L == 0 ? mu_air : mu_layer[L - 1];
      const double r = FresnelDielectric(mu_above, n_layer[L] / n_above);
      if (L == 0) {
        tt = 1 - r;
        ru = r;
      } else {
        const double den = 1 - r * ru;
        tt = tt * (1 - r) / den;
        ru = r + (1 - r) * (1 - r) * ru / den;
      }
    }
    t_top[q] = tt;
    r_up[q] = ru;
    tt *= t[q];
    ru *= t[q] * t[q];
  }
  // Up: reflectance looking down at the bottom of each sublayer.
  double rd = r_substrate;
  for (int q = num_sub - 1; q >= 0; --q) {
    r_down[q] = rd;
    rd *= t[q] * t[q];
    const int L = index.layer_of[q];
    if (q == index.first[L] && L > 0) {
      const double r = FresnelDielectric(mu_layer[L - 1], n_layer[L] / n_layer[L - 1]);
      rd = r + (1 - r) * (1 - r) * rd / (1 - r * rd);
    }
  }
  for (int q = 0; q < num_sub; ++q) {
    const double b = 1 / (1 - r_up[q] * r_down[q] * t[q] * t[q]);
    env.a_down[q] = t_top[q] * b;
    env.a_up[q] = t_top[q] * b * r_down[q] * t[q];
  }
}

}  // namespace nacre::fast
