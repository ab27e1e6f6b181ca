#include "live_watchdog.hpp"

#include <spdlog/spdlog.h>
#include <boost/asio/post.hpp>
#include <nlohmann/json.hpp>

#include "metrics.hpp"
#include "stream_hub.hpp"

namespace telerobot::server {
namespace {
constexpr auto kTick = std::chrono::milliseconds(20);
}

LiveWatchdog::LiveWatchdog(boost::asio::any_io_executor executor, control::ControllerApi& controller,
                           StreamHub& hub, Metrics& metrics, double timeout_s)
    : strand_(boost::asio::make_strand(executor)),
      timer_(strand_),
      controller_(controller),
      hub_(hub),
      metrics_(metrics),
      timeout_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s))) {}

void LiveWatchdog::start(std::function<void()> housekeeping) {
  housekeeping_ = std::move(housekeeping);
  boost::asio::post(strand_, [this] { arm_timer(); });
}

void LiveWatchdog::stop() {
  boost::asio::post(strand_, [this] {
    stopped_ = true;
    timer_.cancel();
  });
}

void LiveWatchdog::note_activity(uint64_t stream_id) {
  std::lock_guard lock(mutex_);
  last_activity_ = Clock::now();
  tripped_ = false;
  if (stream_id != 0) live_streams_.insert(stream_id);
}

void LiveWatchdog::stream_closed(uint64_t stream_id) {
  bool was_live = false;
  {
    std::lock_guard lock(mutex_);
    was_live = live_streams_.erase(stream_id) > 0;
  }
  if (was_live && executing()) trip("the operator's stream closed while increments were executing");
}

bool LiveWatchdog::executing() const {
  // Only increments a client streams need a live operator; a motion started with a request
  // (high or low mode) was verified whole and runs on by itself (supervisory control).
  const auto s = controller_.state();
  return s.live_session && (s.queued_increments > 0 || s.controller == control::ControllerState::running);
}

void LiveWatchdog::trip(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (tripped_) return;
    tripped_ = true;
  }
  spdlog::warn("watchdog: {}", reason);
  ++metrics_.watchdog_trips;
  const auto s = controller_.state();
  try {
    controller_.halt_live(reason);
  } catch (const std::exception& e) {
    spdlog::error("watchdog: halt_live failed: {}", e.what());
  }
  if (!controller_emits_event_) {
    nlohmann::json ev{{"type", "event"}, {"event", "watchdog"}, {"message", reason}};
    ev["motion_id"] = s.motion_id ? nlohmann::json(*s.motion_id) : nlohmann::json(nullptr);
    hub_.broadcast(ev.dump());
  }
}

void LiveWatchdog::arm_timer() {
  if (stopped_) return;
  timer_.expires_after(kTick);
  timer_.async_wait([this](boost::system::error_code ec) {
    if (ec || stopped_) return;
    if (housekeeping_) housekeeping_();
    bool silent = false;
    {
      std::lock_guard lock(mutex_);
      silent = !tripped_ && Clock::now() - last_activity_ > timeout_;
    }
    if (silent && executing()) trip("no increment or heartbeat arrived within the watchdog time");
    arm_timer();
  });
}

}  // namespace telerobot::server
