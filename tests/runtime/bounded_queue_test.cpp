// BoundedQueue: the policies between the node's tracking and mapping threads.
#include <gtest/gtest.h>

#include <thread>

#include "bounded_queue.h"

namespace odgs::runtime {
namespace {

struct Item {
  int id;
  bool droppable;
  bool poses = false;
};

std::size_t push(BoundedQueue<Item>& q, Item it) {
  const bool poses = it.poses;
  return q.push_drop_oldest(
      it, [](const Item& x) { return x.droppable; }, [poses](const Item& x) { return poses && x.poses; },
      [](const Item& x) { return !x.poses; });
}

TEST(BoundedQueue, NeverWaitingProducerDropsTheOldestDroppableItem) {
  BoundedQueue<Item> q(3);
  push(q, {1, false});
  push(q, {2, true});
  push(q, {3, true});
  EXPECT_EQ(push(q, {4, true}), 1u);  // full: item 2 (oldest droppable) goes, item 1 stays
  EXPECT_EQ(q.pop(0)->id, 1);
  EXPECT_EQ(q.pop(0)->id, 3);
  EXPECT_EQ(q.pop(0)->id, 4);
  EXPECT_EQ(q.drops(), 1u);
}

TEST(BoundedQueue, UndroppableItemsStayBelowTwiceTheCapacityAndPosesCoalesce) {
  BoundedQueue<Item> q(2);
  for (int i = 0; i < 10; ++i) push(q, {i, false});
  EXPECT_LE(q.max_depth(), 4u);
  EXPECT_GT(q.drops(), 0u);
  BoundedQueue<Item> p(8);
  push(p, {1, false, true});
  push(p, {2, false});
  push(p, {3, false, true});  // supersedes pose set 1, queued after frame 2
  EXPECT_EQ(p.depth(), 2u);
  EXPECT_EQ(p.pop(0)->id, 2);
  EXPECT_EQ(p.pop(0)->id, 3);
}

TEST(BoundedQueue, WaitingProducerBlocksUntilRoomAndCloseWakesEveryone) {
  BoundedQueue<Item> q(1);
  ASSERT_TRUE(q.push_wait({1, true}));
  std::thread producer([&] { EXPECT_TRUE(q.push_wait({2, true})); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(q.depth(), 1u);  // still waiting for room
  EXPECT_EQ(q.pop()->id, 1);
  producer.join();
  EXPECT_EQ(q.pop()->id, 2);
  EXPECT_FALSE(q.pop(0.01));  // timeout
  q.close();
  EXPECT_FALSE(q.push_wait({3, true}));
  EXPECT_TRUE(q.finished());
}

}  // namespace
}  // namespace odgs::runtime
