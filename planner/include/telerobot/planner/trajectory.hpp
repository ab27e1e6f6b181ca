#pragma once
// A planned trajectory sampled at the control period: what goes into FIFO_INPUT.
#include <vector>

#include "telerobot/planner/motion_request.hpp"

namespace telerobot::planner {

struct Trajectory {
  double period_s = 0.001;
  std::vector<JointArray> q;   // rad, one per control cycle
  std::vector<JointArray> qd;  // rad/s, (q[k+1]-q[k])/period, zero at the end
  std::vector<Vec3> x;         // m, planned end-effector point of each sample
  double path_length_m = 0.0;
  std::vector<Vec3> corners;               // the sharp corners the path rounds (high mode)
  std::vector<double> corner_deviation_m;  // distance from the path to each corner

  std::size_t size() const noexcept { return q.size(); }
  double duration_s() const noexcept {
    return q.empty() ? 0.0 : static_cast<double>(q.size() - 1) * period_s;
  }
};

}  // namespace telerobot::planner
