// ops::Conv with ConvAlgo::kWinograd (Winograd F(m, r) along x) on the device against conv_reference (double),
// and the 1-D transforms themselves in double.
#include <gtest/gtest.h>

#include <cstdlib>

#include "ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"
#include "snvc/ops/winograd.hpp"

using namespace snvc;
using ops::Activation;
using ops::ConvAlgo;
using ops::ConvParams;
using ops::ConvWeights;
using ops::Residual;

namespace {

ConvParams conv(int dims, int ci, int co, int k, int pad, int m) {
  ConvParams p;
  p.dims = dims, p.cin = ci, p.cout = co;
  p.kernel = {k, k, k}, p.pad = {pad, pad, pad};
  p.algo = ConvAlgo::kWinograd;
  p.winograd_tile = m;
  p.winograd_tile_y = 0;
  return p;
}

// conv() with Winograd F(my, k) along y as well.
ConvParams conv_xy(int dims, int ci, int co, int k, int pad, int m, int my) {
  ConvParams p = conv(dims, ci, co, k, pad, m);
  p.winograd_tile_y = my;
  return p;
}

ConvWeights random_weights(std::mt19937& rng, const ConvParams& p, bool bn) {
  int taps = 1;
  for (int a = (p.dims == 3 ? 0 : 1); a < 3; ++a) taps *= p.kernel[a];
  ConvWeights w;
  w.weight = test::random_vector(rng, static_cast<size_t>(p.cin) * p.cout * taps, -0.5f, 0.5f);
  w.bias = test::random_vector(rng, p.cout);
  if (bn) w.scale = test::random_vector(rng, p.cout, 0.5f, 1.5f), w.shift = test::random_vector(rng, p.cout);
  return w;
}

struct Result {
  double err = 0;
  size_t dispatches = 0;
  int tile = 0, tile_y = 0;
};

Result run(vk::Context& ctx, const ConvParams& p, const vk::Shape& in, uint32_t seed, bool bn = true) {
  std::mt19937 rng(seed);
  const ConvWeights w = random_weights(rng, p, bn);
  const auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(in)));
  ops::Conv c(ctx, p, w, "wino");
  const auto oshape = c.output_shape(in);
  std::vector<float> res;
  if (p.residual != Residual::kNone) res = test::random_vector(rng, static_cast<size_t>(vk::numel(oshape)));
  auto xin = test::upload(ctx, in, x);
  auto out = test::poisoned(ctx, oshape);
  vk::Tensor rt;
  if (!res.empty()) rt = test::upload(ctx, oshape, res, "residual");
  Result r;
  r.tile = c.winograd_tile();
  r.tile_y = c.winograd_tile_y();
  {
    vk::Recorder rec(ctx);
    c.record(rec, xin, out, res.empty() ? nullptr : &rt);
    r.dispatches = rec.dispatches();
    rec.submit_and_wait();
  }
  r.err = test::rel_err(out.download(ctx), ops::conv_reference(p, w, x, in, res.empty() ? nullptr : &res));
  test::expect_no_validation_messages(ctx);
  return r;
}

// One Winograd conv per case on fresh random inputs: its tiles, its dispatch count and its error bound.
struct TileCase {
  std::string name;
  ConvParams p;
  vk::Shape in;
  double bound;
};

void expect_tiles(const std::vector<TileCase>& cases, size_t dispatches, const std::string& what) {
  for (const auto& c : cases) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(c.name + ", " + test::seed_note(seed));
    const Result r = run(test::context(), c.p, c.in, seed);
    EXPECT_EQ(r.tile, c.p.winograd_tile);
    EXPECT_EQ(r.tile_y, c.p.winograd_tile_y);
    EXPECT_EQ(r.dispatches, dispatches) << what;
    EXPECT_LE(r.err, c.bound) << c.name;
  }
}

}  // namespace

