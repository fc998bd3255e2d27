// Internal to model/fast. The stack as the fast model cuts it (layers into sublayers), and the specular
// environment of one direction through it: what reaches each sublayer of the light incident from air with
// no scattering on the way (Fresnel at every interface, total internal reflection, attenuation, the
// specular substrate). docs/model.md section 5.
#pragma once

#include <span>
#include <vector>

namespace nacre::fast {

struct Sublayer {
  double thickness_um;
  double scale;
};

struct LayerSpec {
  std::vector<Sublayer> sublayers;  // top to bottom
};

struct StackIndex {
  std::vector<int> layer_of;  // per flattened sublayer
  std::vector<int> first;     // first flattened sublayer of each layer
};

// Specular environment of one direction (Snell invariant s <= 1) through the whole stack: for each
// sublayer, the amplitude of the unscattered field going down at its top (a_down) and going up at its
// bottom (a_up) for unit basic radiance incident from air. By reciprocity the same numbers give the
// fraction of light emitted inside that reaches air.
struct SpecularEnv {
  std::vector<double> a_down, a_up, k;  // per sublayer (flattened over layers), k = sigma_t / mu
};

// The environment of a direction of cosine mu_air in air: mu_layer[L] its cosine in layer L (of index
// n_layer[L]), k[q] its extinction per unit length in flattened sublayer q, r_substrate the specular
// reflectance of the substrate seen from the last layer.
SpecularEnv MakeSpecularEnv(double mu_air, std::span<const double> mu_layer, std::vector<double> k,
                            std::span<const double> n_layer, double r_substrate,
                            const std::vector<LayerSpec>& layers, const StackIndex& index);

// The same into *env, reusing its storage and that of *scratch (no allocation once they have their
// sizes): for the many directions of a batch.
struct SpecularEnvScratch {
  std::vector<double> t, t_top, r_up, r_down;
};
void FillSpecularEnv(double mu_air, std::span<const double> mu_layer, std::span<const double> k,
                     std::span<const double> n_layer, double r_substrate,
                     const std::vector<LayerSpec>& layers, const StackIndex& index,
                     SpecularEnvScratch* scratch, SpecularEnv* env);

}  // namespace nacre::fast
