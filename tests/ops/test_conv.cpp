// ops/conv on the device against conv_reference; and conv_reference itself against hand-computed values.
#include <gtest/gtest.h>

#include "common/vk_test.hpp"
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

void run_case(const Case& c) {
  auto& ctx = test::context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("case " + c.name + ", seed " + std::to_string(seed) + " (rerun with SNVC_TEST_SEED)");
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
  {
    vk::Recorder rec(ctx);
    conv.record(rec, xin, out, res.empty() ? nullptr : &rt);
    rec.submit_and_wait();
  }
  const auto want = ops::conv_reference(c.p, w, x, c.in, res.empty() ? nullptr : &res);
  const double err = test::rel_err(out.download(ctx), want);
  // fp32 sums of up to ~10^4 products in a different order than the double reference.
  EXPECT_LE(err, 1e-5) << c.name;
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
  auto& ctx = test::context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  ConvParams p = conv3(13, 9, 3, 1, 1);
  ConvWeights w{test::random_vector(rng, 13 * 9 * 27), {}, {}, {}};
  const vk::Shape sa{2, 6, 3, 5, 6}, sb{2, 7, 3, 5, 6}, sc{2, 13, 3, 5, 6};
  auto a = test::random_vector(rng, vk::numel(sa)), b = test::random_vector(rng, vk::numel(sb));
  std::vector<float> cat;
  for (int n = 0; n < 2; ++n) {
    const size_t pa = a.size() / 2, pb = b.size() / 2;
    cat.insert(cat.end(), a.begin() + n * pa, a.begin() + (n + 1) * pa);
    cat.insert(cat.end(), b.begin() + n * pb, b.begin() + (n + 1) * pb);
  }
  ops::Conv conv(ctx, p, w, "concat");
  auto ta = test::upload(ctx, sa, a), tb = test::upload(ctx, sb, b);
  auto out = test::poisoned(ctx, conv.output_shape(sc));
  vk::Recorder rec(ctx);
  conv.record(rec, ta, out, nullptr, &tb);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(out.download(ctx), ops::conv_reference(p, w, cat, sc)), 1e-5);
  test::expect_no_validation_messages(ctx);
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
