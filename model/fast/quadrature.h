// Direction quadrature of the fast model's adding-doubling: nodes and weights in the Snell invariant
// s = n sin(theta), which is the same in every layer of a stack of planar layers. Using s instead of the
// cosine of one medium makes every smooth interface diagonal (a direction keeps its node when it crosses)
// and, with "basic radiance" L / n^2, makes the flux measure s ds = n^2 mu dmu the same in every medium, so
// that interfaces carry no n^2 factors and reciprocity is plain symmetry of the kernels.
//
// The s axis is cut at 1 (the escape cone of air) and at each layer's index: between two consecutive
// breakpoints b_{k-1} < b_k, nodes are Gauss–Legendre in t = sqrt(b_k^2 - s^2), so that a medium of index
// b_k sees Gauss nodes in its own cosine (t = b_k mu) and the escape segment [0, 1] sees Gauss nodes in the
// cosine of air (the split at the critical angle of Prahl's adding-doubling, for any number of media).
// The weight of a node is its share of the measure: sum of weights over [0, b] = b^2 / 2.
#pragma once

#include <vector>

namespace nacre::fast {

// Gauss–Legendre nodes and weights on [a, b].
void GaussLegendre(int n, double a, double b, std::vector<double>* x, std::vector<double>* w);

// The nodes of one solve: grid nodes (with weights) followed by zero-weight "user" nodes at the exact
// directions of a request (weight kUserWeight, negligible but non-zero so that transfer matrices keep the
// response to them; see adding.h).
struct DirectionGrid {
  std::vector<double> s;  // Snell invariant of each node
  std::vector<double> w;  // measure s ds of each node
  int num_grid = 0;       // nodes [0, num_grid) are quadrature nodes, the rest user nodes
  int num_escape = 0;     // grid nodes [0, num_escape) have s < 1 (they reach air)

  int size() const { return static_cast<int>(s.size()); }
  // Cosine of node k in a medium of index n; 0 when the direction does not exist there (s >= n).
  double Mu(int k, double n) const;
  bool ExistsIn(int k, double n) const { return s[k] < n; }
  int AddUserNode(double s_user);
};

inline constexpr double kUserWeight = 1e-12;

// Builds the grid for media indices `indices` (values <= 1 add nothing): `n_escape` nodes on [0, 1] and
// `n_trapped` nodes on each segment above 1, up to the largest index.
DirectionGrid MakeDirectionGrid(const std::vector<double>& indices, int n_escape, int n_trapped);

}  // namespace nacre::fast
