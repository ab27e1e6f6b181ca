// The remote operator's sending rule (core::OperatorModel), shared by telerobot-sim,
// the server's low-level motions and telerobotctl.
#include <gtest/gtest.h>

#include "telerobot/core/increments.hpp"
#include "telerobot/core/operator_model.hpp"

using namespace telerobot;
using core::OperatorModel;

namespace {

std::vector<Vec3> line(int n, double step) {
  std::vector<Vec3> out;
  for (int k = 1; k <= n; ++k) out.emplace_back(step * k, 0.0, 0.3);
  return out;
}

OperatorModel::Options blend(double rtt_s, std::size_t max_in_flight = 256) {
  OperatorModel::Options o;
  o.blend = true;
  o.velocity_m_s = 0.03;
  o.rtt_s = rtt_s;
  o.max_in_flight = max_in_flight;
  return o;
}

}  // namespace

TEST(OperatorModel, MoveAndWaitSendsTheNextIncrementOnlyOnceThePreviousIsDone) {
  OperatorModel::Options o;
  o.velocity_m_s = 0.02;
  OperatorModel m(Vec3(0, 0, 0.3), line(5, 0.01), o);
  EXPECT_EQ(m.due(0.0), (std::vector<std::size_t>{0}));
  m.acknowledged(0, 0.1);  // an acknowledgement is not the arm having moved
  EXPECT_TRUE(m.due(0.1).empty());
  m.finished(0, 0.6);
  EXPECT_EQ(m.due(0.6), (std::vector<std::size_t>{1}));
  EXPECT_EQ(m.window(), 1u);
}

TEST(OperatorModel, BlendWindowCoversTheRoundTripWithMargin) {
  // 5 mm at 0.03 m/s: one increment lasts 1/6 s. At 1 s round trip six are needed in flight;
  // with the 1.5 margin and 2 extra the window holds more.
  OperatorModel m(Vec3(0, 0, 0.3), line(200, 0.005), blend(1.0));
  EXPECT_NEAR(m.increment_time_s(), 0.005 / 0.03, 1e-12);
  const std::size_t w = m.window();
  EXPECT_GE(static_cast<double>(w - 1) * m.increment_time_s(), 1.0 * 1.5);
  EXPECT_LE(w, 40u);
  EXPECT_EQ(m.due(0.0).size(), w);
  EXPECT_TRUE(m.due(0.01).empty());  // nothing more until the arm has done some
  m.finished(2, 1.0);
  EXPECT_EQ(m.due(1.0).size(), 3u);
}

TEST(OperatorModel, WindowFollowsTheMeasuredRoundTripAndNeverPassesTheServerQueue) {
  OperatorModel m(Vec3(0, 0, 0.3), line(2000, 0.005), blend(0.0, 64));
  const std::size_t small = m.window();
  auto first = m.due(0.0);
  ASSERT_FALSE(first.empty());
  m.acknowledged(0, 2.0);  // the link turned out slow
  EXPECT_GT(m.window(), small);
  EXPECT_NEAR(m.rtt().smoothed_s(), 2.0, 1e-12);
  for (std::size_t i = 1; i < first.size(); ++i) m.acknowledged(i, 2.0);
  m.acknowledged(0, 50.0);  // counted once
  EXPECT_NEAR(m.rtt().smoothed_s(), 2.0, 1e-12);
  OperatorModel huge(Vec3(0, 0, 0.3), line(2000, 0.005), blend(30.0, 64));
  EXPECT_EQ(huge.window(), 64u);
  EXPECT_EQ(huge.due(0.0).size(), 64u);
}

TEST(OperatorModel, SendsOnlyThePointsTheOperatorDecidedAndCountsNothingUnsent) {
  OperatorModel m(Vec3(0, 0, 0.3), line(4, 0.01), blend(1.0));
  EXPECT_EQ(m.due(0.0).size(), 4u);
  EXPECT_TRUE(m.all_sent());
  EXPECT_TRUE(m.due(5.0).empty());
  m.finished(10, 5.0);  // a seq that was never sent
  EXPECT_EQ(m.done(), 0u);
  m.finished(3, 5.0);
  EXPECT_TRUE(m.all_done());
}

TEST(Increments, PapersPathGivesThePapersCounts) {
  const std::vector<Vec3> path{
      {0.227, 0.034, 0.360}, {0.318, 0.067, 0.255}, {0.280, -0.100, 0.300}, {0.227, 0.034, 0.360}};
  EXPECT_EQ(core::split_into_increments(path, 0.01).per_leg, (std::vector<int>{14, 17, 15}));
}
