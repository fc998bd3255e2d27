// One Henyey–Greenstein slab between air (optionally behind a non-absorbing glass slide on each face),
// solved by the fast model's adding-doubling: the problem of van de Hulst's tables and of Prahl's
// adding-doubling program, used to validate the solver and exposed as `nacre slab`.
//
// The four totals are azimuthal integrals, so only the Fourier order m = 0 is solved, on the fast model's
// direction grid (quadrature.h) with the phase function's azimuthal mean in closed form
// (internal/hg_order_zero.h), renormalised as the model's order 0 is, the slab exactly in depth from its
// modes where they are usable (eigen_slab.h; else doubled), and the interfaces and slides added
// (adding.h): the same discrete problem as a FastModel of the slab's paint gives, to 1e-9
// (SlabTest.OrderZeroSolveAgreesWithTheWholeModel), without its azimuth samples and higher orders.
#pragma once

#include "base/status.h"

namespace nacre::fast {

struct SlabSpec {
  double albedo = 1;
  double optical_depth = 1;  // +inf for a semi-infinite slab (as is any depth from 1e200 on: slab.cpp)
  double g = 0;
  double n = 1;         // index of the slab
  double n_slide = 0;   // 0: no slides; else the index of a glass slide on each face
  double mu0 = 1;       // cosine of incidence in air
  int quadrature = 16;  // nodes per hemisphere (split between the escape cone and trapped directions)
};

struct SlabResult {
  double ur1 = 0;  // total reflection for collimated incidence at mu0, specular part included
  double ut1 = 0;  // total transmission for collimated incidence
  double uru = 0;  // total reflection for diffuse incidence
  double utu = 0;  // total transmission for diffuse incidence
};

StatusOr<SlabResult> SolveSlab(const SlabSpec& spec);

}  // namespace nacre::fast
