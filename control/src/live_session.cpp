#include "live_session.hpp"

#include <cstdio>

#include "path_checks.hpp"
#include "telerobot/error.hpp"

namespace telerobot::control {
namespace {
// A live increment is a small step; anything larger is a mistake, not a command.
constexpr double kMaxIncrementM = 0.1;
}  // namespace

double check_increment_step(const Vec3& from, const Increment& increment) {
  const double step = (increment.position - from).norm();
  if (step > kMaxIncrementM) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "increment %llu moves %.3f m from the previous target; at most %.3f m per increment",
                  static_cast<unsigned long long>(increment.seq), step, kMaxIncrementM);
    throw Error(ErrorKind::unprocessable, "increment_too_large", msg);
  }
  return step;
}

LiveSession::LiveSession(const arm::Kinematics& kinematics, const core::SafetyZones& zones,
                         planner::JointLimits limits, double period_s, const JointArray& q0,
                         std::unique_ptr<SimulatedOperator> op)
    : zones_(zones), planner_(kinematics, limits, period_s), op_(std::move(op)) {
  planner_.reset(q0);
}

double LiveSession::accept(const Increment& increment, uint64_t cycle) {
  if (increment.seq <= last_seq_) {
    throw Error(ErrorKind::conflict, "stale_increment",
                "increment " + std::to_string(increment.seq) + " is not newer than " +
                    std::to_string(last_seq_) + "; seq must increase");
  }
  const Vec3 from = planner_.queued() > 0 ? last_target_ : planner_.position();
  const double step = check_increment_step(from, increment);
  check_increment_zones(zones_, from, increment);
  planner_.add(increment.seq, increment.position, increment.velocity_m_s,
               increment.policy == planner::Policy::move_and_wait);
  last_seq_ = increment.seq;
  ++accepted_;
  last_target_ = increment.position;
  last_activity_cycle_ = cycle;
  return step;
}

void LiveSession::note_reached(uint64_t base, std::vector<uint64_t>& done_now) {
  for (const auto& r : planner_.take_reached()) {
    if (planner_.committed() == 0) {
      done_now.push_back(r.seq);
      continue;
    }
    done_at_.emplace_back(base + r.sample, r.seq);
  }
}

void LiveSession::executed(int64_t last_index, std::vector<uint64_t>& done) {
  while (!done_at_.empty() && last_index >= static_cast<int64_t>(done_at_.front().first)) {
    done.push_back(done_at_.front().second);
    done_at_.pop_front();
  }
}

void LiveSession::done(uint64_t seq, uint64_t cycle) {
  done_seq_ = seq;
  if (op_) op_->finished(seq, cycle);
}

}  // namespace telerobot::control
