// Internal to model/fast. The grid's own single scattering at the user node pairs for one Fourier order
// (same kernel, extinction and truncation as the grid), which the solve subtracts from the grid's
// reflection before the exact single scattering replaces it, in BRDF units:
// ss(o, i) = sum over layers of K_r,m(o, i) C_r(o, i) + K_t,m(o, i) C_t(o, i). The depth factors C (path
// integrals through the specular environments) do not depend on the order, only on which sublayers it
// solved exactly (the same for most orders): they are made once per pattern. docs/model.md section 2.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "model/fast/internal/kernel_fourier.h"

namespace nacre::fast {

struct StackGrid;

class GridSingleScattering {
 public:
  // sg must outlive this. enabled false (FastModelOptions::exact_single_scattering off): every order's is 0.
  GridSingleScattering(const StackGrid& sg, bool enabled) : sg_(sg), enabled_(enabled) {}
  // The grid's single scattering (n_out x n_in) of order m's kernels km, given the sublayers that order
  // solved exactly (exact_depth, SolveOrder).
  Eigen::MatrixXd Of(const Kernels& km, const std::vector<char>& exact_depth);

 private:
  struct DepthFactors {
    std::vector<char> pattern;
    std::vector<std::array<Eigen::MatrixXd, 2>> c;  // per layer: C_r, C_t (n_out x n_in)
  };
  const DepthFactors& For(const std::vector<char>& pattern);
  const StackGrid& sg_;
  bool enabled_;
  std::vector<DepthFactors> depth_factors_;
};

}  // namespace nacre::fast
