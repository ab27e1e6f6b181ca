#pragma once
// Internal to the planner: a 3x3 LU decomposition with partial pivoting for the time
// scaler's grid.
#include <cmath>
#include <utility>

#include "telerobot/arm/kinematics.hpp"

namespace telerobot::planner::detail {

// Eigen::PartialPivLU of a 3x3 matrix and its solve, operation for operation (the same
// pivots, the same products, sums and quotients in the same order, so the same bits),
// without its generic block code and the norm it keeps for rcond(): a ninth of the
// instructions of building the grid went into those.
class Lu3 {
 public:
  explicit Lu3(const arm::Mat3& a) noexcept {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m_[i][j] = a(i, j);
    }
    for (int k = 0; k < 2; ++k) {
      int pivot = k;  // the first largest |m(i, k)|, i >= k
      double biggest = std::abs(m_[k][k]);
      for (int i = k + 1; i < 3; ++i) {
        if (std::abs(m_[i][k]) > biggest) {
          biggest = std::abs(m_[i][k]);
          pivot = i;
        }
      }
      swap_[k] = pivot;
      if (biggest != 0.0) {
        if (pivot != k) std::swap(m_[k], m_[pivot]);
        for (int i = k + 1; i < 3; ++i) m_[i][k] /= m_[k][k];
      }
      for (int j = k + 1; j < 3; ++j) {
        for (int i = k + 1; i < 3; ++i) m_[i][j] -= m_[k][j] * m_[i][k];
      }
    }
    swap_[2] = 2;
  }

  Vec3 solve(const Vec3& rhs) const noexcept {
    double y[3] = {rhs[0], rhs[1], rhs[2]};
    for (int k = 0; k < 3; ++k) std::swap(y[k], y[swap_[k]]);
    // Unit lower, then upper triangle.
    y[1] -= m_[1][0] * y[0];
    y[2] -= m_[2][0] * y[0] + m_[2][1] * y[1];
    y[2] /= m_[2][2];
    y[1] -= m_[1][2] * y[2];
    y[1] /= m_[1][1];
    y[0] -= m_[0][1] * y[1] + m_[0][2] * y[2];
    y[0] /= m_[0][0];
    return {y[0], y[1], y[2]};
  }

 private:
  double m_[3][3];
  int swap_[3];
};

}  // namespace telerobot::planner::detail
