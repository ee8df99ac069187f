// ops/conv on the device against conv_reference; and conv_reference itself against hand-computed values.
#include <gtest/gtest.h>

#include "ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"

using namespace snvc;
using ops::Activation;
using ops::ConvParams;
using ops::ConvWeights;
using ops::Residual;

namespace {

struct Case {
  std::string name;
  ConvParams p;
  vk::Shape in;
  bool bias = false, bn = false;
};

ConvParams conv3(int ci, int co, int k, int s, int pad, int dil = 1) {
  ConvParams p;
  p.dims = 3, p.cin = ci, p.cout = co;
  p.kernel = {k, k, k}, p.stride = {s, s, s}, p.pad = {pad, pad, pad}, p.dilation = {dil, dil, dil};
  return p;
}

ConvParams conv2(int ci, int co, int k, int s, int pad, int dil = 1) {
  ConvParams p = conv3(ci, co, k, s, pad, dil);
  p.dims = 2;
  return p;
}

struct Run {
  double err = 0;
  size_t dispatches = 0;
};

// Runs case c on ctx with inputs drawn from `seed` (the same data on every context), against conv_reference.
Run run_on(vk::Context& ctx, const Case& c, uint32_t seed) {
  std::mt19937 rng(seed);
  int taps = 1;
  for (int a = (c.p.dims == 3 ? 0 : 1); a < 3; ++a) taps *= c.p.kernel[a];
  ConvWeights w;
  w.weight = test::random_vector(rng, static_cast<size_t>(c.p.cin) * c.p.cout * taps, -0.5f, 0.5f);
  if (c.bias) w.bias = test::random_vector(rng, c.p.cout);
  if (c.bn) w.scale = test::random_vector(rng, c.p.cout, 0.5f, 1.5f), w.shift = test::random_vector(rng, c.p.cout);
  auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(c.in)));
  ops::Conv conv(ctx, c.p, w, c.name);
  const auto oshape = conv.output_shape(c.in);
  std::vector<float> res;
  if (c.p.residual != Residual::kNone) res = test::random_vector(rng, static_cast<size_t>(vk::numel(oshape)));
  auto xin = test::upload(ctx, c.in, x);
  auto out = test::poisoned(ctx, oshape);
  vk::Tensor rt;
  if (!res.empty()) rt = test::upload(ctx, oshape, res, "residual");
  Run r;
  {
    vk::Recorder rec(ctx);
    conv.record(rec, xin, out, res.empty() ? nullptr : &rt);
    r.dispatches = rec.dispatches();
    rec.submit_and_wait();
  }
  const auto want = ops::conv_reference(c.p, w, x, c.in, res.empty() ? nullptr : &res);
  r.err = test::rel_err(out.download(ctx), want);
  test::expect_no_validation_messages(ctx);
  return r;
}

void run_case(const Case& c) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("case " + c.name + ", " + test::seed_note(seed));
  // fp32 sums of up to ~10^4 products in a different order than the double reference.
  EXPECT_LE(run_on(test::context(), c, seed).err, 1e-5) << c.name;
}

// Case c with one sample several times over the binding limit of `small` (64 KiB: test::small_bind_context()):
// split into slabs (more dispatches than on the full device), and as exact as unsplit.
void run_split_case(const Case& c, vk::Context& small = test::small_bind_context()) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("case " + c.name + ", " + test::seed_note(seed));
  const uint64_t lim = small.max_bind_range();
  const auto eo = c.p.output_extent(ops::spatial_extent(c.in, c.p.dims));
  const uint64_t in_b = static_cast<uint64_t>(vk::numel(c.in) / c.in[0]) * 4;
  const uint64_t out_b = static_cast<uint64_t>(c.p.cout * eo[0] * eo[1] * eo[2]) * 4;
  const uint64_t packed_b = ops::conv_packed_layout(c.p, c.in).texels_per_n() * 16;
  EXPECT_GE(std::max({in_b, out_b, packed_b}), 3 * lim) << c.name << ": the case does not exceed the limit enough";
  const Run full = run_on(test::context(), c, seed);
  const Run split = run_on(small, c, seed);
  EXPECT_LE(full.err, 1e-5) << c.name;
  EXPECT_LE(split.err, 1e-5) << c.name;
  EXPECT_GT(split.dispatches, full.dispatches) << c.name;
}

