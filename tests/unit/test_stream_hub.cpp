// The stream hub, driven as the controller's pump drives it (a couple of cycles a round): what
// each client gets and when, and how often the hub's strand is woken for it (a post wakes an
// I/O thread; the hub is woken when a flush window's last cycle is in, not every round).
#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <nlohmann/json.hpp>
#include <vector>

#include "metrics.hpp"
#include "stream_hub.hpp"

using namespace telerobot;
using nlohmann::json;

namespace {

struct Recorder final : server::StreamClient {
  std::vector<json> batches;  // each telemetry message's samples
  void send_telemetry(std::shared_ptr<const std::string> samples) override {
    batches.push_back(json::parse(*samples));
  }
  void send_message(std::shared_ptr<const std::string>) override {}
  void close() override {}
  std::vector<uint64_t> cycles(std::size_t batch) const {
    std::vector<uint64_t> out;
    for (const auto& s : batches.at(batch)) out.push_back(s.at("cycle").get<uint64_t>());
    return out;
  }
};

struct Fixture : ::testing::Test {
  boost::asio::io_context ioc;
  server::Metrics metrics;
  // 1 kHz, a message every 10 ms.
  server::StreamHub hub{ioc.get_executor(), 1000.0, 0.01, metrics};
  uint64_t next_cycle = 0;

  // One pump round of `n` cycles; returns how many handlers the hub's strand ran for it.
  std::size_t round(std::size_t n = 2) {
    std::vector<control::TelemetrySample> samples(n);
    for (auto& s : samples) s.cycle = next_cycle++;
    hub.on_samples(samples);
    ioc.restart();
    return ioc.poll();
  }
};

std::vector<uint64_t> range(uint64_t first, uint64_t last) {
  std::vector<uint64_t> out;
  for (uint64_t c = first; c <= last; ++c) out.push_back(c);
  return out;
}

}  // namespace

TEST_F(Fixture, AFullRateClientGetsEachWindowOnceItsLastCycleIsInAndTheHubIsWokenOnlyThen) {
  auto client = std::make_shared<Recorder>();
  EXPECT_DOUBLE_EQ(hub.join(client, 1000.0), 1000.0);
  std::size_t woken = 0;
  for (int r = 0; r < 50; ++r) {  // cycles 0..99, two a round
    woken += round();
    // Each window of 10 cycles is sent in the round that brings its last cycle, not later.
    EXPECT_EQ(client->batches.size(), next_cycle / 10) << "after cycle " << next_cycle - 1;
  }
  ASSERT_EQ(client->batches.size(), 10u);
  for (std::size_t b = 0; b < 10; ++b) EXPECT_EQ(client->cycles(b), range(b * 10, b * 10 + 9));
  // The first round is posted at once (a join); then one wake-up per window, not per round.
  EXPECT_LE(woken, 11u);
  EXPECT_GE(woken, 10u);
}

TEST_F(Fixture, WithNobodyConnectedTheHubIsNeverWokenAndAJoinGetsTheNextWindowWhole) {
  std::size_t woken = 0;
  for (int r = 0; r < 20; ++r) woken += round();  // cycles 0..39
  EXPECT_EQ(woken, 0u);
  EXPECT_EQ(metrics.telemetry_samples_in.load(), 40u);

  auto client = std::make_shared<Recorder>();
  hub.join(client, 1000.0);
  for (int r = 0; r < 10; ++r) round();  // cycles 40..59
  ASSERT_EQ(client->batches.size(), 2u);
  EXPECT_EQ(client->cycles(0), range(40, 49));
  EXPECT_EQ(client->cycles(1), range(50, 59));

  hub.leave(client.get());
  woken = 0;
  for (int r = 0; r < 10; ++r) woken += round();
  EXPECT_EQ(woken, 0u);
  EXPECT_EQ(client->batches.size(), 2u);
}

TEST_F(Fixture, AJoinMidWindowAndARateChangeAreServedFromTheNextRoundOn) {
  auto fast = std::make_shared<Recorder>();
  hub.join(fast, 1000.0);
  for (int r = 0; r < 3; ++r) round();  // cycles 0..5: the window 0..9 is pending
  // A second client at 100 Hz: every 10th cycle, so a message of one sample every 10 ms.
  auto slow = std::make_shared<Recorder>();
  EXPECT_DOUBLE_EQ(hub.join(slow, 100.0), 100.0);
  for (int r = 0; r < 97; ++r) round();  // up to cycle 199
  ASSERT_EQ(fast->batches.size(), 20u);
  for (std::size_t b = 0; b < 20; ++b) EXPECT_EQ(fast->cycles(b), range(b * 10, b * 10 + 9));
  // The slow class began with the first samples after its join: cycle 10 on.
  ASSERT_EQ(slow->batches.size(), 19u);
  for (std::size_t b = 0; b < 19; ++b) EXPECT_EQ(slow->cycles(b), (std::vector<uint64_t>{(b + 1) * 10}));

  // The fast client slows to 10 Hz: a sample every 100 cycles, each its own message.
  EXPECT_DOUBLE_EQ(hub.set_rate(fast.get(), 10.0), 10.0);
  for (int r = 0; r < 200; ++r) round();  // cycles 200..599
  ASSERT_EQ(fast->batches.size(), 24u);
  for (std::size_t b = 20; b < 24; ++b) EXPECT_EQ(fast->cycles(b), (std::vector<uint64_t>{b * 100 - 1800}));
}

TEST_F(Fixture, ASlowClassIsWokenAtLeastEveryFewHundredSamplesSoGatheringStaysBounded) {
  auto client = std::make_shared<Recorder>();
  hub.join(client, 1.0);  // a message a second: windows of 1000 cycles
  std::size_t woken = 0;
  for (int r = 0; r < 500; ++r) woken += round();  // cycles 0..999
  ASSERT_EQ(client->batches.size(), 1u);
  EXPECT_EQ(client->cycles(0), (std::vector<uint64_t>{0}));
  // Posted every kMaxGathered samples at most, and when the window ended.
  EXPECT_GE(woken, 1000 / server::StreamHub::kMaxGathered);
  EXPECT_LE(woken, 1000 / server::StreamHub::kMaxGathered + 2);
}
