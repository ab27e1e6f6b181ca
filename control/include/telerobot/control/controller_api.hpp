#pragma once
// The local controller as its users see it: the server's adapters call only this.
// All methods are thread safe and called from non-real-time threads. Errors are
// telerobot::Error with the API's code; a call that throws changes nothing.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/control/types.hpp"
#include "telerobot/error.hpp"

namespace telerobot::control {

class ControllerApi {
 public:
  virtual ~ControllerApi() = default;

  // Called under the controller's own lock right before a command takes effect, so that a
  // check (the operator lock) and the command are one atomic step. Throws to refuse.
  using Gate = std::function<void()>;

  virtual const arm::RobotConfig& robot() const = 0;
  // What one request may ask of the robot (the parsers check every number against it).
  virtual const planner::RequestBounds& bounds() const = 0;
  virtual StateSnapshot state() const = 0;

  // Plans without moving (from where the arm is now). Throws Error invalid/unprocessable.
  // Slow (milliseconds to seconds): never call it from a thread that must stay responsive.
  virtual PlanResult plan(const planner::MotionRequest& request) const = 0;
  // Plans and executes. Throws conflict while a motion runs or in estop/fault. `gate` runs
  // after planning, atomically with the start.
  virtual MotionInfo start_motion(const planner::MotionRequest& request, const Gate& gate = {}) = 0;
  // A live increment (low-level supervisory control from a client).
  virtual IncrementAck submit_increment(const Increment& increment, const Gate& gate = {}) = 0;
  // Live increments: decelerate to rest within limits, never past the last one received,
  // and drop the queue; `reason` goes into the `watchdog` event. High-level motions go on
  // unless the controller was configured to stop them too.
  virtual void halt_live(const std::string& reason) = 0;

  virtual void stop() = 0;  // controlled stop, then hold
  // Zero velocity commands from the loop's next period. Raises the loop's estop line first
  // and takes no lock: callable at any time from any thread, never blocks.
  virtual void estop() noexcept = 0;
  virtual void reset() = 0;  // leave estop/fault; no-op otherwise
  // The loop's own cycle counter (lock free).
  virtual uint64_t loop_cycle() const noexcept = 0;
  // Calls `done` once the loop has taken every command and estop issued before this call,
  // or after `timeout_s`. `done` runs on the controller's non-real-time thread without any
  // lock held and must not block. Never throws; at shutdown pending calls run at once.
  virtual void when_taken(std::function<void()> done, double timeout_s = 0.1) = 0;

  virtual std::vector<MotionInfo> motions() const = 0;
  virtual std::optional<MotionInfo> motion(const std::string& id) const = 0;
  // Where the CSV record of a known motion is (complete once the motion has ended; growing
  // while it runs); no file operation is made, so the file may be gone (retention).
  virtual std::optional<std::filesystem::path> record_path(const std::string& id) const = 0;

  virtual LoopMetrics metrics() const = 0;

  // Sinks are called from the controller's publisher thread; they must not block
  // (copy and hand off). Set them before start().
  using TelemetrySink = std::function<void(std::span<const TelemetrySample>)>;
  using EventSink = std::function<void(const Event&)>;
  virtual void set_telemetry_sink(TelemetrySink sink) = 0;
  virtual void set_event_sink(EventSink sink) = 0;
};

}  // namespace telerobot::control
