// The operators of one homogeneous, z-symmetric sublayer for one Fourier order, solved exactly in depth
// from the eigenvectors of its generator instead of by doubling (docs/model.md, "Thick sublayers").
//
// With u the downward and v the upward vectors of basic radiance at the grid nodes (transfer form),
//   du/dz = -A u + B v,   -dv/dz = -A v + B u,   A = diag(k) - F,
// s = u + v obeys s'' = P Q s with P = A + B, Q = A - B. In the basis scaled by W^(1/2) the matrices P and Q
// are symmetric (reciprocity), so with Q = L L^T the modes come from the symmetric eigenproblem of
// L^T P L; the modes exp(-lambda z) and exp(-lambda (d - z)) then give R and T for any thickness (d may be
// infinite) at the cost of a few doublings, where doubling from an optically thin start needs one step per
// factor of two in thickness.
//
// The zero-weight user nodes are not put in the eigenproblem (their rows and columns are 1e-12 of the
// rest, and an eigen decomposition is accurate to rounding of the largest entry). Instead:
//  - a viewing node's rows of R and T integrate its source function, the grid field scattered into it,
//    along its path: closed forms in the modes, with no division by a difference of exponents;
//  - an incidence node's columns follow from those rows by reciprocity, K(g, x) = K(x, g);
//  - the viewing x incidence entries add the particular solution of the grid field driven by the incident
//    beam exp(-k_i z) to the direct single scattering, and integrate it along the viewing path.
// Only incidence columns, viewing rows and the diagonal (the unscattered beams) of user nodes are ever
// read (see adding.h); their other entries are O(weight) and are returned as 0.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace nacre::fast {

enum class NodeRole { kGrid, kIncidence, kViewing };

struct GeneratorSlab {
  // On the nodes that exist in the sublayer: forward (F) and backward (B) scattering per unit thickness in
  // transfer form (columns carry the node weights), and the extinction k along each node.
  Eigen::MatrixXd f, b;
  Eigen::VectorXd k;
  Eigen::VectorXd w;           // node weights (grid weights; kUserWeight on user nodes)
  std::vector<NodeRole> role;  // per node
};

// Fills r and t (same node order) for a sublayer of thickness d. Returns false, leaving r and t alone,
// when the exact solution cannot be trusted and the caller must double instead: Q not positive definite
// (a conservative order, whose diffusion mode has lambda = 0), or lambda d < 1e-6 for some mode. An
// incidence beam in resonance with a mode (|lambda^2 - k_i^2| < 1e-6 of the larger) is solved at
// k_i (1 +- delta) off the resonance and averaged (error O(delta^2), delta >= 1e-3).
bool SolveSlabExactly(const GeneratorSlab& g, double d, Eigen::MatrixXd* r, Eigen::MatrixXd* t);

// A conservative order (the m = 0 order of a layer that does not absorb: Q is singular, its diffusion mode
// has lambda = 0, and SolveSlabExactly refuses it) of a finite sublayer: solved exactly at extinction
// k (1 + eps) and k (1 + 2 eps), which absorb, and extrapolated to eps = 0 (Richardson: the operators of a
// finite slab are analytic in eps, so 2 X(eps) - X(2 eps) = X(0) + O(eps^2)). They change on the scale
// eps tau^2 ~ 1 (tau the optical thickness along the least attenuated node), so eps = 1e-6 / max(1, tau^2),
// where the O(eps^2) truncation and the rounding of the two solves (which grows as eps falls) balance near
// 1e-10 (eigen_slab.cpp), and 10 times that if the diffusion mode is still too slow for SolveSlabExactly.
// Returns false, leaving r and t alone, when neither works (a thin sublayer: then doubling is cheap).
bool SolveConservativeSlab(const GeneratorSlab& g, double d, Eigen::MatrixXd* r, Eigen::MatrixXd* t);

}  // namespace nacre::fast
