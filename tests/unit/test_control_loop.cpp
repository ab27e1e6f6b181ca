// The control loop driven by synthetic time against an ideal servo: tracking, hold (RT5),
// streaming, controlled stop, estop, reset and faults.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <thread>

#include "telerobot/rt/control_loop.hpp"
#include "telerobot/rt/rt_thread.hpp"

using namespace telerobot::rt;

namespace {

// An ideal velocity servo: the joint turns at exactly the commanded (quantised) velocity.
class IdealServo : public ServoInterface {
 public:
  explicit IdealServo(const LoopConfig& c) : config_(c) {}
  void read_counts(CountArray& counts) noexcept override {
    for (std::size_t i = 0; i < kJoints; ++i) {
      counts[i] =
          std::llround(q[i] * static_cast<double>(config_.encoder_counts_per_rev) / (2.0 * std::numbers::pi));
    }
  }
  void write_dac(const DacArray& codes) noexcept override {
    const double scale = config_.dac_full_scale_rad_s / ((1 << (config_.dac_bits - 1)) - 1);
    for (std::size_t i = 0; i < kJoints; ++i) v[i] = codes[i] * scale;
    last_codes = codes;
  }
  void advance(double period_s) noexcept override {
    for (std::size_t i = 0; i < kJoints; ++i) q[i] += v[i] * period_s;
  }
  JointArray q{0.0, 1.0, -1.5};
  JointArray v{};
  DacArray last_codes{};

 private:
  LoopConfig config_;
};

LoopConfig test_config() {
  LoopConfig c;
  c.kp_per_s = {100, 100, 100};
  c.ki_per_s2 = {600, 600, 600};
  c.q_min = {-2.6, -0.5, -2.6};
  c.q_max = {2.6, 2.0, -0.17};
  c.max_velocity = {1.5, 1.5, 1.5};
  c.max_acceleration = {5, 5, 5};
  return c;
}

struct Rig {
  Rig()
      : config(test_config()),
        servo(config),
        fifos(std::make_unique<LoopFifos>()),
        loop(config, servo, *fifos) {
    loop.initialise();
  }
  Measurement cycle() {
    loop.cycle(CycleTiming{});
    Measurement m;
    last_ok = fifos->output.pop(m);
    return m;
  }
  // A ramp on joint 1 at `velocity` rad/s for n samples, starting at the current setpoint.
  // A ramp at `velocity`; its last sample at rest (a motion ends at rest) unless more follow.
  void push_ramp(uint32_t tag, uint32_t first, uint32_t n, double velocity, bool more_follow = false) {
    for (uint32_t k = 0; k < n; ++k) {
      Setpoint s;
      s.q = start;
      s.q[0] += velocity * config.period_s * (first + k);
      s.qd = {k + 1 == n && !more_follow ? 0.0 : velocity, 0, 0};
      s.motion_tag = tag;
      s.index = first + k;
      ASSERT_TRUE(fifos->input.push(s));
    }
  }
  LoopConfig config;
  IdealServo servo;
  std::unique_ptr<LoopFifos> fifos;
  ControlLoop loop;
  JointArray start{0.0, 1.0, -1.5};
  bool last_ok = false;
};

}  // namespace

TEST(ControlLoop, HoldsWhereTheArmIsBeforeAnyCommand) {
  Rig rig;
  for (int k = 0; k < 100; ++k) {
    const Measurement m = rig.cycle();
    EXPECT_EQ(m.mode, LoopMode::hold);
  }
  EXPECT_NEAR(rig.servo.q[1], 1.0, 1e-5);
}

TEST(ControlLoop, TracksAStartedMotionAndHoldsTheLastSetpointAfterIt) {
  Rig rig;
  rig.push_ramp(1, 0, 500, 0.5);
  rig.fifos->command.push({CommandType::start, 1, 500, 0.001});
  double worst = 0.0;
  Measurement m;
  for (int k = 0; k < 500; ++k) {
    m = rig.cycle();
    EXPECT_EQ(m.index, static_cast<uint32_t>(k));
    worst = std::max(worst, std::abs(m.q_ref[0] - m.q[0]));
  }
  EXPECT_TRUE(m.flags & kMotionEnd);
  EXPECT_EQ(m.mode, LoopMode::hold);
  EXPECT_LT(worst, 2e-3);
  for (int k = 0; k < 300; ++k) m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::hold);
  EXPECT_NEAR(rig.servo.q[0], 0.5 * 0.499, 1e-4);  // RT5: stabilised at the last sample
  EXPECT_EQ(rig.loop.underruns(), 0u);
}

