#include "model/fast/adding.h"

#include <Eigen/LU>

namespace nacre::fast {

void DoubleSymmetric(MatrixXd* r, MatrixXd* t) {
  const long n = r->rows();
  MatrixXd a = MatrixXd::Identity(n, n);
  a.noalias() -= (*r) * (*r);
  const MatrixXd x = a.partialPivLu().solve(*t);  // (I - R R)^-1 T
  const MatrixXd tr = (*t) * (*r);
  r->noalias() += tr * x;
  *t = (*t) * x;
}

void AddSymmetricOnTop(const MatrixXd& r, const MatrixXd& t, StackBelow* stack) {
  const long n = r.rows();
  MatrixXd a = MatrixXd::Identity(n, n);
  a.noalias() -= r * stack->r_top;
  const MatrixXd x = a.partialPivLu().solve(t);  // (I - R_b1 R_t2)^-1 T_d1
  const MatrixXd tr = t * stack->r_top;
  MatrixXd r_new = r;
  r_new.noalias() += tr * x;
  stack->r_top = std::move(r_new);
  if (stack->t_down.size() > 0) stack->t_down = stack->t_down * x;
}

void AddInterfaceOnTop(const VectorXd& r_above, const VectorXd& r_below, const VectorXd& t,
                       StackBelow* stack) {
  const long n = r_above.size();
  MatrixXd a = -(r_below.asDiagonal() * stack->r_top);
  a.diagonal().array() += 1.0;
  const MatrixXd x = a.partialPivLu().solve(MatrixXd(t.asDiagonal()));
  MatrixXd r_new = t.asDiagonal() * (stack->r_top * x);
  r_new.diagonal() += r_above;
  stack->r_top = std::move(r_new);
  if (stack->t_down.size() > 0) stack->t_down = stack->t_down * x;
  (void)n;
}

SlabOperators Add(const SlabOperators& s1, const SlabOperators& s2) {
  const long n = s1.r_top.rows();
  const MatrixXd id = MatrixXd::Identity(n, n);
  const MatrixXd x = (id - s1.r_bottom * s2.r_top).partialPivLu().solve(s1.t_down);
  const MatrixXd y = (id - s2.r_top * s1.r_bottom).partialPivLu().solve(s2.t_up);
  SlabOperators out;
  out.t_down = s2.t_down * x;
  out.r_top = s1.r_top + s1.t_up * (s2.r_top * x);
  out.t_up = s1.t_up * y;
  out.r_bottom = s2.r_bottom + s2.t_down * (s1.r_bottom * y);
  return out;
}

}  // namespace nacre::fast
