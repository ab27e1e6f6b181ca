#pragma once
// Private: the state of the motion the engine runs, shared by motion_engine.cpp and
// motion_engine_live.cpp.
#include <deque>
#include <memory>
#include <optional>

#include "telerobot/control/motion_engine.hpp"

namespace telerobot::control {

struct MotionEngine::Active {
  Active(double period, planner::JointLimits limits) : summary(period, limits) {}
  MotionInfo info;
  uint32_t tag = 0;
  bool live = false;                  // samples after the approach come from the live planner
  std::vector<rt::Setpoint> samples;  // precomputed: approach (+ the motion in high mode)
  std::size_t main_start = 0;         // first index of the motion proper
  std::size_t pushed = 0;             // samples pushed into FIFO_INPUT
  std::optional<planner::LivePlanner> live_planner;
  std::optional<planner::LiveSample> tail;  // held back until its successor gives its velocity
  int64_t awaited_arrival_ns = 0;           // arrival of the increment the arm waits for (latency figures)
  std::unique_ptr<SimulatedOperator> op;
  std::deque<std::pair<uint64_t, uint64_t>> done_at;  // (stream index, seq)
  std::vector<int> increments;
  std::vector<Vec3> waypoints;
  std::vector<double> corner_deviation;
  std::unique_ptr<RecordWriter> record;
  SummaryAccumulator summary;
  bool started = false;
  uint64_t start_cycle = 0;
  bool main_begun = false;
  int64_t last_index = -1;
  bool samples_done = false;
  uint64_t samples_done_cycle = 0;
  std::size_t settled_cycles = 0;  // summary cycles when the arm last came to rest at the end
  bool settled = false;
  uint64_t last_activity_cycle = 0;
  uint64_t last_seq = 0;
  uint64_t accepted = 0;  // increments taken (client sessions)
  uint64_t done_seq = 0;
  bool stopping = false;
  std::string stop_message;
  Vec3 last_target = Vec3::Zero();
  double progress_sent = 0.0;   // progress last announced
  uint64_t progress_cycle = 0;  // and when
};

}  // namespace telerobot::control