// The identity y = AT ((G g) .* (BT d)) = correlation, in double, for every supported (m, r).
TEST(Winograd1D, TransformsComputeTheCorrelation) {
  std::mt19937 rng(test::fresh_seed());
  for (int r = 2; r <= 8; ++r)
    for (int m = 1; m + r - 1 <= 10; ++m) {
      const auto t = ops::winograd_1d(m, r);
      ASSERT_EQ(t.alpha, m + r - 1);
      std::uniform_real_distribution<double> U(-1, 1);
      std::vector<double> g(r), d(t.alpha);
      for (auto& v : g) v = U(rng);
      for (auto& v : d) v = U(rng);
      std::vector<double> prod(t.alpha);
      for (int j = 0; j < t.alpha; ++j) {
        double gg = 0, dd = 0;
        for (int k = 0; k < r; ++k) gg += t.g[j * r + k] * g[k];
        for (int l = 0; l < t.alpha; ++l) dd += t.bt[j * t.alpha + l] * d[l];
        prod[j] = gg * dd;
      }
      for (int i = 0; i < m; ++i) {
        double y = 0, want = 0;
        for (int j = 0; j < t.alpha; ++j) y += t.at[i * t.alpha + j] * prod[j];
        for (int k = 0; k < r; ++k) want += g[k] * d[i + k];
        EXPECT_NEAR(y, want, 1e-9) << "F(" << m << ", " << r << ") output " << i;
      }
    }
  EXPECT_THROW(ops::winograd_1d(5, 7), Error);  // alpha 11
  EXPECT_THROW(ops::winograd_1d(0, 3), Error);
}

// Relative error (L2 over the output) against the double reference, per tile: fp32 through the transforms
// grows with alpha and with the points' magnitude (F(4, 7) uses +-3/2). Largest seen in three runs on lavapipe
// (fresh seeds): F(2,3) 2.7e-7, F(4,3) 6.7e-7, F(6,3) 1.3e-6, F(4,5) 1.4e-6, F(6,5) 8.4e-6 (32 channels), F(2,7)
// 3.1e-6, F(4,7) 1.2e-5, 2D F(4,3) 4.8e-7 (the direct conv: ~2e-7); the bounds are ~3x those. K = 49 * 32 terms for
// conv1's 7^3 32 -> 16.
TEST(ConvWinograd, MatchesTheReferencePerTile) {
  std::vector<TileCase> cases = {
      {"3d k3 F(2,3)", conv(3, 16, 16, 3, 1, 2), {2, 16, 6, 7, 21}, 1e-6},
      {"3d k3 F(4,3)", conv(3, 16, 16, 3, 1, 4), {2, 16, 6, 7, 21}, 2e-6},
      {"3d k3 F(6,3) 32->32", conv(3, 32, 32, 3, 1, 6), {1, 32, 5, 6, 26}, 4e-6},
      {"3d k5 F(4,5)", conv(3, 16, 16, 5, 2, 4), {2, 16, 6, 8, 24}, 5e-6},
      {"3d k5 F(6,5) 32->32", conv(3, 32, 32, 5, 2, 6), {1, 32, 6, 8, 36}, 2.5e-5},
      {"3d k7 F(2,7)", conv(3, 32, 16, 7, 3, 2), {1, 32, 8, 9, 24}, 1e-5},
      {"3d k7 F(4,7) conv1", conv(3, 32, 16, 7, 3, 4), {1, 32, 8, 9, 48}, 4e-5},
      {"2d k3 F(4,3) 64->64", conv(2, 64, 64, 3, 1, 4), {2, 64, 13, 30}, 2e-6},
      {"2d k3 F(4,3) 5->3 odd channels", conv(2, 5, 3, 3, 1, 4), {1, 5, 9, 11}, 2e-6},
  };
  cases[1].p.act = Activation::kRelu, cases[1].p.residual = Residual::kBeforeAct;
  cases[6].p.act = Activation::kSigmoid, cases[6].p.residual = Residual::kAfterAct;
  expect_tiles(cases, 3, "transforming re-layout, GEMM, output transform");
}

