#pragma once
// The local controller as its users see it: the server's adapters call only this.
// All methods are thread safe and called from non-real-time threads. Errors are
// telerobot::Error with the API's code; a call that throws changes nothing.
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

  virtual const arm::RobotConfig& robot() const = 0;
  virtual StateSnapshot state() const = 0;

  // Plans without moving (from where the arm is now). Throws Error invalid/unprocessable.
  virtual PlanResult plan(const planner::MotionRequest& request) const = 0;
  // Plans and executes. Throws conflict while a motion runs or in estop/fault.
  virtual MotionInfo start_motion(const planner::MotionRequest& request) = 0;
  // A live increment (low-level supervisory control from a client).
  virtual IncrementAck submit_increment(const Increment& increment) = 0;
  // Live increments: decelerate to rest within limits, never past the last one received,
  // and drop the queue; `reason` goes into the `watchdog` event. High-level motions go on
  // unless the controller was configured to stop them too.
  virtual void halt_live(const std::string& reason) = 0;

  virtual void stop() = 0;   // controlled stop, then hold
  virtual void estop() = 0;  // zero velocity commands within one period
  virtual void reset() = 0;  // leave estop/fault; throws conflict otherwise? no: no-op when not in estop

  virtual std::vector<MotionInfo> motions() const = 0;
  virtual std::optional<MotionInfo> motion(const std::string& id) const = 0;
  // The CSV record of a motion (complete once the motion has ended; growing while it runs).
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
