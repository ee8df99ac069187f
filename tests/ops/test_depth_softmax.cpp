// ops/depth_softmax (softmax over D, soft-argmax) on the device against depth_softmax_reference; the
// reference against hand-computed values; extreme logits; the split paths (pixel ranges, plane chunks) under
// a low limit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/depth_softmax.hpp"

using namespace snvc;

namespace {

// exp (llvmpipe's approximation: a few ulp), sums of D <= 192 terms in fp32, one division. Measured on
// lavapipe:
// <= 2.1e-7 (SNVC_TEST_VERBOSE=1 prints every case's error).
constexpr double kTol = 1e-6;

enum class Out { kBoth, kProbs, kDepth };

// The depth head's labels d_j = 40.2 - 0.2 j.
std::vector<float> head_labels(int64_t D) {
  std::vector<float> l(static_cast<size_t>(D));
  for (int64_t j = 0; j < D; ++j)
    l[static_cast<size_t>(j)] = static_cast<float>(40.2 - 0.2 * static_cast<double>(j));
  return l;
}

size_t check(vk::Context& ctx, const vk::Shape& s, const std::vector<float>& x, Out which, bool labelled,
             const std::string& name, uint32_t seed) {
  SCOPED_TRACE(name + " " + vk::shape_str(s) + (labelled ? " labels" : " index labels") + ", " +
               test::seed_note(seed));
  const int64_t N = s[0], D = s[s.size() - 3], H = s[s.size() - 2], W = s.back();
  const auto lab = head_labels(D);
  auto tx = test::upload(ctx, s, x, "logits"), tl = test::upload(ctx, {D}, lab, "labels");
  auto probs = test::poisoned(ctx, s, "probs"), depth = test::poisoned(ctx, {N, H, W}, "depth");
  vk::Recorder rec(ctx);
  ops::depth_softmax(ctx, rec, tx, which == Out::kDepth ? nullptr : &probs,
                     which == Out::kProbs ? nullptr : &depth, labelled ? &tl : nullptr);
  rec.submit_and_wait();
  std::vector<float> want_depth;
  const auto want = ops::depth_softmax_reference(x, s, &want_depth, labelled ? &lab : nullptr);
  if (which != Out::kDepth) {
    const auto got = probs.download(ctx);
    const double e = test::rel_err(got, want);
    EXPECT_LE(e, kTol) << "probs";
    if (std::getenv("SNVC_TEST_VERBOSE")) std::printf("%s probs rel err %.3g\n", name.c_str(), e);
    // Each pixel's probabilities sum to 1.
    const int64_t P = H * W;
    double worst = 0;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t p = 0; p < P; ++p) {
        double sum = 0;
        for (int64_t j = 0; j < D; ++j) sum += got[static_cast<size_t>((n * D + j) * P + p)];
        worst = std::max(worst, std::abs(sum - 1));
      }
    EXPECT_LE(worst, 1e-5) << "probabilities do not sum to 1";
  }
  if (which != Out::kProbs) {
    const double e = test::rel_err(depth.download(ctx), want_depth);
    EXPECT_LE(e, kTol) << "depth";
    if (std::getenv("SNVC_TEST_VERBOSE")) std::printf("%s depth rel err %.3g\n", name.c_str(), e);
  }
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

size_t run_case(vk::Context& ctx, const vk::Shape& s, Out which, bool labelled, const std::string& name,
                float range = 8.0f) {
  const uint32_t seed = test::fresh_seed();
  std::mt19937 rng(seed);
  return check(ctx, s, test::random_vector(rng, static_cast<size_t>(vk::numel(s)), -range, range), which,
               labelled, name, seed);
}

// Pixel-by-pixel extreme patterns (pixel p uses pattern p % 6): all +80, all -80, alternating +-80, one plane
// at +80 with the rest at -80, all equal at 0, one plane 1e-3 above the rest.
std::vector<float> extreme_logits(const vk::Shape& s) {
  const int64_t N = s[0], D = s[s.size() - 3], P = s[s.size() - 2] * s.back();
  std::vector<float> x(static_cast<size_t>(vk::numel(s)));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t j = 0; j < D; ++j)
      for (int64_t p = 0; p < P; ++p) {
        const int64_t k = p % 6, hot = (p / 6 + n) % D;
        float v = 0;
        if (k == 0) v = 80;
        if (k == 1) v = -80;
        if (k == 2) v = j % 2 ? 80.0f : -80.0f;
        if (k == 3) v = j == hot ? 80.0f : -80.0f;
        if (k == 5) v = j == hot ? 1e-3f : 0.0f;
        x[static_cast<size_t>((n * D + j) * P + p)] = v;
      }
  return x;
}

}  // namespace

TEST(DepthSoftmaxReference, HandComputed) {
  // Two planes with logits 0 and ln 3: probs 1/4, 3/4; labels (10, 20) -> 17.5; index labels -> 0.75.
  std::vector<float> depth;
  const std::vector<float> lab{10, 20};
  auto p = ops::depth_softmax_reference({0.0f, std::log(3.0f)}, {1, 2, 1, 1}, &depth, &lab);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NEAR(p[0], 0.25, 1e-7);
  EXPECT_NEAR(p[1], 0.75, 1e-7);
  ASSERT_EQ(depth.size(), 1u);
  EXPECT_NEAR(depth[0], 17.5, 1e-5);
  ops::depth_softmax_reference({0.0f, std::log(3.0f)}, {1, 2, 1, 1}, &depth, nullptr);
  EXPECT_NEAR(depth[0], 0.75, 1e-7);
  // Two pixels, 4 equal planes each (as [N, 1, D, H, W]): 1/4 everywhere; index soft-argmax 1.5.
  p = ops::depth_softmax_reference(std::vector<float>(8, 5.0f), {1, 1, 4, 1, 2}, &depth, nullptr);
  EXPECT_EQ(p, std::vector<float>(8, 0.25f));
  EXPECT_EQ(depth, (std::vector<float>{1.5f, 1.5f}));
  // Planes strided by H*W: pixel 0 has logits (80, -80), pixel 1 (-80, 80): one-hot, no NaN.
  p = ops::depth_softmax_reference({80, -80, -80, 80}, {1, 2, 1, 2}, &depth, &lab);
  EXPECT_EQ(p, (std::vector<float>{1, 0, 0, 1}));
  EXPECT_EQ(depth, (std::vector<float>{10, 20}));
  EXPECT_THROW(ops::depth_softmax_reference({1, 2}, {1, 2, 1, 1}, nullptr, &p),
               Error);  // 4 labels for 2 planes
}