// `conv` run on inputs a (shape sa) and b (sb) concatenated along channels, against conv_reference on their
// concatenation (per sample) of shape sc.
void expect_concat_matches(vk::Context& ctx, const ops::Conv& conv, const ConvParams& p, const ConvWeights& w,
                           const vk::Shape& sa, const std::vector<float>& a, const vk::Shape& sb,
                           const std::vector<float>& b, const vk::Shape& sc) {
  std::vector<float> cat;
  const size_t pa = a.size() / static_cast<size_t>(sa[0]), pb = b.size() / static_cast<size_t>(sb[0]);
  for (size_t n = 0; n < static_cast<size_t>(sa[0]); ++n) {
    cat.insert(cat.end(), a.begin() + n * pa, a.begin() + (n + 1) * pa);
    cat.insert(cat.end(), b.begin() + n * pb, b.begin() + (n + 1) * pb);
  }
  auto ta = test::upload(ctx, sa, a), tb = test::upload(ctx, sb, b);
  auto out = test::poisoned(ctx, conv.output_shape(sc));
  vk::Recorder rec(ctx);
  conv.record(rec, ta, out, nullptr, &tb);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(out.download(ctx), ops::conv_reference(p, w, cat, sc)), 1e-5);
  test::expect_no_validation_messages(ctx);
}

}  // namespace

TEST(ConvReference, HandComputed2D) {
  // 1x1x3x3 input 1..9, 2x2 kernel of ones, no padding: sums of each 2x2 window.
  ConvParams p = conv2(1, 1, 2, 1, 0);
  ConvWeights w{{1, 1, 1, 1}, {}, {}, {}};
  auto y = ops::conv_reference(p, w, {1, 2, 3, 4, 5, 6, 7, 8, 9}, {1, 1, 3, 3});
  EXPECT_EQ(y, (std::vector<float>{12, 16, 24, 28}));
  // Padding 1, stride 2, bias 1, then ReLU after a shift of -20: corners of the padded sums.
  p = conv2(1, 1, 2, 2, 1);
  p.act = Activation::kRelu;
  w = {{1, 1, 1, 1}, {1}, {1}, {-20}};
  y = ops::conv_reference(p, w, {1, 2, 3, 4, 5, 6, 7, 8, 9}, {1, 1, 3, 3});
  // windows: [1]=1, [2+3]=5, [4+7]=11, [5+6+8+9]=28 -> +1 -20 -> relu
  EXPECT_EQ(y, (std::vector<float>{0, 0, 0, 9}));
}

TEST(ConvReference, HandComputedTransposed1D) {
  // Transposed conv along w: in [1, 2], w [1, 10, 100], stride 2, pad 1, output_padding 1 -> out[2i+t-1] += in[i]w[t]
  ConvParams p = conv2(1, 1, 3, 2, 1);
  p.kernel = {1, 1, 3}, p.stride = {1, 1, 2}, p.pad = {0, 0, 1};
  p.transposed = true, p.output_padding = {0, 0, 1};
  ConvWeights w{{1, 10, 100}, {}, {}, {}};
  auto y = ops::conv_reference(p, w, {1, 2}, {1, 1, 1, 2});
  // out[0]=1*10, out[1]=1*100+2*1, out[2]=2*10, out[3]=2*100
  EXPECT_EQ(y, (std::vector<float>{10, 102, 20, 200}));
}

TEST(ConvReference, HandComputedResidualOrder) {
  ConvParams p = conv2(1, 1, 1, 1, 0);
  ConvWeights w{{1}, {}, {}, {}};
  std::vector<float> r{5, 5};
  p.act = Activation::kRelu;
  p.residual = Residual::kBeforeAct;
  EXPECT_EQ(ops::conv_reference(p, w, {-7, 2}, {1, 1, 1, 2}, &r), (std::vector<float>{0, 7}));
  p.residual = Residual::kAfterAct;
  EXPECT_EQ(ops::conv_reference(p, w, {-7, 2}, {1, 1, 1, 2}, &r), (std::vector<float>{5, 7}));
}

