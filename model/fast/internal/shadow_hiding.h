// Internal to model/fast. Shadow hiding in a flake layer: the way into the layer and the way out of it
// after one scattering event share the flakes that lie near both, so the light scattered once meets fewer
// flakes than two independent paths would (docs/model.md section 1, "Correlated paths").
//
// Flakes are thin discs of diameter D lying parallel to the layer, placed as a Poisson field of n discs per
// unit volume (area concentration c = n A, A = pi D^2 / 4). A ray crossing a depth z of the layer hits on
// average c z of them whatever its angle. Two rays that meet at depth z (the scattering event) run at a
// lateral distance (z - u) d at depth u above it, d = |tan theta_i' u_i - tan theta_o' u_o| (angles in the
// binder); a disc blocks both when its centre lies within D / 2 of both rays, an area A_cap(s) of two discs
// of radius D / 2 at distance s:
//     A_cap(s) = (D^2 / 2) acos(s / D) - (s / 2) sqrt(D^2 - s^2)  (s < D; 0 beyond).
// For a flake that transmits T_i along the way in and T_o along the way out (interference flakes), a
// disc hit by both ways weakens the pair by T_i T_o instead of the independent paths' (T_i T_o) counted
// once each, so the two paths' joint transmission is the independent one times
//     exp( (1 - T_i) (1 - T_o) c S(z) ),   S(z) = int_0^z A_cap(v d) / A dv,
// which is exp(c z) (one way free) for d -> 0 and mirror flakes, and 1 for distant rays. S is reciprocal
// (d is symmetric in the two directions).
#pragma once

#include <span>

namespace nacre::fast {

// S(z) above, in um: the depth over which a ray meeting another at depth z below the top of the layer,
// with lateral separation d per unit depth, shares the other's discs of diameter D (z, D in um).
// S = z for d = 0; it saturates at 4 D / (3 pi d) beyond z = D / d.
double SharedDepth(double z, double d, double diameter_um);

// The same for a segment of depth h over which the two rays' separation grows from s0 (um) at its
// bottom by d per unit height: int_0^h A_cap(s0 + v d) / A dv (the layers above the one where the rays
// meet, or the whole layer for light reflected by the substrate).
double SharedDepthFrom(double s0, double h, double d, double diameter_um);

// One flake type's part of the correlation: b = (1 - T_i) (1 - T_o) c (per um, at the sublayer's
// concentration scale) and its effective diameter (um).
struct SharedBlockers {
  double b;
  double diameter_um;
};

// The depth integral of the light scattered once in a sublayer of thickness h (inf allowed) whose top
// lies z0 below the top of its flake layer, the two paths correlated: int_0^h exp(-K z) exp(E(z0 + z)) dz
// with E = sum_f b_f S_f, K the two paths' independent extinction per unit depth in the sublayer
// (K >= sum_f b_f) and d their lateral separation per unit depth. PathIntegral(K, h) when every b_f is 0.
double CorrelatedPathIntegral(double K, double z0, double h, double d,
                              std::span<const SharedBlockers> blockers);

// Effective diameter of a normal diameter distribution (mean, standard deviation) for the correlation:
// E[D^3] / E[D^2], which gives the saturated S of the mixture exactly.
double SharedDiameter(double mean_um, double sigma_um);

}  // namespace nacre::fast