// Two-axis Winograd (x and y transformed, the GEMMs over the z taps only) against the double reference: output
// extents along y that are not whole tiles, the epilogue's residual and activations, dilation along x and stride
// along z, 2D. fp32 error multiplies across the axes; largest seen in three runs on lavapipe (fresh seeds, AVX-512):
// 5.6e-7, 9.6e-7, 1.5e-5, 2.7e-5 (F(4, 7) along x alone: 1.2e-5), 9.5e-7; the bounds ~3x those.
TEST(ConvWinograd, TwoAxisMatchesTheReference) {
  std::vector<TileCase> cases = {
      {"3d k3 F(2,3) x F(4,3)", conv_xy(3, 16, 16, 3, 1, 4, 2), {2, 16, 6, 7, 21}, 2e-6},
      {"3d k3 F(4,3) x F(4,3) 5->3", conv_xy(3, 5, 3, 3, 1, 4, 4), {1, 5, 4, 10, 9}, 3e-6},
      {"3d k5 F(4,5) x F(6,5)", conv_xy(3, 16, 16, 5, 2, 6, 4), {1, 16, 6, 9, 24}, 5e-5},
      {"3d k7 F(2,7) x F(4,7) conv1", conv_xy(3, 32, 16, 7, 3, 4, 2), {1, 32, 8, 9, 48}, 8e-5},
      {"2d k3 F(4,3) x F(4,3) 16->24", conv_xy(2, 16, 24, 3, 1, 4, 4), {2, 16, 13, 30}, 3e-6},
  };
  cases[0].p.act = Activation::kRelu, cases[0].p.residual = Residual::kBeforeAct;
  cases[3].p.act = Activation::kSigmoid, cases[3].p.residual = Residual::kAfterAct;
  cases[2].p.dilation = {1, 1, 2}, cases[2].p.pad = {2, 2, 4};
  cases[1].p.stride = {2, 1, 1};
  expect_tiles(cases, 5, "re-layout, transforms along x and y, GEMM, output transform");
}

// Strides and dilations along y and z (x stays stride 1), dilation along x (residue tiles: V-A's conv3 is 5^3
// dilated by 2), an output row that is not a whole number of tiles, and a 1-tap z kernel.
TEST(ConvWinograd, StridesAndDilations) {
  ConvParams a = conv(3, 8, 12, 3, 1, 4);
  a.stride = {2, 2, 1};
  ConvParams b = conv(3, 8, 8, 3, 2, 4);
  b.dilation = {2, 2, 1};
  b.pad = {2, 2, 1};
  ConvParams c = conv(3, 8, 8, 5, 2, 4);
  c.kernel = {1, 3, 5}, c.pad = {0, 1, 2};
  ConvParams d = conv(3, 16, 16, 5, 4, 4);
  d.dilation = {2, 2, 2};
  ConvParams e = conv(2, 8, 8, 3, 3, 4);
  e.dilation = {1, 1, 3};
  for (const auto& [p, in] : std::vector<std::pair<ConvParams, vk::Shape>>{
           {a, {2, 8, 7, 9, 19}}, {b, {1, 8, 6, 7, 13}}, {c, {1, 8, 3, 5, 17}}, {d, {1, 16, 6, 8, 27}},
           {e, {2, 8, 5, 22}}}) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(test::seed_note(seed));
    EXPECT_LE(run(test::context(), p, in, seed).err, 2e-6);
  }
}