TEST(ControlLoop, PicksUpANewCommandWithinOnePeriod) {
  Rig rig;
  rig.cycle();
  rig.push_ramp(1, 0, 10, 0.5);
  rig.fifos->command.push({CommandType::start, 1, 10, 0.001});
  const Measurement m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::track);
  EXPECT_EQ(m.index, 0u);
}

TEST(ControlLoop, StreamsAMotionLongerThanTheInputFifoWithoutAGap) {
  Rig rig;
  const uint32_t total = 3 * static_cast<uint32_t>(kInputCapacity);
  uint32_t pushed = 0;
  auto top_up = [&] {
    uint32_t fresh = 0;
    while (pushed < total && rig.fifos->input.write_available() > 0) {
      rig.push_ramp(1, pushed, 1, 0.1, pushed + 1 < total);
      ++pushed;
      ++fresh;
    }
    if (fresh) rig.fifos->command.push({CommandType::start, 1, fresh, 0.001});
  };
  top_up();
  uint32_t expected = 0;
  for (uint32_t k = 0; k < total; ++k) {
    const Measurement m = rig.cycle();
    EXPECT_EQ(m.index, expected++);
    if (k % 100 == 0) top_up();
  }
  EXPECT_EQ(rig.loop.underruns(), 0u);
}

TEST(ControlLoop, ControlledStopDeceleratesWithinLimitsAndHolds) {
  Rig rig;
  rig.push_ramp(1, 0, 2000, 1.0);
  rig.fifos->command.push({CommandType::start, 1, 2000, 0.001});
  for (int k = 0; k < 300; ++k) rig.cycle();
  rig.fifos->command.push({CommandType::stop, 0, 0, 0.0});
  double previous_v = 1.0, worst_decel = 0.0;
  Measurement m;
  int cycles = 0;
  do {
    m = rig.cycle();
    worst_decel = std::max(worst_decel, (previous_v - m.qd_ref[0]) / 0.001);
    previous_v = m.qd_ref[0];
    ++cycles;
  } while (m.mode == LoopMode::stopping && cycles < 1000);
  EXPECT_EQ(m.mode, LoopMode::hold);
  EXPECT_LE(worst_decel, 5.0 + 1e-9);
  EXPECT_NEAR(cycles, 200, 2);  // 1 rad/s at 5 rad/s^2
  // The rest of the stopped motion is discarded: it never resumes.
  for (int k = 0; k < 100; ++k) m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::hold);
}

TEST(ControlLoop, EstopZeroesVelocityCommandsInTheNextCycleAndOnlyResetLeavesIt) {
  Rig rig;
  rig.push_ramp(1, 0, 2000, 1.0);
  rig.fifos->command.push({CommandType::start, 1, 2000, 0.001});
  for (int k = 0; k < 100; ++k) rig.cycle();
  EXPECT_NE(rig.servo.last_codes[0], 0);
  rig.fifos->estop_requests.fetch_add(1);
  Measurement m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::estop);
  EXPECT_EQ(rig.servo.last_codes, (DacArray{0, 0, 0}));
  // A start does not leave estop.
  rig.push_ramp(2, 0, 10, 0.1);
  rig.fifos->command.push({CommandType::start, 2, 10, 0.001});
  m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::estop);
  rig.fifos->command.push({CommandType::reset, 0, 0, 0.0});
  m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::hold);
  EXPECT_NEAR(m.q_ref[0], m.q[0], 1e-12);  // holds where it stopped, no jump back
}

TEST(ControlLoop, FaultsAndZeroesCommandsOnAFollowingErrorBeyondTheLimit) {
  Rig rig;
  rig.cycle();
  rig.servo.q[1] += 0.2;  // something pushed the joint away
  const Measurement m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::fault);
  EXPECT_EQ(rig.servo.last_codes, (DacArray{0, 0, 0}));
}

TEST(ControlLoop, CountsAnUnderrunAndHoldsWhenTheProducerIsLate) {
  Rig rig;
  rig.push_ramp(1, 0, 5, 0.1);
  rig.fifos->command.push({CommandType::start, 1, 10, 0.001});
  for (int k = 0; k < 8; ++k) rig.cycle();
  EXPECT_EQ(rig.loop.underruns(), 3u);
}

