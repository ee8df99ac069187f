// ops/conv's two kernel families: lanes exchanging input texels by subgroup shuffle (conv_igemm_sg*) or through
// workgroup shared memory (conv_igemm_wg*, for devices whose subgroups the shuffle kernels cannot use); which one
// a device gets (ops::conv_kernel_choice); and the shared kernels at every width against conv_reference and
// against the shuffle kernels. The whole conv suite also runs with SNVC_CONV_EXCHANGE=shared as its own ctest
// (ops.conv_suite_shared_exchange).
#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>

#include "ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/common.hpp"
#include "snvc/ops/conv.hpp"

using namespace snvc;
using ops::ConvParams;
using ops::ConvWeights;

namespace {

vk::DeviceInfo device(uint32_t subgroup, bool shuffle, uint32_t min_sg = 0, uint32_t max_sg = 0,
                      bool arithmetic = true) {
  vk::DeviceInfo d;
  d.name = "test device";
  d.subgroup_size = subgroup;
  d.subgroup_shuffle = shuffle;
  d.subgroup_arithmetic = arithmetic;
  d.min_subgroup_size = min_sg;
  d.max_subgroup_size = max_sg;
  return d;
}

// Sets SNVC_CONV_EXCHANGE for its lifetime (ops::Conv reads it when built), then restores it.
class ExchangeEnv {
 public:
  explicit ExchangeEnv(const char* v) {
    if (const char* o = std::getenv("SNVC_CONV_EXCHANGE")) old_ = o;
    setenv("SNVC_CONV_EXCHANGE", v, 1);
  }
  ~ExchangeEnv() {
    if (old_) setenv("SNVC_CONV_EXCHANGE", old_->c_str(), 1);
    else unsetenv("SNVC_CONV_EXCHANGE");
  }

 private:
  std::optional<std::string> old_;
};

ConvParams params(int dims, int ci, int co, int k) {
  ConvParams p;
  p.dims = dims, p.cin = ci, p.cout = co;
  p.kernel = {k, k, k}, p.stride = {1, 1, 1}, p.pad = {k / 2, k / 2, k / 2};
  p.act = ops::Activation::kRelu;
  return p;
}

// A test conv: a name, its parameters, its input shape.
struct Case {
  const char* name;
  ConvParams p;
  vk::Shape in;
};

// Random weights in [-0.5, 0.5] and, with `bn`, a BatchNorm scale in [0.5, 1.5] and shift, else a bias.
ConvWeights random_weights(std::mt19937& rng, const ConvParams& p, bool bn) {
  int taps = 1;
  for (int a = (p.dims == 3 ? 0 : 1); a < 3; ++a) taps *= p.kernel[a];
  ConvWeights w;
  w.weight = test::random_vector(rng, static_cast<size_t>(p.cin) * p.cout * taps, -0.5f, 0.5f);
  if (bn) {
    w.scale = test::random_vector(rng, p.cout, 0.5f, 1.5f);
    w.shift = test::random_vector(rng, p.cout);
  } else {
    w.bias = test::random_vector(rng, p.cout);
  }
  return w;
}

// One conv of random weights (with BatchNorm and a residual) on random input, run with the kernels `exchange`
// selects; returns the output.
std::vector<float> run(const char* exchange, const ConvParams& p, const vk::Shape& in, const ConvWeights& w,
                       const std::vector<float>& x, const std::vector<float>& res) {
  ExchangeEnv env(exchange);
  auto& ctx = test::context();
  ops::Conv conv(ctx, p, w, "exchange_case");
  auto xin = test::upload(ctx, in, x);
  auto rt = test::upload(ctx, conv.output_shape(in), res, "residual");
  auto out = test::poisoned(ctx, conv.output_shape(in));
  vk::Recorder rec(ctx);
  conv.record(rec, xin, out, &rt);
  rec.submit_and_wait();
  test::expect_no_validation_messages(ctx);
  return out.download(ctx);
}

}  // namespace

