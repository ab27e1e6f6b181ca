#pragma once
// The local controller: planner, real-time core and simulated arm wired together in
// wall-clock real time (for telerobotd), or stepped by hand (lockstep: tests, fuzzing).
#include <filesystem>
#include <memory>

#include "telerobot/control/controller_api.hpp"
#include "telerobot/control/motion_history.hpp"

namespace telerobot::control {

struct ControllerOptions {
  arm::RobotConfig robot;
  std::filesystem::path data_dir = "data";       // records go to data_dir/records
  std::size_t record_retention = 200;            // newest motions whose records are kept
  uint64_t record_retention_bytes = 2ull << 30;  // and at most this many bytes of records
  uint64_t record_max_bytes = 1ull << 30;        // one record's largest size (it then ends)
  std::size_t max_queued_increments = 256;       // live increments waiting; more are refused
  planner::RequestBounds bounds;                 // what one request may ask
  double approach_speed_m_s = 1e9;               // approach at min(this, the motion's velocity)
  bool watchdog_stops_high_level = false;        // halt_live() also stops a running high-level motion
  MotionInfoCodec motion_info_codec;             // summaries' file form; none: not persisted
  int rt_priority = 80;                          // SCHED_FIFO priority; 0 asks for a normal thread
  int rt_cpu = -1;                               // CPU to pin the loop to, -1 for none
  bool rt_require = false;                       // refuse to start without SCHED_FIFO and mlockall
  // No threads: the loop and the pump run only in step(), one cycle each (deterministic).
  bool lockstep = false;
};

class Controller final : public ControllerApi {
 public:
  explicit Controller(ControllerOptions options);
  ~Controller() override;  // calls shutdown()

  // Starts the real-time thread and the non-real-time pump. Throws Error on failure.
  void start();
  // Brings the arm to rest, finishes the records, joins the threads. Idempotent.
  void shutdown();
  // Lockstep only: runs `cycles` control cycles (pump, then loop), delivering telemetry,
  // events and when_taken() callbacks as the pump thread would.
  void step(std::size_t cycles = 1);

  const arm::RobotConfig& robot() const override;
  const planner::RequestBounds& bounds() const override;
  StateSnapshot state() const override;
  PlanResult plan(const planner::MotionRequest& request) const override;
  MotionInfo start_motion(const planner::MotionRequest& request, const Gate& gate = {}) override;
  IncrementAck submit_increment(const Increment& increment, const Gate& gate = {}) override;
  void halt_live(const std::string& reason) override;
  void stop() override;
  void estop() noexcept override;
  void reset() override;
  uint64_t loop_cycle() const noexcept override;
  void when_taken(std::function<void()> done, double timeout_s = 0.1) override;
  std::vector<MotionInfo> motions() const override;
  std::optional<MotionInfo> motion(const std::string& id) const override;
  std::optional<std::filesystem::path> record_path(const std::string& id) const override;
  LoopMetrics metrics() const override;
  void set_telemetry_sink(TelemetrySink sink) override;
  void set_event_sink(EventSink sink) override;

  // Where the real-time thread fell back to a normal thread, why (empty when SCHED_FIFO
  // and mlockall took effect or in lockstep).
  std::string realtime_warning() const;
  // True while the non-real-time pump runs its loop (for the liveness check).
  uint64_t pump_rounds() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace telerobot::control