TEST(Conv, Conv2dShapes) {
  std::vector<Case> cases = {
      {"1x1", conv2(16, 32, 1, 1, 0), {1, 16, 9, 13}},
      {"3x3_odd", conv2(5, 7, 3, 1, 1), {2, 5, 11, 17}, true},
      {"3x3_s2_bn", conv2(3, 64, 3, 2, 1), {1, 3, 33, 31}, false, true},
      {"3x3_dil2", conv2(8, 12, 3, 1, 2, 2), {1, 8, 14, 19}},
      {"5x5_nopad", conv2(4, 9, 5, 1, 0), {1, 4, 12, 9}},
      {"7x7_s3_p2", conv2(6, 40, 7, 3, 2), {1, 6, 23, 29}, true, true},
      {"stride2_1x1", conv2(11, 18, 1, 2, 0), {1, 11, 12, 8}},
      // Rows of whole texels (W % 4 == 0: the re-layout reads 4 x at once, conv_pack_quads.comp), padded, with a
      // partial channel block; 3 tiles per row keep it direct.
      {"3x3_rows_of_quads", conv2(6, 10, 3, 1, 1), {2, 6, 7, 12}, true},
      {"rect_6x4_head", conv2(18, 18, 1, 1, 0), {3, 18, 6, 4}},
  };
  cases.back().p.kernel = {1, 6, 4};
  cases.back().bias = true;
  for (auto& c : cases) run_case(c);
}

TEST(Conv, Conv2dEpilogues) {
  for (auto act : {Activation::kNone, Activation::kRelu, Activation::kSigmoid})
    for (auto res : {Residual::kNone, Residual::kBeforeAct, Residual::kAfterAct}) {
      Case c{"epi_a" + std::to_string(int(act)) + "_r" + std::to_string(int(res)), conv2(8, 20, 3, 1, 1), {2, 8, 10, 13},
             true, true};
      c.p.act = act;
      c.p.residual = res;
      run_case(c);
    }
}

TEST(Conv, Conv3dShapes) {
  std::vector<Case> cases = {
      {"k1_64to32", conv3(64, 32, 1, 1, 0), {1, 64, 4, 8, 12}, false, true},
      {"k7_p3", conv3(12, 32, 7, 1, 3), {1, 12, 6, 9, 11}, false, true},
      {"k5_p2", conv3(32, 32, 5, 1, 2), {1, 32, 4, 6, 10}},
      {"k5_p4_d2", conv3(16, 16, 5, 1, 4, 2), {1, 16, 5, 8, 9}},
      {"k3_s2", conv3(32, 64, 3, 2, 1), {2, 32, 8, 10, 13}, false, true},
      {"k3_to1", conv3(32, 1, 3, 1, 1), {1, 32, 4, 6, 7}},
      {"k3_rows_of_quads", conv3(5, 8, 3, 1, 1), {2, 5, 3, 4, 8}},
  };
  cases[1].p.act = Activation::kRelu;
  cases[2].p.act = Activation::kRelu;
  cases[2].p.residual = Residual::kAfterAct;
  cases[3].p.residual = Residual::kAfterAct;
  cases[3].p.act = Activation::kRelu;
  cases[5].p.act = Activation::kSigmoid;
  // Mixed per-axis stride, padding and dilation.
  Case mix{"mixed_axes", conv3(6, 10, 3, 1, 1), {1, 6, 7, 9, 12}, true};
  mix.p.kernel = {3, 1, 5}, mix.p.stride = {1, 2, 3}, mix.p.pad = {2, 0, 1}, mix.p.dilation = {2, 1, 1};
  cases.push_back(mix);
  for (auto& c : cases) run_case(c);
}