TEST(ConvKernelChoice, FromTheDevice) {
  // lavapipe (8 lanes), NVIDIA (32): the shuffle kernels at the subgroup size.
  EXPECT_FALSE(ops::conv_kernel_choice(device(8, true), 16, nullptr).shared);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 16, nullptr).width, 8u);
  EXPECT_EQ(ops::conv_kernel_choice(device(32, true), 16, "auto").width, 32u);
  // AMD RDNA (64 by default, 32..64 under size control): 32-lane shuffle kernels.
  EXPECT_FALSE(ops::conv_kernel_choice(device(64, true, 32, 64), 16, nullptr).shared);
  EXPECT_EQ(ops::conv_kernel_choice(device(64, true, 32, 64), 16, nullptr).width, 32u);
  // AMD GCN (64 only) or no shuffles: the shared kernels, as wide as the output channels need.
  for (const auto& d : {device(64, true), device(32, false), device(128, true)}) {
    EXPECT_TRUE(ops::conv_kernel_choice(d, 16, nullptr).shared);
    EXPECT_EQ(ops::conv_kernel_choice(d, 5, nullptr).width, 8u);
    EXPECT_EQ(ops::conv_kernel_choice(d, 32, nullptr).width, 8u);
    EXPECT_EQ(ops::conv_kernel_choice(d, 33, nullptr).width, 16u);
    EXPECT_EQ(ops::conv_kernel_choice(d, 64, nullptr).width, 16u);
    EXPECT_EQ(ops::conv_kernel_choice(d, 65, nullptr).width, 32u);
    EXPECT_EQ(ops::conv_kernel_choice(d, 256, nullptr).width, 32u);
  }
  // At most 4 output channels: without the shuffle kernels, the kernel without exchange (width 1).
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 1, nullptr).width, 8u);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 1, "subgroup").width, 8u);
  EXPECT_FALSE(ops::conv_kernel_choice(device(8, true), 1, "shared").shared);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 1, "shared").width, 1u);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 4, "shared").width, 1u);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 5, "shared").width, 8u);
  EXPECT_EQ(ops::conv_kernel_choice(device(64, true), 3, nullptr).width, 1u);
  // ... and with them, at 8 lanes or more and subgroup arithmetic, the kernel whose lanes split K.
  EXPECT_TRUE(ops::conv_kernel_choice(device(8, true), 1, nullptr).sum_k);
  EXPECT_TRUE(ops::conv_kernel_choice(device(32, true), 4, nullptr).sum_k);
  EXPECT_FALSE(ops::conv_kernel_choice(device(8, true), 5, nullptr).sum_k);
  EXPECT_FALSE(ops::conv_kernel_choice(device(8, true, 0, 0, false), 1, nullptr).sum_k);
  EXPECT_FALSE(ops::conv_kernel_choice(device(4, true), 1, nullptr).sum_k);
  EXPECT_FALSE(ops::conv_kernel_choice(device(8, true), 1, "shared").sum_k);
  EXPECT_FALSE(ops::conv_kernel_choice(device(64, true), 1, nullptr).sum_k);
  // Asked for: shared anywhere; subgroup only where the device has it; anything else is an error.
  EXPECT_TRUE(ops::conv_kernel_choice(device(8, true), 48, "shared").shared);
  EXPECT_EQ(ops::conv_kernel_choice(device(8, true), 48, "shared").width, 16u);
  EXPECT_THROW(ops::conv_kernel_choice(device(64, true), 16, "subgroup"), Error);
  EXPECT_THROW(ops::conv_kernel_choice(device(8, true), 16, "shuffle"), Error);
}

