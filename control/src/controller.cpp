#include "telerobot/control/controller.hpp"

#include <pthread.h>
#include <sched.h>
#include <semaphore.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <ctime>
#include <mutex>
#include <thread>

#include "telerobot/control/local_loop.hpp"
#include "telerobot/control/motion_engine.hpp"
#include "telerobot/control/pi_mutex.hpp"
#include "telerobot/plant/simulated_arm.hpp"
#include "telerobot/rt/rt_thread.hpp"

namespace telerobot::control {
namespace {
// The real-time thread's clock (CLOCK_MONOTONIC), for the wire-to-cycle latency figures.
int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The pump's wake-up: a POSIX semaphore rather than std::counting_semaphore, whose timed wait
// in libstdc++ 12 spins on sched_yield before it sleeps (about 8 system calls a round, 500
// rounds a second, a microsecond each on this VM). sem_post takes no lock.
class Wake {
 public:
  Wake() noexcept { sem_init(&sem_, 0, 0); }
  ~Wake() { sem_destroy(&sem_); }
  Wake(const Wake&) = delete;
  Wake& operator=(const Wake&) = delete;
  void release() noexcept { sem_post(&sem_); }
  // Until released or `timeout` has passed.
  void wait_for(std::chrono::nanoseconds timeout) noexcept {
    timespec deadline{};
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    const int64_t ns = deadline.tv_nsec + timeout.count();
    deadline.tv_sec += static_cast<time_t>(ns / 1'000'000'000);
    deadline.tv_nsec = static_cast<long>(ns % 1'000'000'000);
    while (sem_clockwait(&sem_, CLOCK_MONOTONIC, &deadline) != 0 && errno == EINTR) {
    }
  }

 private:
  sem_t sem_{};
};
}  // namespace

struct Controller::Impl {
  explicit Impl(ControllerOptions o)
      : options(std::move(o)),
        local(options.robot, options.robot.home),
        engine(options.robot, *local.fifos, engine_options(options), local.loop.setpoint()),
        thread(local.loop, options.robot.control_period_s,
               rt::RtThreadOptions{options.rt_priority, options.rt_cpu,
                                   options.rt_priority > 0 || options.rt_require, options.rt_require}) {}

  static EngineOptions engine_options(const ControllerOptions& o) {
    EngineOptions e;
    e.records_dir = o.data_dir / "records";
    e.record_retention = o.record_retention;
    e.record_retention_bytes = o.record_retention_bytes;
    e.record_max_bytes = o.record_max_bytes;
    e.max_queued_increments = o.max_queued_increments;
    e.bounds = o.bounds;
    e.bounds.max_queued_increments = o.max_queued_increments;
    e.approach_speed_m_s = o.approach_speed_m_s;
    e.watchdog_stops_high_level = o.watchdog_stops_high_level;
    e.motion_info_codec = o.motion_info_codec;
    e.finish_records_later = !o.lockstep;  // the feeder never waits for a stalled disk
    return e;
  }

  // Sinks and callbacks run outside the lock: a slow consumer never holds up commands.
  void deliver(PumpOutput& out) {
    if (telemetry_sink && !out.telemetry.empty()) telemetry_sink(out.telemetry);
    if (event_sink) {
      for (const Event& e : out.events) event_sink(e);
    }
    for (auto& done : out.taken) {
      if (done) done();
    }
    out.telemetry.clear();
    out.events.clear();
    out.taken.clear();
  }

  void pump_loop() {
    PumpOutput out;
    while (!quit.load()) {
      {
        std::lock_guard lock(mutex);
        engine.pump(out);
      }
      deliver(out);
      rounds.fetch_add(1, std::memory_order_relaxed);
      // A round every 2 ms, or at once when an increment came in. An increment that comes
      // between the wake-up and the reset below is seen by the round that follows.
      wake.wait_for(std::chrono::milliseconds(2));
      woken.store(false, std::memory_order_release);
    }
  }

  void wake_pump() {
    if (!woken.exchange(true, std::memory_order_acq_rel)) wake.release();
  }

