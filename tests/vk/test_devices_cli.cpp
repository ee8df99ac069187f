// `snvc devices` as a user runs it: the chosen device is marked, the conv kernels it gets are named, and a bad
// SNVC_CONV_EXCHANGE is a clear error before anything is listed.
#include <gtest/gtest.h>

#include "common/cli_run.hpp"

TEST(DevicesCli, NamesTheConvKernelsAndRejectsABadExchange) {
  const auto dir = test::fresh_dir("devices", "cli");
  const auto plain = test::run_snvc("devices", dir / "plain.log");
  ASSERT_EQ(plain.code, 0) << plain.output;
  EXPECT_NE(plain.output.find("* ["), std::string::npos) << plain.output;
  EXPECT_NE(plain.output.find("conv kernels: lanes exchange"), std::string::npos) << plain.output;
  const auto shared = test::run_snvc("devices", dir / "shared.log", "SNVC_CONV_EXCHANGE=shared ");
  ASSERT_EQ(shared.code, 0) << shared.output;
  EXPECT_NE(shared.output.find("exchange through shared memory"), std::string::npos) << shared.output;
  const auto bad = test::run_snvc("devices", dir / "bad.log", "SNVC_CONV_EXCHANGE=warp ");
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("SNVC_CONV_EXCHANGE='warp'"), std::string::npos) << bad.output;
  EXPECT_EQ(bad.output.find("* ["), std::string::npos) << bad.output;
  std::filesystem::remove_all(dir);
}
