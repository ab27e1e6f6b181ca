// The process-wide shutdown flag every long planning loop polls.
#include <atomic>

#include "telerobot/error.hpp"
#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner {

namespace {
std::atomic<bool> g_stop_planning{false};
}  // namespace

void stop_planning() noexcept {
  g_stop_planning.store(true, std::memory_order_relaxed);
}

void check_planning_stopped() {
  if (g_stop_planning.load(std::memory_order_relaxed))
    throw Error(ErrorKind::unavailable, "shutting_down",
                "the server is shutting down; the plan was abandoned");
}

}  // namespace telerobot::planner
