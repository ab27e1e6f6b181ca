#include "telerobot/control/controller.hpp"

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "telerobot/control/local_loop.hpp"
#include "telerobot/control/motion_engine.hpp"
#include "telerobot/rt/rt_thread.hpp"

namespace telerobot::control {

struct Controller::Impl {
  explicit Impl(ControllerOptions o)
      : options(std::move(o)),
        local(options.robot, options.robot.home),
        engine(options.robot, *local.fifos, engine_options(options), local.loop.setpoint()),
        thread(local.loop, options.robot.control_period_s,
               rt::RtThreadOptions{options.rt_priority, options.rt_cpu, options.rt_priority > 0, false}) {}

  static EngineOptions engine_options(const ControllerOptions& o) {
    EngineOptions e;
    e.records_dir = o.data_dir / "records";
    e.record_retention = o.record_retention;
    e.watchdog_stops_high_level = o.watchdog_stops_high_level;
    return e;
  }

  void pump_loop() {
    PumpOutput out;
    while (!quit.load()) {
      out.telemetry.clear();
      out.events.clear();
      {
        std::lock_guard lock(mutex);
        engine.pump(out);
      }
      // Sinks run outside the lock: a slow consumer never holds up commands.
      if (telemetry_sink && !out.telemetry.empty()) telemetry_sink(out.telemetry);
      if (event_sink) {
        for (const Event& e : out.events) event_sink(e);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  ControllerOptions options;
  LocalLoop local;
  MotionEngine engine;
  rt::RtThread thread;
  mutable std::mutex mutex;
  std::thread pump;
  std::atomic<bool> quit{false};
  bool started = false;
  TelemetrySink telemetry_sink;
  EventSink event_sink;
};

Controller::Controller(ControllerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

Controller::~Controller() {
  shutdown();
}

void Controller::start() {
  if (impl_->started) return;
  impl_->thread.start();
  impl_->started = true;
  impl_->pump = std::thread([this] { impl_->pump_loop(); });
}

void Controller::shutdown() {
  if (!impl_->started) return;
  // Bring the arm to rest first, then close the records, then stop the threads.
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->engine.busy()) impl_->engine.stop("controller shutting down");
  }
  for (int i = 0; i < 300; ++i) {
    {
      std::lock_guard lock(impl_->mutex);
      if (!impl_->engine.busy()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  impl_->quit = true;
  impl_->pump.join();
  {
    std::lock_guard lock(impl_->mutex);
    impl_->engine.finish_all("controller shut down");
  }
  impl_->thread.stop();
  impl_->started = false;
}

const arm::RobotConfig& Controller::robot() const {
  return impl_->options.robot;
}

StateSnapshot Controller::state() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->engine.state();
}

PlanResult Controller::plan(const planner::MotionRequest& request) const {
  JointArray from;
  {
    std::lock_guard lock(impl_->mutex);
    from = impl_->engine.hold_position();
  }
  return impl_->engine.plan(request, from);  // planning is const: outside the lock
}

MotionInfo Controller::start_motion(const planner::MotionRequest& request) {
  JointArray from;
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->engine.busy()) {
      throw Error(ErrorKind::conflict, "motion_running",
                  "a motion is running; wait for it to end or stop it");
    }
    from = impl_->engine.hold_position();
  }
  PlanResult plan = impl_->engine.plan(request, from);
  std::lock_guard lock(impl_->mutex);
  const JointArray now = impl_->engine.hold_position();
  for (std::size_t i = 0; i < 3; ++i) {
    if (std::abs(now[i] - from[i]) > 1e-9) {
      throw Error(ErrorKind::conflict, "motion_running",
                  "the arm moved while the motion was planned; try again");
    }
  }
  return impl_->engine.start_motion(request, std::move(plan));
}

IncrementAck Controller::submit_increment(const Increment& increment) {
  std::lock_guard lock(impl_->mutex);
  return impl_->engine.submit_increment(increment);
}

void Controller::halt_live(const std::string& reason) {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.halt_live(reason);
}

void Controller::stop() {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.stop();
}

void Controller::estop() {
  // The estop line is an atomic in the FIFOs: raising it needs no lock.
  impl_->local.fifos->estop_requests.fetch_add(1, std::memory_order_release);
  std::lock_guard lock(impl_->mutex);
  impl_->engine.note_estop();
}

void Controller::reset() {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.reset();
}

std::vector<MotionInfo> Controller::motions() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->engine.motions();
}

std::optional<MotionInfo> Controller::motion(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  return impl_->engine.motion(id);
}

std::optional<std::filesystem::path> Controller::record_path(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  return impl_->engine.record_path(id);
}

LoopMetrics Controller::metrics() const {
  const rt::LoopStats& s = impl_->thread.stats();
  LoopMetrics m;
  m.period_s = impl_->options.robot.control_period_s;
  m.cycles = s.cycles.load();
  m.deadline_misses = s.deadline_misses.load();
  m.skipped_periods = s.skipped_periods.load();
  m.realtime_scheduling = impl_->thread.realtime();
  {
    std::lock_guard lock(impl_->mutex);
    m.underruns = impl_->engine.underruns();
  }
  auto fill = [](const rt::MicrosecondHistogram& h, Percentiles& p) {
    p.p50 = h.quantile_us(0.5);
    p.p99 = h.quantile_us(0.99);
    p.p999 = h.quantile_us(0.999);
    p.max = h.max_us();
  };
  fill(s.wake_latency, m.wake_latency_us);
  fill(s.compute, m.compute_us);
  return m;
}

void Controller::set_telemetry_sink(TelemetrySink sink) {
  impl_->telemetry_sink = std::move(sink);
}
void Controller::set_event_sink(EventSink sink) {
  impl_->event_sink = std::move(sink);
}

}  // namespace telerobot::control