  ControllerOptions options;
  LocalLoop local;
  MotionEngine engine;
  rt::RtThread thread;
  // The engine's lock: the I/O threads and the SCHED_FIFO feeder both take it (pi_mutex.hpp).
  mutable PiMutex mutex;
  // The pump's wake-up, without a mutex: an I/O thread that held one and was preempted would
  // keep the SCHED_FIFO feeder waiting (a std::mutex has no priority inheritance).
  Wake wake;
  std::atomic<bool> woken{false};  // a release is pending
  std::thread pump;
  std::atomic<bool> quit{false};
  std::atomic<uint64_t> rounds{0};
  std::atomic<uint64_t> lockstep_cycles{0};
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
  if (impl_->options.lockstep) {
    impl_->started = true;
    return;
  }
  impl_->thread.start();
  impl_->started = true;
  impl_->pump = std::thread([this] { impl_->pump_loop(); });
  // The feeder keeps the loop's input FIFO ahead: when the loop runs real-time, so does the
  // feeder, just below it, so a busy machine does not starve it into late samples (it sleeps
  // between rounds and holds the engine's lock only briefly). Without the privilege it stays a
  // normal thread, as the loop does.
  if (impl_->thread.realtime()) {
    sched_param sp{};
    sp.sched_priority = std::max(1, impl_->options.rt_priority - 10);
    pthread_setschedparam(impl_->pump.native_handle(), SCHED_FIFO, &sp);
  }
}

void Controller::step(std::size_t cycles) {
  if (!impl_->options.lockstep) return;
  PumpOutput out;
  for (std::size_t k = 0; k < cycles; ++k) {
    bool ended = false;
    {
      std::lock_guard lock(impl_->mutex);
      const bool was_busy = impl_->engine.busy();
      impl_->engine.pump(out);
      ended = was_busy && !impl_->engine.busy();
      impl_->local.loop.cycle(rt::CycleTiming{});
    }
    // In lockstep a motion's summary is on disk when the step that ends it returns.
    if (ended) impl_->engine.settle_history(std::chrono::seconds(10));
    impl_->lockstep_cycles.fetch_add(1, std::memory_order_relaxed);
    impl_->rounds.fetch_add(1, std::memory_order_relaxed);
    impl_->deliver(out);
  }
}

void Controller::shutdown() {
  if (!impl_->started) return;
  const bool lockstep = impl_->options.lockstep;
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
    if (lockstep) {
      step(10);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  impl_->quit = true;
  if (impl_->pump.joinable()) impl_->pump.join();
  PumpOutput out;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->engine.finish_all("controller shut down", out);
  }
  impl_->deliver(out);
  if (!lockstep) impl_->thread.stop();
  impl_->started = false;
}

const arm::RobotConfig& Controller::robot() const {
  return impl_->options.robot;
}

const planner::RequestBounds& Controller::bounds() const {
  return impl_->engine.bounds();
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

MotionInfo Controller::start_motion(const planner::MotionRequest& request, const Gate& gate) {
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
  if (gate) gate();
  return impl_->engine.start_motion(request, std::move(plan));
}

IncrementAck Controller::submit_increment(const Increment& increment, const Gate& gate) {
  const int64_t arrival = monotonic_ns();
  IncrementAck ack;
  {
    std::lock_guard lock(impl_->mutex);
    if (gate) gate();
    ack = impl_->engine.submit_increment(increment, arrival);
  }
  impl_->wake_pump();  // plan it now, not at the pump's next round
  return ack;
}

void Controller::halt_live(const std::string& reason) {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.halt_live(reason);
}

void Controller::stop() {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.stop();
}

void Controller::estop() noexcept {
  // The estop line is an atomic in the FIFOs: raising it needs no lock, it wakes the loop to
  // zero the servo commands at once, and the pump marks the running motion as stopped by it.
  rt::raise_estop(*impl_->local.fifos, monotonic_ns());
}

void Controller::reset() {
  std::lock_guard lock(impl_->mutex);
  impl_->engine.reset();
}

uint64_t Controller::loop_cycle() const noexcept {
  if (impl_->options.lockstep) return impl_->lockstep_cycles.load(std::memory_order_relaxed);
  return impl_->thread.stats().cycles.load(std::memory_order_relaxed);
}

void Controller::when_taken(std::function<void()> done, double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                             std::chrono::duration<double>(std::max(0.0, timeout_s)));
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->started) {
      impl_->engine.when_taken(std::move(done), deadline);
      return;
    }
  }
  if (done) done();  // nothing will pump: answer now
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
  m.cycles = loop_cycle();
  m.deadline_misses = s.deadline_misses.load();
  m.skipped_periods = s.skipped_periods.load();
  m.realtime_scheduling = impl_->thread.realtime();
  {
    std::lock_guard lock(impl_->mutex);
    m.underruns = impl_->engine.underruns();
    m.late_sample_stops = impl_->engine.late_sample_stops();
    m.record_failures = impl_->engine.record_failures();
    const MotionHistory::Backlog backlog = impl_->engine.history_backlog();
    m.summaries_waiting = backlog.jobs;
    m.summaries_oldest_wait_s = backlog.oldest_wait_s;
  }
  {
    const plant::MujocoDiagnostics d = plant::mujoco_diagnostics();
    m.plant_warnings = d.warnings;
    m.plant_errors = d.errors;
  }
  auto fill = [](const rt::MicrosecondHistogram& h, Percentiles& p) {
    p.p50 = h.quantile_us(0.5);
    p.p99 = h.quantile_us(0.99);
    p.p999 = h.quantile_us(0.999);
    p.max = h.max_us();
  };
  fill(s.wake_latency, m.wake_latency_us);
  fill(s.compute, m.compute_us);
  fill(s.increment_to_cycle, m.increment_to_cycle_us);
  fill(s.estop_to_cycle, m.estop_to_cycle_us);
  m.increment_to_cycle_samples = s.increment_to_cycle.count();
  m.estop_to_cycle_samples = s.estop_to_cycle.count();
  m.estops_between_cycles = s.estops_between_cycles.load(std::memory_order_relaxed);
  return m;
}

void Controller::set_telemetry_sink(TelemetrySink sink) {
  impl_->telemetry_sink = std::move(sink);
}
void Controller::set_event_sink(EventSink sink) {
  impl_->event_sink = std::move(sink);
}

std::string Controller::realtime_warning() const {
  return impl_->options.lockstep ? std::string() : impl_->thread.warning();
}

uint64_t Controller::pump_rounds() const noexcept {
  return impl_->rounds.load(std::memory_order_relaxed);
}

}  // namespace telerobot::control
