// Internal to model/fast. The order-0 Fourier coefficient in the azimuth of the Henyey–Greenstein phase
// function (its mean over the azimuth difference of two directions), exactly, for a solve that needs
// only order 0 and so no azimuth samples (slab.h: totals are azimuthal integrals).
//
// With the two directions' z components' product z (signed: > 0 when both go the same way, < 0 for a
// reflection) and the product of their sines r >= 0, cos(scattering angle) = z + r cos(dphi), and
//   h0 = (1/2pi) int_0^2pi HG(g, z + r cos dphi) ddphi = (1 - g^2) E(m) / (2 pi^2 (a - b) sqrt(a + b)),
// a = 1 + g^2 - 2 g z, b = 2 |g| r, m = 2b / (a + b), from int_0^pi (a - b cos x)^(-3/2) dx =
// 2 E(m) / ((a - b) sqrt(a + b)) (Gradshteyn & Ryzhik, Table of Integrals (7th ed.), 2.571.5 with 8.112;
// E the complete elliptic integral of the second kind, parameter m = k^2). b = 0 gives HG(g, z).
#pragma once

namespace nacre::fast {

// E(m) for m in [0, 1], given m and 1 - m (passed apart so that 1 - m keeps its digits near m = 1), by
// the arithmetic-geometric mean (Abramowitz & Stegun, Handbook of Mathematical Functions, 17.6).
double CompleteEllipticE(double m, double one_minus_m);

// h0 per steradian (it integrates to 1 over the sphere with the other direction's azimuth averaged):
// z, r as above (|z| + r <= 1).
double HenyeyGreensteinOrderZero(double g, double z, double r);

}  // namespace nacre::fast