TEST(Conv, Transposed) {
  auto deconv = [](int dims, int ci, int co) {
    ConvParams p = dims == 3 ? conv3(ci, co, 3, 2, 1) : conv2(ci, co, 3, 2, 1);
    p.transposed = true;
    p.output_padding = {1, 1, 1};
    return p;
  };
  std::vector<Case> cases = {
      {"deconv3d_64to64", deconv(3, 64, 64), {1, 64, 2, 4, 6}, false, true},
      {"deconv3d_64to32_odd", deconv(3, 64, 32), {2, 64, 3, 5, 7}, false, true},
      {"deconv2d_128to64", deconv(2, 128, 64), {1, 128, 8, 12}, false, true},
      {"deconv2d_k4_s2_p1", deconv(2, 5, 7), {1, 5, 6, 9}, true},
  };
  cases[3].p.kernel = {1, 4, 4}, cases[3].p.output_padding = {0, 0, 0};
  // Kernel 1, stride 2: odd output positions get no tap at all (only bias and shift).
  Case k1{"deconv2d_k1_s2_nohit", deconv(2, 6, 5), {1, 6, 5, 7}, true, true};
  k1.p.kernel = {1, 1, 1}, k1.p.pad = {0, 0, 0};
  cases.push_back(k1);
  Case k2{"deconv3d_k2_s2_p0", deconv(3, 9, 10), {1, 9, 3, 4, 5}, true};
  k2.p.kernel = {2, 2, 2}, k2.p.pad = {0, 0, 0}, k2.p.output_padding = {0, 0, 0};
  cases.push_back(k2);
  Case s3{"deconv2d_k5_s3_p2_op2", deconv(2, 4, 12), {2, 4, 5, 6}, false, true};
  s3.p.kernel = {1, 5, 5}, s3.p.stride = {1, 3, 3}, s3.p.pad = {0, 2, 2}, s3.p.output_padding = {0, 2, 1};
  s3.p.act = Activation::kRelu;
  cases.push_back(s3);
  cases[0].p.residual = Residual::kBeforeAct;  // the hourglass adds a skip after the deconv
  for (auto& c : cases) run_case(c);
}

