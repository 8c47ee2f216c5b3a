// Keep-latest mailbox: never blocks the producer, counts overwrites, measures frame age.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "odgs/capture/mailbox.h"

namespace odgs {
namespace {

TEST(Mailbox, KeepsOnlyTheLatestAndCountsOverwrites) {
  KeepLatestMailbox<int> box;
  EXPECT_FALSE(box.put(1, monotonic_now()));
  EXPECT_TRUE(box.put(2, monotonic_now()));
  EXPECT_TRUE(box.put(3, monotonic_now()));
  bool lost = false;
  auto v = box.take(0.0, &lost);
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(*v, 3);
  EXPECT_TRUE(lost);
  EXPECT_EQ(box.stats().overwrites, 2);
  box.put(4, monotonic_now());
  v = box.take(0.0, &lost);
  EXPECT_EQ(*v, 4);
  EXPECT_FALSE(lost);
}

TEST(Mailbox, TakeTimesOutWhenEmpty) {
  KeepLatestMailbox<int> box;
  const double t0 = monotonic_now();
  EXPECT_FALSE(box.take(0.05).has_value());
  EXPECT_GE(monotonic_now() - t0, 0.045);
}

TEST(Mailbox, MeasuresAgeAtConsumption) {
  KeepLatestMailbox<int> box;
  box.put(1, monotonic_now() - 0.5);  // captured half a second ago
  ASSERT_TRUE(box.take(0.0).has_value());
  EXPECT_NEAR(box.stats().last_age_s, 0.5, 0.05);
  EXPECT_NEAR(box.stats().max_age_s, 0.5, 0.05);
}

TEST(Mailbox, CloseDrainsThenEnds) {
  KeepLatestMailbox<int> box;
  box.put(7, monotonic_now());
  box.close();
  EXPECT_EQ(box.take().value_or(-1), 7);
  EXPECT_FALSE(box.take().has_value());  // no wait after close
}

TEST(Mailbox, ProducerNeverWaitsForASlowConsumer) {
  KeepLatestMailbox<int> box;
  constexpr int kPuts = 20000;
  std::atomic<bool> producer_done{false};
  std::vector<int> seen;
  std::thread consumer([&] {
    while (auto v = box.take()) {
      seen.push_back(*v);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // a slow mapper
    }
  });
  const double t0 = monotonic_now();
  for (int i = 0; i < kPuts; ++i) box.put(i, monotonic_now());
  const double producer_time = monotonic_now() - t0;
  producer_done = true;
  box.close();
  consumer.join();
  // 20000 puts against a consumer taking 5 ms each: a blocking queue would need 100 s.
  EXPECT_LT(producer_time, 5.0);
  const MailboxStats s = box.stats();
  EXPECT_EQ(s.puts, kPuts);
  EXPECT_EQ(s.takes + s.overwrites, kPuts);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), kPuts - 1);  // the latest always gets through
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GT(seen[i], seen[i - 1]);
}

}  // namespace
}  // namespace odgs