TEST(ControlLoop, SamplesOfAnEstoppedMotionDoNotDelayTheNextOne) {
  Rig rig;
  const uint32_t stale = static_cast<uint32_t>(kInputCapacity) - 10;
  rig.push_ramp(1, 0, stale, 0.2);
  rig.fifos->command.push({CommandType::start, 1, stale, 0.001});
  for (int k = 0; k < 10; ++k) rig.cycle();
  rig.fifos->estop_requests.fetch_add(1);
  rig.cycle();
  rig.fifos->command.push({CommandType::reset, 0, 0, 0.0});
  for (int k = 0; k < 20; ++k) rig.cycle();  // the loop empties the stale samples meanwhile
  rig.start = rig.loop.setpoint();
  rig.push_ramp(2, 0, 100, 0.1);
  rig.fifos->command.push({CommandType::start, 2, 100, 0.001});
  const Measurement m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::track);
  EXPECT_EQ(m.motion_tag, 2u);
  EXPECT_EQ(m.index, 0u);
  EXPECT_NEAR(m.q_ref[0], rig.start[0], 1e-12);  // no jump to a stale sample
}

TEST(ControlLoop, ALateSampleWhileMovingHoldsTheVelocityThenRejoinsThePlansTimeLine) {
  Rig rig;
  rig.push_ramp(1, 0, 100, 0.5, true);
  rig.fifos->command.push({CommandType::start, 1, 100, 0.001});
  Measurement m;
  for (int k = 0; k < 100; ++k) m = rig.cycle();
  const uint32_t late = rig.config.late_sample_hold_periods;
  for (uint32_t k = 0; k < late; ++k) {
    m = rig.cycle();
    EXPECT_EQ(m.mode, LoopMode::track);
    EXPECT_TRUE(m.flags & kUnderrun);
    EXPECT_DOUBLE_EQ(m.qd_ref[0], 0.5) << "the velocity is held, not zeroed";
  }
  // The samples come back, late: those whose time went by are skipped, no jump back.
  rig.push_ramp(1, 100, 100, 0.5);
  rig.fifos->command.push({CommandType::start, 1, 100, 0.001});
  const double before = m.q_ref[0];
  m = rig.cycle();
  EXPECT_EQ(m.index, 100u + late);
  EXPECT_NEAR(m.q_ref[0] - before, 0.5 * rig.config.period_s, 1e-12);
  EXPECT_EQ(rig.loop.late_sample_stops(), 0u);
}

TEST(ControlLoop, SamplesLaterThanTheHoldEndTheMotionInAControlledStop) {
  Rig rig;
  rig.push_ramp(1, 0, 100, 0.5, true);
  rig.fifos->command.push({CommandType::start, 1, 200, 0.001});  // 100 more announced, never sent
  Measurement m;
  for (int k = 0; k < 100; ++k) m = rig.cycle();
  double previous = m.qd_ref[0];
  bool late_stop = false;
  for (int k = 0; k < 1000; ++k) {
    m = rig.cycle();
    late_stop = late_stop || (m.flags & kLateStop);
    // Never faster than the joint may decelerate.
    EXPECT_LE(previous - m.qd_ref[0], rig.config.max_acceleration[0] * rig.config.period_s * (1 + 1e-9));
    previous = m.qd_ref[0];
  }
  EXPECT_TRUE(late_stop);
  EXPECT_EQ(rig.loop.late_sample_stops(), 1u);
  EXPECT_EQ(m.mode, LoopMode::hold);
  EXPECT_EQ(m.qd_ref[0], 0.0);
  // Samples of the stopped motion that arrive now move nothing.
  rig.push_ramp(1, 100, 10, 0.5);
  for (int k = 0; k < 20; ++k) m = rig.cycle();
  EXPECT_EQ(m.mode, LoopMode::hold);
}

namespace {

// The ideal servo, recording from the periodic thread what the test thread checks.
class RecordingServo : public IdealServo {
 public:
  using IdealServo::IdealServo;
  void advance(double period_s) noexcept override {
    IdealServo::advance(period_s);
    joint0_code = last_codes[0];
    periods.fetch_add(1);
  }
  void write_dac_now(const DacArray& codes, double since_period_s) noexcept override {
    write_dac(codes);
    zero_now = codes == DacArray{0, 0, 0};
    since_s = since_period_s;
    periods_at_now = periods.load();
    now_writes.fetch_add(1);
  }
  std::atomic<uint64_t> periods{0};
  std::atomic<int32_t> joint0_code{0};  // written by the last period
  std::atomic<uint64_t> now_writes{0};
  std::atomic<uint64_t> periods_at_now{0};
  std::atomic<double> since_s{-1.0};
  std::atomic<bool> zero_now{false};
};

}  // namespace