TEST(DepthSoftmax, OnePass) {
  auto& ctx = test::context();
  run_case(ctx, {1, 48, 17, 29}, Out::kBoth, true, "depth_head_like");
  run_case(ctx, {2, 7, 5, 70}, Out::kBoth, false, "index_labels");
  run_case(ctx, {1, 192, 3, 67}, Out::kBoth, true, "192_planes", 20.0f);
  run_case(ctx, {2, 1, 12, 9, 11}, Out::kBoth, true, "five_d_input");
  run_case(ctx, {1, 13, 6, 7}, Out::kProbs, true, "probs_only");
  run_case(ctx, {3, 11, 9, 13}, Out::kDepth, true, "depth_only");
  run_case(ctx, {1, 1, 5, 3}, Out::kBoth, true, "one_plane");
}

TEST(DepthSoftmax, ExtremeLogitsStayFinite) {
  for (auto* ctx : {&test::context(), &test::small_bind_context()}) {
    for (const vk::Shape& s : {vk::Shape{2, 8, 5, 13}, vk::Shape{1, 40, 24, 30}}) {
      const auto x = extreme_logits(s);
      // rel_err is +inf on any NaN or inf, so these also check that every output is finite.
      check(*ctx, s, x, Out::kBoth, true, "extreme", 0);
      check(*ctx, s, x, Out::kDepth, false, "extreme_depth_only", 0);
    }
  }
}

TEST(DepthSoftmax, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();  // 16381 R32F / 4096 RGBA32F texels per binding
  // One pass, sample slabs: 4800 elements per sample, 19200 in all.
  EXPECT_GT(run_case(ctx, {4, 8, 20, 30}, Out::kBoth, true, "sample_slabs"), 1u);
  // One pass, pixel ranges: 7 * 2100 + 1024 fits, 8 * 2100 does not.
  EXPECT_GT(run_case(ctx, {1, 8, 30, 70}, Out::kBoth, true, "pixel_ranges"), 1u);
  EXPECT_GT(run_case(ctx, {1, 2, 90, 100}, Out::kDepth, false, "pixel_ranges_depth_only"), 1u);
  // Plane chunks: 47 * 600 > 16381 -> chunks of 27 planes: 2 stats + 2 apply dispatches.
  EXPECT_GE(run_case(ctx, {1, 48, 20, 30}, Out::kBoth, true, "plane_chunks"), 4u);
  EXPECT_GE(run_case(ctx, {1, 48, 20, 30}, Out::kDepth, true, "plane_chunks_depth_only"), 3u);
  EXPECT_GE(run_case(ctx, {1, 48, 20, 30}, Out::kProbs, false, "plane_chunks_probs_only"), 4u);
  // Chunks of 13 planes, one sample per box: 2 boxes x (4 stats + 4 apply).
  EXPECT_GE(run_case(ctx, {2, 40, 24, 50}, Out::kBoth, false, "chunks_per_sample"), 16u);
  // A plane of 20000 pixels exceeds one binding: chunks of 1 plane, pixel pieces of <= 4096 (the state's
  // RGBA32F limit).
  EXPECT_GE(run_case(ctx, {1, 3, 100, 200}, Out::kBoth, true, "plane_pieces", 30.0f), 30u);
  EXPECT_GE(run_case(ctx, {1, 1, 2, 100, 200}, Out::kDepth, true, "plane_pieces_5d_depth"), 10u);
}

TEST(DepthSoftmax, RejectsBadArguments) {
  auto& ctx = test::context();
  auto x = vk::Tensor::create(ctx, {1, 4, 3, 5}, "logits"), p = vk::Tensor::create(ctx, {1, 4, 3, 5}, "p");
  auto p_bad = vk::Tensor::create(ctx, {1, 4, 5, 3}, "p_bad"), d = vk::Tensor::create(ctx, {1, 3, 5}, "d");
  auto d_bad = vk::Tensor::create(ctx, {1, 3, 4}, "d_bad"), l_bad = vk::Tensor::create(ctx, {5}, "l_bad");
  auto x5 = vk::Tensor::create(ctx, {1, 2, 4, 3, 5}, "logits5");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::depth_softmax(ctx, rec, x, nullptr, nullptr, nullptr), Error);
  EXPECT_THROW(ops::depth_softmax(ctx, rec, x, &p_bad, nullptr, nullptr), Error);
  EXPECT_THROW(ops::depth_softmax(ctx, rec, x, &p, &d_bad, nullptr), Error);
  EXPECT_THROW(ops::depth_softmax(ctx, rec, x, &p, &d, &l_bad), Error);
  EXPECT_THROW(ops::depth_softmax(ctx, rec, x5, nullptr, &d, nullptr), Error);  // [N, C > 1, D, H, W]
  EXPECT_EQ(rec.dispatches(), 0u);
}
