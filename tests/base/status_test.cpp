#include "base/status.h"

#include <gtest/gtest.h>

namespace nacre {
namespace {

Status Fails() { return Status::Error("1.7 is outside [0, 1)"); }
Status Propagates() {
  NACRE_RETURN_IF_ERROR(Fails().WithContext("pvc"));
  return Status::Ok();
}

TEST(StatusTest, ContextIsPrefixed) {
  const Status s = Propagates();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "pvc: 1.7 is outside [0, 1)");
  EXPECT_TRUE(Status::Ok().WithContext("x").ok());
}

TEST(StatusTest, StatusOrHoldsValueOrError) {
  StatusOr<int> good = 3;
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 3);
  StatusOr<int> bad = Status::Error("no");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "no");
}

TEST(StatusDeathTest, ValueOfErrorAborts) {
  StatusOr<int> bad = Status::Error("boom");
  EXPECT_DEATH((void)bad.value(), "boom");
}

}  // namespace
}  // namespace nacre
