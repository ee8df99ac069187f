// ops::grid_sample_packed (both views straight into a conv's packed input) against grid_sample_reference +
// pack_reference, and the convolutions that read it (Conv::record_packed) against conv_reference.
#include <gtest/gtest.h>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"
#include "snvc/ops/grid_sample.hpp"

using namespace snvc;

namespace {

// Voxel [N, 2C, D, H, W] from the two views' reference samples ([N, C, P] each).
std::vector<float> voxel_reference(const std::vector<float>& l, const std::vector<float>& r, int64_t N, int64_t C,
                                   int64_t P) {
  std::vector<float> v(static_cast<size_t>(N * 2 * C * P));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t p = 0; p < P; ++p) {
        v[static_cast<size_t>((n * 2 * C + c) * P + p)] = l[static_cast<size_t>((n * C + c) * P + p)];
        v[static_cast<size_t>((n * 2 * C + C + c) * P + p)] = r[static_cast<size_t>((n * C + c) * P + p)];
      }
  return v;
}

void run(vk::Context& ctx, int64_t N, bool expect_split) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  const int64_t C = 8, Hf = 9, Wf = 11;
  const std::array<int64_t, 3> vox{3, 5, 7};
  const int64_t P = vox[0] * vox[1] * vox[2];
  const auto fl = test::random_vector(rng, N * C * Hf * Wf), fr = test::random_vector(rng, N * C * Hf * Wf);
  // Grid points mostly inside [-1, 1], some outside (zero padding, partially outside neighbours).
  const auto gl = test::random_vector(rng, N * P * 2, -1.2f, 1.2f), gr = test::random_vector(rng, N * P * 2, -1.2f, 1.2f);
  ops::ConvParams p3;
  p3.dims = 3, p3.cin = 2 * C, p3.cout = 12, p3.kernel = {3, 3, 3}, p3.pad = {1, 1, 1};
  ops::ConvParams p1 = p3;
  p1.kernel = {1, 1, 1}, p1.pad = {0, 0, 0}, p1.cout = 4, p1.act = ops::Activation::kRelu;
  ops::ConvWeights w3{test::random_vector(rng, 2 * C * 12 * 27), {}, {}, {}}, w1{test::random_vector(rng, 2 * C * 4), {}, {}, {}};
  ops::Conv c3(ctx, p3, w3, "c3"), c1(ctx, p1, w1, "c1");
  const vk::Shape vshape{N, 2 * C, vox[0], vox[1], vox[2]};
  const auto L = ops::PackedLayout::cover(c3.packed_layout(vshape), c1.packed_layout(vshape));
  auto tfl = test::upload(ctx, {N, C, Hf, Wf}, fl, "feat_left"), tfr = test::upload(ctx, {N, C, Hf, Wf}, fr, "feat_right");
  auto tgl = test::upload(ctx, {N, P, 2}, gl, "grid_left"), tgr = test::upload(ctx, {N, P, 2}, gr, "grid_right");
  auto packed = test::poisoned(ctx, L.shape(N), "packed");
  auto o3 = test::poisoned(ctx, c3.output_shape(vshape), "o3"), o1 = test::poisoned(ctx, c1.output_shape(vshape), "o1");
  vk::Recorder rec(ctx);
  ops::grid_sample_packed(ctx, rec, tfl, tfr, tgl, tgr, vox, packed, L, false);
  const size_t gs = rec.dispatches();
  EXPECT_EQ(gs > 1, expect_split);
  c3.record_packed(rec, packed, L, vshape, o3);
  c1.record_packed(rec, packed, L, vshape, o1);
  rec.submit_and_wait();
  const auto vox_ref = voxel_reference(ops::grid_sample_reference(fl, {N, C, Hf, Wf}, gl, false),
                                       ops::grid_sample_reference(fr, {N, C, Hf, Wf}, gr, false), N, C, P);
  // Same float formula as shaders/grid_sample.comp: only float-vs-double rounding.
  EXPECT_LE(test::rel_err(packed.download(ctx), ops::pack_reference(vox_ref, vshape, 3, L)), 1e-6);
  EXPECT_LE(test::rel_err(o3.download(ctx), ops::conv_reference(p3, w3, vox_ref, vshape)), 1e-5);
  EXPECT_LE(test::rel_err(o1.download(ctx), ops::conv_reference(p1, w1, vox_ref, vshape)), 1e-5);
  test::expect_no_validation_messages(ctx);
}

}  // namespace

TEST(GridSamplePacked, MatchesReferenceAndFeedsConvs) { run(test::context(), 2, false); }

TEST(GridSamplePacked, SplitsBySampleUnderLowBindLimit) {
  vk::ContextOptions o = test::test_options();
  o.max_bind_range = 48 << 10;  // one sample's packed input (4 x 5 x 7 x 9 texels = 20 KiB) fits, three do not
  auto ctx = test::make_context(o);
  run(*ctx, 3, true);
}

TEST(GridSamplePacked, RejectsBadShapes) {
  auto& ctx = test::context();
  auto f = vk::Tensor::create(ctx, {1, 6, 4, 4}), g = vk::Tensor::create(ctx, {1, 8, 2});
  ops::PackedLayout L;
  L.c4 = 3, L.ext = {2, 2, 2};
  auto out = vk::Tensor::create(ctx, L.shape(1));
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::grid_sample_packed(ctx, rec, f, f, g, g, {2, 2, 2}, out, L, false), Error);  // 6 % 4 != 0
}
