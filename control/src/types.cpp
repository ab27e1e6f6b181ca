#include "telerobot/control/types.hpp"

namespace telerobot::control {

const char* to_string(ControllerState state) noexcept {
  switch (state) {
    case ControllerState::idle:
      return "idle";
    case ControllerState::running:
      return "running";
    case ControllerState::holding:
      return "holding";
    case ControllerState::stopping:
      return "stopping";
    case ControllerState::estop:
      return "estop";
    case ControllerState::fault:
      return "fault";
  }
  return "idle";
}

const char* to_string(MotionStatus status) noexcept {
  switch (status) {
    case MotionStatus::queued:
      return "queued";
    case MotionStatus::running:
      return "running";
    case MotionStatus::done:
      return "done";
    case MotionStatus::stopped:
      return "stopped";
    case MotionStatus::failed:
      return "failed";
  }
  return "failed";
}

}  // namespace telerobot::control
