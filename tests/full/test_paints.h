// Small compositions for the Monte Carlo tests, built directly as structs (no JSON) so that each test
// states the physics it sets up.
#pragma once

#include "model/paint/paint.h"

namespace nacre::testing {

// One layer of binder index n and thickness d_um with one pigment of the given coefficients (per um at
// pvc = 1, used at pvc = 1) and HG asymmetry g.
Paint PigmentSlab(double n, double d_um, double sigma_s, double sigma_a, double g, SubstrateKind substrate,
                  double albedo = 0);
// Adds a mirror flake of constant reflectance to layer 0.
void AddMirrorFlake(Paint* paint, double pvc, double diameter_um, double thickness_um, double sigma_deg,
                    double reflectance);
// Adds a TiO2 / mica / TiO2 (60 / 300 / 60 nm) interference flake, 0.42 um thick, to layer 0.
void AddPearlFlake(Paint* paint, double pvc, double diameter_um, double sigma_deg);

}  // namespace nacre::testing
