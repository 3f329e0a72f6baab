// The SYNC frame of a lockstep run, the only frame that carries time.
#include <gtest/gtest.h>

#include <span>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"

namespace balancer {
namespace {

TEST(SyncFrame, CarriesThePeriodNumberBigEndianInAStandardFrame) {
  const can_frame f = sync_frame::encode(0x0102030405060708ULL);
  EXPECT_EQ(f.can_id, 0x080u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(f.data[7], 0x08);
  EXPECT_EQ(sync_frame::decode(f).value_or(0), 0x0102030405060708ULL);
  can_frame eff = f;
  eff.can_id |= CAN_EFF_FLAG;
  EXPECT_FALSE(sync_frame::decode(eff)) << "0x080 extended is another protocol's frame";
  can_frame canopen = f;
  canopen.len = 1;
  EXPECT_FALSE(sync_frame::decode(canopen)) << "a CANopen SYNC with a counter is not ours";
  EXPECT_TRUE(passes_filters(f, std::span(&sync_frame::kFilter, 1), 0));
  EXPECT_FALSE(passes_filters(eff, std::span(&sync_frame::kFilter, 1), 0));
}

}  // namespace
}  // namespace balancer