// A packed layout wider than the layer needs (shared with another conv, as conv1 shares grid_sample's packed
// input): the transform starts at the layer's own first tap; also dilated along x (residue tiles) and with a row
// of tiles per residue (5) that is not a whole number of 4.
TEST(ConvWinograd, ReadsALayoutThatCoversMore) {
  auto& ctx = test::context();
  ConvParams dilated = conv(3, 8, 8, 3, 1, 4);
  dilated.dilation = {1, 1, 2}, dilated.pad = {1, 1, 2};
  for (const auto& [p, in] : std::vector<std::pair<ConvParams, vk::Shape>>{{conv(3, 8, 8, 3, 1, 4), {1, 8, 5, 6, 15}},
                                                                           {dilated, {2, 8, 4, 5, 37}}}) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(test::seed_note(seed));
    std::mt19937 rng(seed);
    ConvParams wide = p;
    wide.kernel = {7, 7, 7}, wide.pad = {3, 3, 3}, wide.dilation = {1, 1, 1};
    const ConvWeights w = random_weights(rng, p, false);
    const auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(in)));
    ops::Conv c(ctx, p, w, "wino");
    const auto L = ops::PackedLayout::cover(ops::conv_packed_layout(p, in), ops::conv_packed_layout(wide, in));
    ASSERT_GT(L.pad[2], 1u);
    auto packed = test::upload(ctx, L.shape(in[0]), ops::pack_reference(x, in, 3, L), "packed");
    auto out = test::poisoned(ctx, c.output_shape(in));
    {
      vk::Recorder rec(ctx);
      c.record_packed(rec, packed, L, in, out);
      rec.submit_and_wait();
    }
    EXPECT_LE(test::rel_err(out.download(ctx), ops::conv_reference(p, w, x, in)), 1e-5);
  }
}

// Batches split under a small binding limit (several chunks reuse the transform buffers); samples too large
// for it fall back to the direct conv, and both stay exact.
TEST(ConvWinograd, SplitBatchesAndFallBackToDirect) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  auto& small = test::small_bind_context();  // 64 KiB bindings
  const Result split = run(small, conv(3, 4, 4, 3, 1, 4), {6, 4, 3, 4, 16}, seed);  // ~12 KiB of V per sample
  EXPECT_GT(split.dispatches, 3u);
  EXPECT_LE(split.err, 2e-6);
  const Result big = run(small, conv(3, 8, 8, 3, 1, 4), {1, 8, 8, 12, 40}, seed);  // one sample over the limit
  EXPECT_LE(big.err, 1e-5);
  const Result xy = run(small, conv_xy(3, 4, 4, 3, 1, 4, 2), {6, 4, 3, 4, 16}, seed);  // V1 and V in chunks
  EXPECT_GT(xy.dispatches, 5u);
  EXPECT_LE(xy.err, 2e-6);
  // Two-axis, one sample's V over a texel binding (24 sets x 5 planes x 4 tiles per tile row, 20 tile rows): in
  // chunks of 7 tile rows along y, the last one reaching past the 39 output rows.
  const Result ych = run(small, conv_xy(3, 4, 4, 3, 1, 4, 2), {1, 4, 3, 39, 16}, seed);
  EXPECT_GE(ych.dispatches, 13u) << "the re-layout, then per chunk two transforms, the GEMM, the output transform";
  EXPECT_LE(ych.err, 2e-6);
}

// One sample's products over a storage binding (64 KiB here: 3072 floats per set, 6 sets) while its output fits
// and texel buffers reach further (as on lavapipe): chunks of one sample, the GEMMs in groups of sets (5 + 1), as
// the paper preset's 3D trunk needs.
TEST(ConvWinograd, ProductsOfOneSampleInGroupsOfSets) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  const Result r = run(test::small_storage_context(), conv(3, 4, 32, 3, 1, 4), {2, 4, 2, 4, 48}, seed);
  EXPECT_GE(r.dispatches, 7u) << "per sample: two GEMM groups and the output transform, plus the re-layout";
  EXPECT_LE(r.err, 2e-6);
  // Two-axis F(2, 3) x F(4, 3): 12 sets of 1536 floats, the GEMMs in groups of 10 + 2.
  const Result xy = run(test::small_storage_context(), conv_xy(3, 4, 32, 3, 1, 4, 2), {2, 4, 2, 4, 48}, seed);
  EXPECT_GE(xy.dispatches, 11u) << "per sample: two transforms, two GEMM groups, the output transform";
  EXPECT_LE(xy.err, 2e-6);
}