TEST(ConvExchange, SharedKernelsMatchTheReferenceAndTheShuffleKernelsAtEveryWidth) {
  // Output channels 8 (shared width 8, two tiles per row), 24 (8), 48 (16), 96 (32); positions that give 8- and
  // 12-row tiles (tile_rows: 9 x 13 = 117 -> 12, 8 x 8 = 64 -> 8); a 3D 3^3 conv and a Winograd one (5 taps
  // along x on rows of 16 tiles' worth).
  const std::vector<Case> cases = {
      {"2d_co8", params(2, 12, 8, 3), {2, 12, 9, 13}},
      {"2d_co24", params(2, 16, 24, 3), {1, 16, 8, 8}},
      {"2d_co48", params(2, 20, 48, 1), {2, 20, 9, 13}},
      {"2d_co96", params(2, 24, 96, 3), {1, 24, 8, 8}},
      {"3d_co16", params(3, 8, 16, 3), {1, 8, 5, 6, 7}},
      {"3d_co40_winograd", params(3, 8, 40, 5), {1, 8, 4, 5, 64}},
      // At most 4 output channels (conv_igemm_x1 under the shared setting): 1 (the foreground head), 3 with
      // Winograd, 4 with 12-row tiles.
      {"3d_co1", params(3, 16, 1, 3), {2, 16, 4, 6, 7}},
      {"3d_co3_winograd", params(3, 8, 3, 3), {1, 8, 3, 4, 40}},
      {"2d_co4", params(2, 9, 4, 3), {1, 9, 9, 13}},
  };
  for (const auto& c : cases) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(std::string(c.name) + ", " + test::seed_note(seed));
    std::mt19937 rng(seed);
    const ConvWeights w = random_weights(rng, c.p, true);
    const auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(c.in)));
    ConvParams p = c.p;
    p.residual = ops::Residual::kBeforeAct;
    vk::Shape os = c.in;  // stride 1, odd kernels padded by k / 2: the input's extent
    os[1] = c.p.cout;
    const auto res = test::random_vector(rng, static_cast<size_t>(vk::numel(os)));
    const auto want = ops::conv_reference(p, w, x, c.in, &res);
    const auto shared = run("shared", p, c.in, w, x, res);
    const auto shuffle = run("subgroup", p, c.in, w, x, res);
    // fp32 sums of up to 1000 products in another order than the double reference (as test_conv.cpp).
    EXPECT_LE(test::rel_err(shared, want), 1e-5);
    // The two families multiply and add the same terms in the same order (the K blocks one after another;
    // wider rows only add zero blocks): equal up to the compiler's own choices. Not at <= 4 output channels,
    // where the subgroup family sums K in lane-interleaved parts (SUMK): two fp32 orders, each within 1e-5 of
    // the reference.
    EXPECT_LE(test::rel_err(shared, shuffle), c.p.cout <= 4 ? 2e-5 : 1e-6);
  }
}

// The subgroup family's kernel for at most 4 output channels (lanes split K, then subgroupAdd) where the device
// has it (lavapipe does): against the reference, direct and Winograd, 2D, 3D and transposed, K shorter and longer
// than a subgroup's K step, 8- and 12-row tiles, tiles past the last position.
TEST(ConvSumK, MatchesTheReference) {
  if (!ops::conv_kernel_choice(test::context().info(), 1, nullptr).sum_k) GTEST_SKIP() << "device without it";
  ConvParams wino = params(3, 16, 1, 3);
  wino.algo = ops::ConvAlgo::kWinograd;
  ConvParams deconv = params(2, 6, 2, 3);
  deconv.transposed = true, deconv.stride = {1, 2, 2}, deconv.pad = {0, 1, 1}, deconv.output_padding = {0, 1, 1};
  const std::vector<Case> cases = {
      {"3d_co1", params(3, 16, 1, 3), {2, 16, 4, 6, 7}},
      {"3d_co1_winograd", wino, {1, 16, 3, 4, 40}},
      {"2d_co3_k1", params(2, 4, 3, 1), {1, 4, 9, 13}},  // one K block: 7 of 8 lanes add zeros
      {"2d_co4", params(2, 9, 4, 3), {1, 9, 9, 13}},
      {"2d_co2_transposed", deconv, {1, 6, 5, 7}},
  };
  for (const auto& c : cases) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(std::string(c.name) + ", " + test::seed_note(seed));
    std::mt19937 rng(seed);
    const ConvWeights w = random_weights(rng, c.p, false);
    const auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(c.in)));
    auto& ctx = test::context();
    ops::Conv conv(ctx, c.p, w, "sumk_case");
    auto xin = test::upload(ctx, c.in, x);
    auto out = test::poisoned(ctx, conv.output_shape(c.in));
    {
      vk::Recorder rec(ctx);
      conv.record(rec, xin, out);
      rec.submit_and_wait();
    }
    // fp32 sums of up to 144 products in another order than the double reference.
    EXPECT_LE(test::rel_err(out.download(ctx), ops::conv_reference(c.p, w, x, c.in)), 1e-5);
    test::expect_no_validation_messages(ctx);
  }
}