// An estop that comes while the periodic thread sleeps to its next period is acted on at
// once: the loop wakes, writes zero D/A codes between the two periods and is in estop, instead
// of leaving the arm driven until that period (up to one period later). A long period makes
// "before the next period" plain without timing anything.
TEST(RtThread, AnEstopWhileTheLoopSleepsZeroesTheServoCommandsBeforeTheNextPeriod) {
  LoopConfig config = test_config();
  config.period_s = 0.25;
  config.kp_per_s = {1, 1, 1};  // stable at this period (kp * period < 1)
  config.ki_per_s2 = {0, 0, 0};
  RecordingServo servo(config);
  auto fifos = std::make_unique<LoopFifos>();
  ControlLoop loop(config, servo, *fifos);
  loop.initialise();
  Setpoint s;
  s.q = {0.0, 1.0, -1.5};
  for (uint32_t k = 0; k < 40; ++k) {
    s.q[0] += 0.01;
    s.qd = {0.04, 0, 0};
    s.motion_tag = 1;
    s.index = k;
    ASSERT_TRUE(fifos->input.push(s));
  }
  ASSERT_TRUE(fifos->command.push({CommandType::start, 1, 40, config.period_s}));
  RtThreadOptions options;
  options.priority = 0;
  options.lock_memory = false;
  options.cpu_dma_latency_us = -1;
  RtThread thread(loop, config.period_s, options);
  thread.start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (servo.periods.load() < 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(servo.periods.load(), 3u);
  EXPECT_NE(servo.joint0_code.load(), 0);  // driven
  // Just after a period began, a quarter of a second before the next.
  const uint64_t period = servo.periods.load();
  while (servo.periods.load() == period && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const uint64_t raised_in = servo.periods.load();
  struct timespec ts {};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  raise_estop(*fifos, ts.tv_sec * 1'000'000'000LL + ts.tv_nsec);
  while (servo.now_writes.load() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_EQ(servo.now_writes.load(), 1u);
  EXPECT_TRUE(servo.zero_now.load());
  EXPECT_EQ(servo.periods_at_now.load(), raised_in);  // no period passed in between
  EXPECT_GE(servo.since_s.load(), 0.0);
  EXPECT_LT(servo.since_s.load(), config.period_s);
  EXPECT_EQ(thread.stats().estops_between_cycles.load(), 1u);
  EXPECT_EQ(thread.stats().estop_to_cycle.count(), 1u);
  // The next cycle stays in estop and does not act on it again.
  while (servo.periods.load() < raised_in + 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  thread.stop();
  EXPECT_EQ(loop.mode(), LoopMode::estop);
  EXPECT_EQ(servo.last_codes, (DacArray{0, 0, 0}));
  EXPECT_EQ(servo.now_writes.load(), 1u);
  EXPECT_EQ(thread.stats().estop_to_cycle.count(), 1u);
}

TEST(ControlLoop, AnEstopBetweenCyclesZeroesTheCodesOnceAndAnotherInEstopWritesNothing) {
  LoopConfig config = test_config();
  RecordingServo servo(config);
  auto fifos = std::make_unique<LoopFifos>();
  ControlLoop loop(config, servo, *fifos);
  loop.initialise();
  EXPECT_EQ(loop.estop_between_cycles(0.0005), 0);  // none raised
  EXPECT_EQ(servo.now_writes.load(), 0u);
  raise_estop(*fifos, 12345);
  EXPECT_EQ(loop.estop_between_cycles(0.0005), 12345);
  EXPECT_EQ(loop.mode(), LoopMode::estop);
  EXPECT_EQ(servo.now_writes.load(), 1u);
  EXPECT_TRUE(servo.zero_now.load());
  EXPECT_DOUBLE_EQ(servo.since_s.load(), 0.0005);
  loop.cycle(CycleTiming{});
  EXPECT_EQ(loop.mode(), LoopMode::estop);
  raise_estop(*fifos, 23456);
  EXPECT_EQ(loop.estop_between_cycles(0.0002), 23456);
  EXPECT_EQ(servo.now_writes.load(), 1u);  // the codes are zero already
  fifos->command.push({CommandType::reset, 0, 0, 0.0});
  loop.cycle(CycleTiming{});
  EXPECT_EQ(loop.mode(), LoopMode::hold);
  raise_estop(*fifos, 34567);
  EXPECT_EQ(loop.estop_between_cycles(0.0001), 34567);
  EXPECT_EQ(servo.now_writes.load(), 2u);
  EXPECT_EQ(loop.mode(), LoopMode::estop);
}
