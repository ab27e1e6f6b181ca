#pragma once
// The local controller: planner, real-time core and simulated arm wired together in
// wall-clock real time (for telerobotd).
#include <filesystem>
#include <memory>

#include "telerobot/control/controller_api.hpp"

namespace telerobot::control {

struct ControllerOptions {
  arm::RobotConfig robot;
  std::filesystem::path data_dir = "data";  // records go to data_dir/records
  std::size_t record_retention = 200;       // newest motions whose records are kept
  bool watchdog_stops_high_level = false;   // halt_live() also stops a running high-level motion
  int rt_priority = 80;                     // SCHED_FIFO priority; 0 asks for a normal thread
  int rt_cpu = -1;                          // CPU to pin the loop to, -1 for none
};

class Controller final : public ControllerApi {
 public:
  explicit Controller(ControllerOptions options);
  ~Controller() override;  // calls shutdown()

  // Starts the real-time thread and the non-real-time pump. Throws Error on failure.
  void start();
  // Brings the arm to rest, finishes the records, joins the threads. Idempotent.
  void shutdown();

  const arm::RobotConfig& robot() const override;
  StateSnapshot state() const override;
  PlanResult plan(const planner::MotionRequest& request) const override;
  MotionInfo start_motion(const planner::MotionRequest& request) override;
  IncrementAck submit_increment(const Increment& increment) override;
  void halt_live(const std::string& reason) override;
  void stop() override;
  void estop() override;
  void reset() override;
  std::vector<MotionInfo> motions() const override;
  std::optional<MotionInfo> motion(const std::string& id) const override;
  std::optional<std::filesystem::path> record_path(const std::string& id) const override;
  LoopMetrics metrics() const override;
  void set_telemetry_sink(TelemetrySink sink) override;
  void set_event_sink(EventSink sink) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace telerobot::control