TEST(Conv, ConcatOfTwoInputs) {
  // Rows of 6 (the re-layout reads one x at a time) and of 8 (whole texels: 4 at a time); channel block 1 takes
  // channels 4, 5 from the first input and 6, 7 from the second.
  for (int64_t W : {6, 8}) {
    auto& ctx = test::context();
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE("W " + std::to_string(W) + ", seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    ConvParams p = conv3(13, 9, 3, 1, 1);
    ConvWeights w{test::random_vector(rng, 13 * 9 * 27), {}, {}, {}};
    const vk::Shape sa{2, 6, 3, 5, W}, sb{2, 7, 3, 5, W}, sc{2, 13, 3, 5, W};
    const auto a = test::random_vector(rng, vk::numel(sa)), b = test::random_vector(rng, vk::numel(sb));
    expect_concat_matches(ctx, ops::Conv(ctx, p, w, "concat"), p, w, sa, a, sb, b, sc);
  }
}

TEST(Conv, RejectsBadShapes) {
  auto& ctx = test::context();
  ConvParams p = conv2(4, 4, 3, 1, 1);
  EXPECT_THROW(ops::Conv(ctx, p, ConvWeights{std::vector<float>(10), {}, {}, {}}, "short_weight"), Error);
  ops::Conv conv(ctx, p, ConvWeights{std::vector<float>(4 * 4 * 9), {}, {}, {}}, "c");
  auto in = vk::Tensor::create(ctx, {1, 5, 8, 8}, "five_channels");
  auto out = vk::Tensor::create(ctx, {1, 4, 8, 8});
  vk::Recorder rec(ctx);
  EXPECT_THROW(conv.record(rec, in, out), Error);
}

TEST(Conv, BatchSplitThatWouldMisalignABindingIsAClearError) {
  // 3 samples of 1x5x7 (35 elements: not a multiple of 4) with room for one sample per binding: a chunk of one
  // sample would start a texel view off a 16-byte boundary, which Vulkan forbids.
  vk::ContextOptions o = test::test_options();
  o.max_bind_range = 1 << 10;
  auto ctx = test::make_context(o);
  ConvParams p = conv2(1, 1, 1, 1, 0);
  ops::Conv conv(*ctx, p, ConvWeights{{2.0f}, {}, {}, {}}, "odd_batch");
  auto in = vk::Tensor::create(*ctx, {3, 1, 5, 7}), out = vk::Tensor::create(*ctx, {3, 1, 5, 7});
  vk::Recorder rec(*ctx);
  try {
    conv.record(rec, in, out);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("odd_batch"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("16-byte"), std::string::npos) << e.what();
  }
  test::expect_no_validation_messages(*ctx);
}

TEST(Conv, Conv2dDilation2) {
  // PSMNet layer4: 3x3, dilation 2, padding 2, stride 1 (output extent = input extent).
  std::vector<Case> cases = {
      {"dil2_32to32_bn", conv2(32, 32, 3, 1, 2, 2), {2, 32, 13, 22}, false, true},
      {"dil2_odd_bias", conv2(5, 9, 3, 1, 2, 2), {1, 5, 7, 11}, true},
      {"dil2_res", conv2(16, 16, 3, 1, 2, 2), {1, 16, 9, 17}, false, true},
  };
  cases[0].p.act = Activation::kRelu;
  cases[2].p.residual = Residual::kAfterAct;  // a basic block's second conv: bn(conv(x)) + x
  for (auto& c : cases) {
    ops::Conv probe(test::context(), c.p, ConvWeights{std::vector<float>(c.p.cin * c.p.cout * 9), {}, {}, {}}, "p");
    EXPECT_EQ(probe.output_shape(c.in), (vk::Shape{c.in[0], c.p.cout, c.in[2], c.in[3]})) << c.name;
    run_case(c);
  }
}

TEST(Conv, SplitsOneLargeSample3D) {
  auto deconv = [](int ci, int co) {
    ConvParams p = conv3(ci, co, 3, 2, 1);
    p.transposed = true;
    p.output_padding = {1, 1, 1};
    return p;
  };
  std::vector<Case> cases = {
      {"k3_s1_p1", conv3(8, 8, 3, 1, 1), {1, 8, 12, 20, 24}, false, true},
      {"k3_s1_res_before", conv3(8, 12, 3, 1, 1), {2, 8, 12, 16, 24}, true, true},
      {"k3_s2", conv3(8, 16, 3, 2, 1), {1, 8, 13, 20, 24}, false, true},
      {"deconv_k3_s2_op1", deconv(16, 8), {1, 16, 6, 10, 14}, false, true},
      {"k5_p4_d2_res", conv3(4, 4, 5, 1, 4, 2), {1, 4, 35, 8, 10}, false, true},
      {"k1", conv3(24, 20, 1, 1, 0), {1, 24, 8, 14, 20}, true},
      {"wide_out_64", conv3(8, 64, 3, 1, 1), {1, 8, 5, 12, 14}, false, true},
  };
  cases[0].p.act = Activation::kRelu;
  cases[1].p.residual = Residual::kBeforeAct, cases[1].p.act = Activation::kRelu;
  cases[3].p.residual = Residual::kBeforeAct;  // the hourglass: deconv + skip
  cases[4].p.residual = Residual::kAfterAct, cases[4].p.act = Activation::kRelu;
  cases[5].p.act = Activation::kSigmoid;
  for (auto& c : cases) run_split_case(c);
  // 7^3: its weights alone (5504 texels) exceed 64 KiB, so a 128 KiB context; 7 packed planes per slab at least.
  static std::unique_ptr<vk::Context> ctx128 = [] {
    vk::ContextOptions o = test::test_options();
    o.max_bind_range = 128 * 1024;
    o.pool_block_bytes = 16ull << 20;
    return test::make_context(o);
  }();
  Case k7{"k7_p3", conv3(4, 8, 7, 1, 3), {1, 4, 26, 20, 24}, false, true};
  k7.p.act = Activation::kRelu;
  run_split_case(k7, *ctx128);
}

TEST(Conv, SplitsOneLargeSample2D) {
  ConvParams dec = conv2(16, 12, 3, 2, 1);
  dec.transposed = true;
  dec.output_padding = {1, 1, 1};
  std::vector<Case> cases = {
      {"k3_s1", conv2(12, 16, 3, 1, 1), {1, 12, 60, 64}, true, true},
      {"k3_s2_res", conv2(16, 24, 3, 2, 1), {2, 16, 63, 61}, false, true},
      {"k3_d2_p2", conv2(16, 16, 3, 1, 2, 2), {1, 16, 50, 56}, false, true},
      {"deconv_k3_s2_op1", dec, {1, 16, 30, 36}, false, true},
  };
  cases[0].p.act = Activation::kRelu;
  cases[1].p.residual = Residual::kAfterAct, cases[1].p.act = Activation::kRelu;
  cases[2].p.residual = Residual::kBeforeAct, cases[2].p.act = Activation::kRelu;
  for (auto& c : cases) run_split_case(c);
}

TEST(Conv, SplitConcatOfTwoInputs) {
  // A large sample whose channels come from two tensors, the boundary inside a channel block (6 = 4 + 2).
  auto& ctx = test::small_bind_context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  ConvParams p = conv3(13, 9, 3, 1, 1);
  ConvWeights w{test::random_vector(rng, 13 * 9 * 27), test::random_vector(rng, 9), {}, {}};
  const vk::Shape sa{1, 6, 10, 14, 16}, sb{1, 7, 10, 14, 16}, sc{1, 13, 10, 14, 16};
  const auto a = test::random_vector(rng, vk::numel(sa)), b = test::random_vector(rng, vk::numel(sb));
  ops::Conv conv(ctx, p, w, "split_concat");
  EXPECT_TRUE(conv.packed_layout(sc).slab_major);
  expect_concat_matches(ctx, conv, p, w, sa, a, sb, b, sc);
}

TEST(Conv, FittingSamplesKeepTheirLayoutAndDispatches) {
  // The fast path: channel-major layout, one pack and one conv dispatch for a batch that fits.
  auto& ctx = test::context();
  ConvParams p = conv3(8, 8, 3, 1, 1);
  ops::Conv conv(ctx, p, ConvWeights{std::vector<float>(8 * 8 * 27), {}, {}, {}}, "fits");
  const vk::Shape in{3, 8, 6, 8, 10};
  EXPECT_FALSE(conv.packed_layout(in).slab_major);
  auto x = test::upload(ctx, in, std::vector<float>(vk::numel(in), 1.0f));
  auto out = vk::Tensor::create(ctx, conv.output_shape(in));
  vk::Recorder rec(ctx);
  conv.record(rec, x, out);
  EXPECT_EQ(rec.dispatches(), 2u);
}

TEST(Conv, OnePlaneOverTheLimitIsAClearError) {
  // One packed D plane of 16 channel blocks x 42 x 42 texels (451 KiB) cannot fit a 64 KiB binding.
  auto& ctx = test::small_bind_context();
  ConvParams p = conv3(64, 8, 3, 1, 1);
  ops::Conv conv(ctx, p, ConvWeights{std::vector<float>(64 * 8 * 27), {}, {}, {}}, "huge_plane_layer");
  const vk::Shape in{1, 64, 2, 40, 40};
  auto x = vk::Tensor::create(ctx, in, "x");
  auto out = vk::Tensor::create(ctx, conv.output_shape(in), "y");
  vk::Recorder rec(ctx);
  try {
    conv.record(rec, x, out);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge_plane_layer"), std::string::npos) << e.what();
  }
}

TEST(Conv, PackReferenceFollowsTheSlabMajorOrder) {
  // A slab-major layout written by Conv::pack matches pack_reference (which other producers are tested against).
  auto& ctx = test::small_bind_context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  for (int dims : {2, 3}) {
    ConvParams p = dims == 3 ? conv3(7, 4, 3, 1, 1) : conv2(7, 4, 3, 1, 1);
    const vk::Shape in = dims == 3 ? vk::Shape{1, 7, 9, 20, 22} : vk::Shape{1, 7, 60, 70};
    ops::Conv conv(ctx, p, ConvWeights{std::vector<float>(7 * 4 * (dims == 3 ? 27 : 9)), {}, {}, {}}, "pk");
    const auto L = conv.packed_layout(in);
    ASSERT_TRUE(L.slab_major) << dims;
    auto x = test::random_vector(rng, vk::numel(in));
    auto xt = test::upload(ctx, in, x);
    auto packed = test::poisoned(ctx, conv.scratch_shape(in));
    vk::Recorder rec(ctx);
    conv.pack(rec, xt, nullptr, packed);
    rec.submit_and_wait();
    EXPECT_EQ(packed.download(ctx), ops::pack_reference(x, in, dims, L)) << dims;
  }
  test::expect_no_validation_messages(ctx);
}