TEST(ConvWinograd, RejectsLayersItCannotRun) {
  auto& ctx = test::context();
  ConvParams p = conv(3, 4, 4, 3, 1, 4);
  p.stride = {1, 1, 2};
  ConvWeights w;
  w.weight.assign(4 * 4 * 27, 0.1f);
  EXPECT_THROW(ops::Conv(ctx, p, w, "strided"), Error);
  p.stride = {1, 1, 1};
  p.winograd_tile = 9;  // F(9, 3): alpha 11
  EXPECT_THROW(ops::Conv(ctx, p, w, "big tile"), Error);
  p.winograd_tile = 4;
  p.winograd_tile_y = 7;  // F(7, 3) along y: alpha 9, over the 8 of winograd_matrix_y.glsl
  EXPECT_THROW(ops::Conv(ctx, p, w, "big tile along y"), Error);
  p.winograd_tile_y = 2;
  p.stride = {1, 2, 1};
  EXPECT_THROW(ops::Conv(ctx, p, w, "strided along y"), Error);
  p.stride = {1, 1, 1};
  p.dilation = {1, 2, 1};
  EXPECT_THROW(ops::Conv(ctx, p, w, "dilated along y"), Error);
  p.dilation = {1, 1, 1};
  EXPECT_EQ(ops::Conv(ctx, p, w, "along y").winograd_tile_y(), 2);
  p.winograd_tile_y = 0;
  p.algo = ConvAlgo::kAuto;
  p.winograd_tile = 0;
  p.stride = {1, 1, 2};
  EXPECT_EQ(ops::Conv(ctx, p, w, "auto strided").winograd_tile(), 0);
  p.stride = {1, 1, 1};
  EXPECT_EQ(ops::Conv(ctx, p, w, "auto").winograd_tile(), ops::winograd_default_tile(3));
}

// kAuto (the default winograd_tile_y = -1) transforms along y as well only for the paper's conv1 class: 7-tap
// 3D convs of >= 64 -> >= 32 channels.
TEST(ConvWinograd, AutoTransformsWide7TapConvsAlongY) {
  auto& ctx = test::context();
  ConvParams p;
  p.dims = 3, p.cin = 64, p.cout = 32, p.kernel = {7, 7, 7}, p.pad = {3, 3, 3};
  p.algo = ConvAlgo::kAuto;
  ConvWeights w;
  w.weight.assign(static_cast<size_t>(64) * 32 * 343, 0.01f);
  EXPECT_EQ(ops::Conv(ctx, p, w, "paper conv1").winograd_tile_y(), 2);
  p.cin = 32, p.cout = 16;
  w.weight.resize(static_cast<size_t>(32) * 16 * 343);
  EXPECT_EQ(ops::Conv(ctx, p, w, "tiny conv1").winograd_tile_y(), 0);
  p.cin = 64, p.cout = 32, p.kernel = {5, 5, 5}, p.pad = {2, 2, 2};
  w.weight.resize(static_cast<size_t>(64) * 32 * 125);
  EXPECT_EQ(ops::Conv(ctx, p, w, "5^3").winograd_tile_y(), 0);
}

TEST(ConvWinograd, AlgorithmFromTheEnvironment) {
  const char* old = std::getenv("SNVC_CONV");
  const std::string keep = old ? old : "";
  setenv("SNVC_CONV", "direct", 1);
  EXPECT_EQ(ops::conv_algo_from_env(), ConvAlgo::kDirect);
  setenv("SNVC_CONV", "auto", 1);
  EXPECT_EQ(ops::conv_algo_from_env(), ConvAlgo::kAuto);
  setenv("SNVC_CONV", "fast", 1);
  try {
    ops::conv_algo_from_env();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("SNVC_CONV"), std::string::npos) << e.what();
  }
  if (old) setenv("SNVC_CONV", keep.c_str(), 1); else unsetenv("SNVC_CONV");
}

