// The paper's FIFOs under a concurrent producer and consumer.
#include <gtest/gtest.h>

#include <thread>

#include "telerobot/rt/fifo.hpp"

using namespace telerobot::rt;

TEST(Fifo, DeliversEverySetpointInOrderUnderConcurrentProducerAndConsumer) {
  auto fifos = std::make_unique<LoopFifos>();
  constexpr uint32_t kCount = 2'000'000;
  std::thread producer([&] {
    for (uint32_t i = 0; i < kCount;) {
      Setpoint s;
      s.index = i;
      s.q = {static_cast<double>(i), 0.0, -static_cast<double>(i)};
      if (fifos->input.push(s)) ++i;
    }
  });
  uint32_t expected = 0;
  bool ordered = true;
  while (expected < kCount) {
    Setpoint s;
    if (!fifos->input.pop(s)) continue;
    ordered =
        ordered && s.index == expected && s.q[0] == expected && s.q[2] == -static_cast<double>(expected);
    ++expected;
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(expected, kCount);
  Setpoint extra;
  EXPECT_FALSE(fifos->input.pop(extra));
}

TEST(Fifo, RefusesRatherThanBlocksWhenFull) {
  auto fifos = std::make_unique<LoopFifos>();
  std::size_t pushed = 0;
  while (fifos->command.push(Command{})) ++pushed;
  // A ring buffer of N slots holds N-1 or N messages, depending on the implementation.
  EXPECT_GE(pushed, kCommandCapacity - 1);
  EXPECT_LE(pushed, kCommandCapacity);
  EXPECT_FALSE(fifos->command.push(Command{}));
}

TEST(Fifo, CarriesOnlyTriviallyCopyableMessages) {
  EXPECT_TRUE(std::is_trivially_copyable_v<Command>);
  EXPECT_TRUE(std::is_trivially_copyable_v<Setpoint>);
  EXPECT_TRUE(std::is_trivially_copyable_v<Measurement>);
}