// kAuto runs Winograd on rows of at least 4 tiles and the direct conv below (where the transforms cost more than
// the GEMM saves), and 2D convs of few input channels direct; both exact.
TEST(ConvWinograd, AutoKeepsShortRowsDirect) {
  ConvParams p = conv(3, 8, 8, 3, 1, 0);
  p.algo = ConvAlgo::kAuto;
  for (const auto& [w, dispatches] : std::vector<std::pair<int64_t, size_t>>{{15, 2u}, {16, 3u}}) {
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE("width " + std::to_string(w) + ", " + test::seed_note(seed));
    const Result r = run(test::context(), p, {1, 8, 3, 4, w}, seed);
    EXPECT_EQ(r.dispatches, dispatches);
    EXPECT_LE(r.err, 2e-6);
  }
  // 2D: under 32 input channels always direct; 32 to 63 channels need rows of 8 tiles.
  struct Case2d {
    int cin;
    int64_t w;
    size_t dispatches;
  };
  for (const Case2d& c : {Case2d{16, 64, 2u}, Case2d{32, 31, 2u}, Case2d{32, 32, 3u}, Case2d{64, 16, 3u}}) {
    ConvParams q = conv(2, c.cin, 8, 3, 1, 0);
    q.algo = ConvAlgo::kAuto;
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE("2d, " + std::to_string(c.cin) + " channels, width " + std::to_string(c.w) + ", " +
                 test::seed_note(seed));
    const Result r = run(test::context(), q, {1, c.cin, 3, c.w}, seed);
    EXPECT_EQ(r.dispatches, c.dispatches);
    EXPECT_LE(r.err, 2e-6);
  }
}

// The transforming re-layout reads two inputs concatenated along channels (V-A's conv4 reads cat(trunk, gated
// image features)), the boundary inside a block of 4, and a plain re-layout given to record_packed still works.
TEST(ConvWinograd, ConcatenatedInputsAndThePlainPath) {
  auto& ctx = test::context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  const ConvParams p = conv(3, 13, 8, 3, 1, 4);
  const vk::Shape sa{2, 6, 4, 5, 18}, sb{2, 7, 4, 5, 18}, full{2, 13, 4, 5, 18};
  const ConvWeights w = random_weights(rng, p, true);
  const auto xa = test::random_vector(rng, static_cast<size_t>(vk::numel(sa)));
  const auto xb = test::random_vector(rng, static_cast<size_t>(vk::numel(sb)));
  std::vector<float> x;  // the concatenation, per sample
  const size_t va = xa.size() / 2, vb = xb.size() / 2;
  for (size_t n = 0; n < 2; ++n) {
    x.insert(x.end(), xa.begin() + n * va, xa.begin() + (n + 1) * va);
    x.insert(x.end(), xb.begin() + n * vb, xb.begin() + (n + 1) * vb);
  }
  ops::Conv c(ctx, p, w, "wino concat");
  ASSERT_GT(c.packed_layout(full).xi, 1u);
  auto ta = test::upload(ctx, sa, xa), tb = test::upload(ctx, sb, xb, "b");
  auto out = test::poisoned(ctx, c.output_shape(full));
  {
    vk::Recorder rec(ctx);
    c.record(rec, ta, out, nullptr, &tb);
    rec.submit_and_wait();
  }
  const auto want = ops::conv_reference(p, w, x, full);
  EXPECT_LE(test::rel_err(out.download(ctx), want), 2e-6);
  const auto L = ops::conv_packed_layout(p, full);  // the plain re-layout: transformed by its own dispatch
  auto packed = test::upload(ctx, L.shape(2), ops::pack_reference(x, full, 3, L), "packed");
  auto out2 = test::poisoned(ctx, c.output_shape(full));
  size_t dispatches = 0;
  {
    vk::Recorder rec(ctx);
    c.record_packed(rec, packed, L, full, out2);
    dispatches = rec.dispatches();
    rec.submit_and_wait();
  }
  EXPECT_EQ(dispatches, 3u) << "input transform, GEMM, output transform";
  EXPECT_LE(test::rel_err(out2.download(ctx), want), 2e-6);
  test::expect_no_validation_messages(ctx);
}
