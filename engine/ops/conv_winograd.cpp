// Winograd F(m, r) along x for forward convs (ConvAlgo::kWinograd): per batch chunk,
//   1. the transformed rows V[n][xi] = BT applied to every zero-padded input row, one RGBA32F texel (4 channels)
//      per tile of m outputs: written by pack() itself from the NCDHW input (conv_winograd_pack.comp, the conv's
//      own layout, PackedLayout::xi > 1), or, for an input re-laid by someone else (conv1 reads grid sampling's
//      layout), by conv_winograd_input.comp from that layout into a scratch buffer;
//   2. conv_igemm, once per (sample, xi): Mt[n][xi] = the conv over the (z, y) taps of V[n][xi] with weights
//      U[xi] = G applied along x to the layer's weights (K = taps_z * taps_y * Cin instead of the direct conv's
//      taps_z * taps_y * r * Cin, for alpha / m of the positions); where one sample's products exceed a storage
//      binding, in groups of xi;
//   3. conv_winograd_output: out = AT applied to Mt's alpha products of each tile, with the layer's epilogue.
// So each output costs alpha / m GEMM columns instead of r: F(4, 3) 1.5 vs 3, F(4, 5) 2 vs 5, F(4, 7) 2.5 vs 7.
// Two-axis (winograd_tile_y > 0): step 1 transforms every packed row along x (conv_winograd_input.comp, never
// pack()) into a scratch buffer V1, then along y (conv_winograd_input_y.comp), the GEMMs run once per (sample, yi,
// xi) over the z taps only, and step 3 folds both axes: each output costs (alpha_y / m_y) * (alpha / m) columns
// instead of r_y * (alpha / m), conv1's 7^3 with F(2, 7) x F(4, 7) 10 vs 17.5.
// Scratch (Recorder::scratch, shared by the recording's Winograd convs): the products, and V where step 1 runs
// as its own dispatch.
#include <algorithm>
#include <bit>
#include <cstdlib>
#include <string>

#include "conv_internal.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"
#include "split.hpp"

namespace snvc::ops {

using detail::ConvPush;
using detail::round_up;
using detail::tile_rows;

namespace {

struct InputPush {
  uint32_t rows, Wp, Tx, Tq, dil, x0, n_in, n_v, Hp, Hw, ys;
};
struct InputYPush {
  uint32_t per_set, Tx, Ty, Hp, y0, n_v1;
};
struct OutputPush {
  uint32_t rows, Tx, Tq, dil, Wo, Co, Co4p, Ho, Ty, yo;
};
struct PackPush {
  uint32_t C, Ca, Di, Hi, Wi, Dp, Hp, pad_d, pad_h, pad_w, Tx, Tq, dil, x0, Tg, rows, n_v;
};

// Tiles of m outputs per row: dil residues along x (a conv dilated by dil is dil interleaved undilated ones),
// each ceil(ceil(Wo / dil) / m) tiles.
int64_t tiles_per_residue(int64_t wo, int64_t dil, int64_t m) { return ((wo + dil - 1) / dil + m - 1) / m; }

// Specialisation constants of a Winograd transform dispatch: `head` (its own ids 0..), then the matrix `t` as
// float bits at the next 100 ids (shaders/winograd_matrix.glsl; unused entries 0).
std::vector<uint32_t> with_matrix(std::vector<uint32_t> head, const std::vector<double>& t) {
  constexpr size_t kEntries = 100;
  if (t.size() > kEntries) throw Error("Winograd transform matrix of " + std::to_string(t.size()) + " entries, over 100");
  head.resize(head.size() + kEntries, 0u);
  for (size_t i = 0; i < t.size(); ++i) head[head.size() - kEntries + i] = std::bit_cast<uint32_t>(static_cast<float>(t[i]));
  return head;
}

// Two-axis Winograd's chunks along y of one sample: `rows` tile rows each (the last one may reach past Ty; its
// outputs past Ho are not written), `window` packed rows per plane transformed along x for each.
struct YChunks {
  int64_t rows = 0, count = 0, window = 0;
};
// Sizes are per sample: `planes` = c4 * Dp, `hp` packed rows per plane, `ty` tile rows, `co_d` = Cout * Do. One
// chunk where V, V1 and the products fit kFloats and V a texel binding, else as few as do (at least 1 tile row).
YChunks y_chunks(int64_t sets, int64_t alpha, int64_t alpha_y, int64_t m_y, int64_t planes, int64_t hp, int64_t ty,
                 int64_t tx, int64_t co_d, int64_t lim4) {
  // 512 MiB of scratch per chunk: the paper's conv1 in 8 chunks of 8 tile rows (each reads a 22-row window for its
  // 16 output rows; 256 MiB in halving steps gave 32 chunks of 2, 10 rows for 4, and a slower conv1).
  constexpr int64_t kFloats = 128 << 20;
  const auto window = [&](int64_t rows) { return std::min(hp, (rows - 1) * m_y + alpha_y); };
  const auto floats = [&](int64_t rows) {
    return sets * planes * rows * tx * 4 + alpha * planes * window(rows) * tx * 4 + sets * co_d * rows * tx;
  };
  YChunks c;
  c.rows = ty;
  while (c.rows > 1 && (floats(c.rows) > kFloats || sets * planes * c.rows * tx > lim4)) --c.rows;
  c.count = (ty + c.rows - 1) / c.rows;
  c.rows = (ty + c.count - 1) / c.count;
  c.window = window(c.rows);
  return c;
}

// The y half of a transform dispatch's specialisation constants (shaders/winograd_matrix_y.glsl): alpha_y, m_y and
// the matrix (BT_y if `bt`, else AT_y of `ty`; the 1 x 1 identity where ty.m = 0, along x only) at the next 64 ids.
void append_y(std::vector<uint32_t>& spec, const Winograd1D& ty, bool bt) {
  constexpr size_t kEntries = 64;
  spec.push_back(ty.m ? static_cast<uint32_t>(ty.alpha) : 1u);
  spec.push_back(ty.m ? static_cast<uint32_t>(ty.m) : 1u);
  const size_t at = spec.size();
  spec.resize(at + kEntries, 0u);
  if (!ty.m) {
    spec[at] = std::bit_cast<uint32_t>(1.0f);
    return;
  }
  const auto& t = bt ? ty.bt : ty.at;
  if (t.size() > kEntries) throw Error("Winograd transform matrix along y of " + std::to_string(t.size()) + " entries, over 64");
  for (size_t i = 0; i < t.size(); ++i) spec[at + i] = std::bit_cast<uint32_t>(static_cast<float>(t[i]));
}

}  // namespace

bool winograd_supported(const ConvParams& p) {
  return !p.transposed && p.stride[2] == 1 && p.kernel[2] >= 2 && p.kernel[2] <= 8;
}

// m = 6 for 5 taps (alpha 10, as F(4, 7)): `snvc bench ops --conv winograd --winograd-tile 4|6 --filter '5^3'`,
// 10-20 % faster than m = 4 (docs/performance.md); m = 4 for 3 taps (m = 6 and 8 measured slower) and 7 (the
// largest tile within fp32 bounds).
int winograd_default_tile(int r) { return r == 5 ? 6 : r <= 7 ? 4 : 2; }

ConvAlgo conv_algo_from_env() {
  const char* v = std::getenv("SNVC_CONV");
  if (!v || !*v || std::string(v) == "auto") return ConvAlgo::kAuto;
  if (std::string(v) == "direct") return ConvAlgo::kDirect;
  throw Error("SNVC_CONV='" + std::string(v) + "': expected auto or direct");
}

// Along y as well for 7-tap 3D convs of at least 64 input and 32 output channels (the paper's conv1): see
// docs/performance.md, "two-axis Winograd"; the tiny conv1's 32 -> 16 is no faster (its transform along y costs
// what its GEMM saves).
int winograd_default_tile_y(const ConvParams& p) {
  return p.dims == 3 && p.kernel[1] == 7 && p.stride[1] == 1 && p.dilation[1] == 1 && p.cin >= 64 && p.cout >= 32 ? 2 : 0;
}

void Conv::init_winograd(const ConvWeights& w) {
  if (!winograd_supported(p_))
    throw Error(name_ + ": Winograd along x needs a forward conv with stride 1 and 2 to 8 taps along x");
  const int r = p_.kernel[2];
  auto wg = std::make_shared<Winograd>();
  wg->t = winograd_1d(p_.winograd_tile ? p_.winograd_tile : winograd_default_tile(r), r);
  const int my = p_.winograd_tile_y < 0 ? winograd_default_tile_y(p_) : p_.winograd_tile_y;
  const auto& K = p_.kernel;
  if (my > 0) {
    if (p_.stride[1] != 1 || p_.dilation[1] != 1 || K[1] < 2 || K[1] > 8)
      throw Error(name_ + ": Winograd along y needs stride 1, dilation 1 and 2 to 8 taps along y");
    wg->ty = winograd_1d(my, K[1]);
    if (wg->ty.alpha > 8)
      throw Error(name_ + ": Winograd along y: F(" + std::to_string(my) + ", " + std::to_string(K[1]) +
                  ") has " + std::to_string(wg->ty.alpha) + " points, at most 8");
  }
  const int A = wg->t.alpha, Ay = static_cast<int>(wg->alpha_y());
  const int ry = my > 0 ? K[1] : 1;  // y taps folded into each set's weights
  for (int tz = 0; tz < K[0]; ++tz)
    for (int ty = 0; ty < K[1] / ry; ++ty)
      wg->taps.push_back({tz * p_.dilation[0] - p_.pad[0], ty * p_.dilation[1] - p_.pad[1], 0});
  const uint32_t lanes = k_lanes();
  const uint32_t c4 = (static_cast<uint32_t>(p_.cin) + 3) / 4;
  wg->k4p = round_up(static_cast<uint32_t>(wg->taps.size()) * c4, lanes);
  const size_t set = static_cast<size_t>(wg->k4p) * 4 * co4p_ * 4;  // floats per set
  std::vector<float> packed(set * wg->sets(), 0.0f);
  const int taps = K[0] * K[1] * K[2];
  // U[yi][xi][tap] = sum_ky Gy[yi][ky] sum_kx G[xi][kx] w[tap's (z, y) + ky][kx] (Gy = [1], ky = 0 along x only).
  for (int yi = 0; yi < Ay; ++yi)
    for (int xi = 0; xi < A; ++xi)
      for (size_t ti = 0; ti < wg->taps.size(); ++ti)
        for (int co = 0; co < p_.cout; ++co)
          for (int ci = 0; ci < p_.cin; ++ci) {
            double u = 0;
            for (int ky = 0; ky < ry; ++ky) {
              const double gy = my > 0 ? wg->ty.g[static_cast<size_t>(yi) * ry + ky] : 1.0;
              for (int kx = 0; kx < r; ++kx)
                u += gy * wg->t.g[static_cast<size_t>(xi) * r + kx] *
                     w.weight[(static_cast<size_t>(co) * p_.cin + ci) * taps + (ti * ry + ky) * r + kx];
            }
            const size_t k = (ti * c4 + ci / 4) * 4 + ci % 4;
            packed[(static_cast<size_t>(yi) * A + xi) * set + (k * co4p_ + co / 4) * 4 + co % 4] = static_cast<float>(u);
          }
  wg->weights = vk::Tensor::create(ctx_, {static_cast<int64_t>(packed.size())}, name_ + ".winograd_weight", vk::PoolKind::kWeights);
  wg->weights.upload(ctx_, packed);
  std::vector<float> unit(static_cast<size_t>(co4p_) * 8, 0.0f);
  std::fill(unit.begin(), unit.begin() + static_cast<std::ptrdiff_t>(co4p_) * 4, 1.0f);
  wg->unit = vk::Tensor::create(ctx_, {static_cast<int64_t>(unit.size())}, name_ + ".winograd_unit", vk::PoolKind::kWeights);
  wg->unit.upload(ctx_, unit);
  wino_ = std::move(wg);
}

int64_t Conv::winograd_samples(const PackedLayout& L, const vk::Shape& in_shape, int64_t out_n) const {
  if (L.slab_major) return 0;
  const auto eo = p_.output_extent(spatial_extent(in_shape, p_.dims));
  const int64_t m = wino_->t.m;
  const int64_t dil = p_.dilation[2];
  // kAuto: rows of fewer than 4 tiles (HRNet's smallest branches) run direct; the transforms' dispatches
  // cost more there than the GEMM saves (`snvc bench model --per-layer`: 4x6 maps 5.5 -> 18-21 ms at batch 16).
  const int64_t row = (eo[2] + dil - 1) / dil;
  if (auto_ && row < 4 * m) return 0;
  // kAuto, 2D: few input channels, or 32 channels on rows of fewer than 8 tiles, also run direct (the HRNet
  // branches of the tiny model: `snvc bench ops --filter '(tiny)'`, 3x3 16->16 on 32x32 and 32->32 on 16x16,
  // direct 1.1-2.7x faster; 64->64 on 32x32 and 128->128 on 16x24 1.1-1.3x faster with Winograd).
  if (auto_ && p_.dims == 2 && (p_.cin < 32 || (p_.cin < 64 && row < 8 * m))) return 0;
  const int64_t Tx = dil * tiles_per_residue(eo[2], dil, m);
  const int64_t T = static_cast<int64_t>(L.texels_per_n());
  const int64_t S = wino_->sets(), my = wino_->m_y();
  const int64_t lim4 = static_cast<int64_t>(ctx_.max_texels(16)), lim1 = static_cast<int64_t>(ctx_.max_texels(4));
  // Rows per plane of the transformed input and of the products: tile rows along both axes (per chunk along y),
  // else every row.
  const int64_t planes = static_cast<int64_t>(L.c4) * L.ext[0];
  const bool two_axis = wino_->ty.m > 0;
  const YChunks yc = two_axis ? y_chunks(S, wino_->t.alpha, wino_->alpha_y(), my, planes, L.ext[1], (eo[1] + my - 1) / my,
                                         Tx, p_.cout * eo[0], lim4)
                              : YChunks{};
  const int64_t v_rows = two_axis ? yc.rows : L.ext[1], mt_rows = two_axis ? yc.rows : eo[1];
  const int64_t n_v = S * planes * v_rows * Tx;
  // Two-axis: the window's packed rows transformed along x first (V1, conv_winograd_input.comp).
  const int64_t n_v1 = two_axis ? static_cast<int64_t>(wino_->t.alpha) * planes * yc.window * Tx : 1;
  const int64_t mt_n = S * p_.cout * eo[0] * mt_rows * Tx;
  const int64_t range = static_cast<int64_t>(ctx_.max_bind_range()) / 4;
  const int64_t mt_xi = mt_n / S;
  // The products of one sample are read as one R32F binding by the output transform, and written by the GEMMs
  // through storage bindings of at most `range`: all alpha sets at once, or (one sample per chunk) in groups of
  // sets (the paper preset's 3D trunk: 252 MB of products per sample).
  if (T > lim4 || n_v > lim4 || n_v1 > lim4 || out_n > std::min(lim1, range) || mt_n > lim1 || mt_xi > range) return 0;
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical(), &props);
  const uint64_t ssbo_align = std::max<uint64_t>(16, props.limits.minStorageBufferOffsetAlignment);
  const bool xi_groups = mt_n > range;
  if (xi_groups && (static_cast<uint64_t>(mt_xi) * 4) % ssbo_align != 0) return 0;
  const int64_t fit = xi_groups || yc.count > 1 ? 1 : std::min({lim4 / T, lim4 / n_v, lim4 / n_v1, lim1 / mt_n, range / mt_n,
                                                std::min(lim1, range) / out_n, detail::kMaxGroups / S});
  try {
    return aligned_samples(fit, in_shape[0], {T * 4, n_v * 4, mt_n, out_n}, name_, ssbo_align);
  } catch (const Error&) {
    return 0;  // no aligned chunk: the direct path splits differently
  }
}

PackedLayout Conv::winograd_layout(const PackedLayout& L, const vk::Shape& in_shape) const {
  const auto eo = p_.output_extent(spatial_extent(in_shape, p_.dims));
  PackedLayout T = L;
  T.xi = static_cast<uint32_t>(wino_->t.alpha);
  T.ext[2] = static_cast<uint32_t>(p_.dilation[2] * tiles_per_residue(eo[2], p_.dilation[2], wino_->t.m));
  T.slab_major = false;
  return T;
}

void Conv::pack_winograd(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                         const PackedLayout& T, const vk::Shape& full) const {
  const int64_t N = in.dim(0), ca = in.dim(1);
  const auto ei = spatial_extent(full, p_.dims);
  const uint32_t m = static_cast<uint32_t>(wino_->t.m), A = static_cast<uint32_t>(wino_->t.alpha);
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const uint32_t Tx = T.ext[2], dil = u(p_.dilation[2]), Tq = Tx / dil;
  const uint32_t rows = T.c4 * T.ext[0] * T.ext[1];
  const int64_t n_v = static_cast<int64_t>(T.texels_per_n());
  const int64_t in_n = in.numel() / N, in2_n = in2 ? in2->numel() / N : 0;
  const int64_t lim1 = static_cast<int64_t>(ctx_.max_texels(4)), lim4 = static_cast<int64_t>(ctx_.max_texels(16));
  const int64_t fit = std::min({lim1 / std::max(in_n, in2_n), lim4 / n_v, detail::kMaxGroups});
  const int64_t per = aligned_samples(std::max<int64_t>(fit, 1), N, {in_n, in2 ? in2_n : 4, n_v * 4}, name_);
  const auto& pipe = ctx_.pipelines().get({"conv_winograd_pack",
                                           {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                            vk::BindKind::kStorageTexel},
                                           sizeof(PackPush), with_matrix({A, m}, wino_->t.bt), 0});
  constexpr uint32_t kTilesPerInvocation = 4;  // G of conv_winograd_pack.comp
  const uint32_t Tg = (Tq + kTilesPerInvocation - 1) / kTilesPerInvocation;
  PackPush pp{u(p_.cin), u(ca), u(ei[0]), u(ei[1]), u(ei[2]), T.ext[0], T.ext[1], T.pad[0], T.pad[1], T.pad[2],
              Tx, Tq, dil, T.pad[2] - u(p_.pad[2]), Tg, rows, u(n_v)};
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    const vk::Region a = in.region(n0 * in_n, cnt * in_n);
    const vk::Region b = in2 ? in2->region(n0 * in2_n, cnt * in2_n) : a;
    rec.dispatch(pipe,
                 {read_texels(a), read_texels(b), write_texels(packed.region(n0 * n_v * 4, cnt * n_v * 4), VK_FORMAT_R32G32B32A32_SFLOAT)},
                 &pp, sizeof pp, groups(static_cast<uint64_t>(rows) * dil * Tg, 64), u(cnt), 1, name_ + ".winograd_pack");
  }
}

void Conv::record_winograd(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& L, const vk::Shape& in_shape,
                           const vk::Tensor& out, const vk::Tensor* residual, int64_t per, bool transformed) const {
  const Winograd& wg = *wino_;
  const int64_t N = in_shape[0];
  const auto eo = p_.output_extent(spatial_extent(in_shape, p_.dims));
  const uint32_t m = static_cast<uint32_t>(wg.t.m), A = static_cast<uint32_t>(wg.t.alpha);
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const uint32_t dil = u(p_.dilation[2]), Tq = u(tiles_per_residue(eo[2], dil, m)), Tx = dil * Tq;
  const uint32_t S = wg.sets(), my = wg.m_y();
  const bool two_axis = wg.ty.m > 0;
  const uint32_t planes = L.c4 * L.ext[0];
  // Rows per plane of the transformed input and of the products: tile rows along both axes (per chunk along y),
  // else every row.
  const YChunks yc = two_axis ? y_chunks(S, A, wg.alpha_y(), my, planes, L.ext[1], (eo[1] + my - 1) / my, Tx,
                                         p_.cout * eo[0], static_cast<int64_t>(ctx_.max_texels(16)))
                              : YChunks{0, 1, 0};
  const uint32_t v_rows = two_axis ? u(yc.rows) : L.ext[1], mt_rows = two_axis ? u(yc.rows) : u(eo[1]);
  const uint32_t rows = planes * v_rows;  // transformed rows per set
  const uint64_t T = L.texels_per_n();
  const uint64_t xi_texels = static_cast<uint64_t>(rows) * Tx, n_v = S * xi_texels;
  const uint32_t x_rows = planes * u(two_axis ? yc.window : L.ext[1]);  // rows transformed along x
  const uint64_t n_v1 = two_axis ? static_cast<uint64_t>(A) * x_rows * Tx : 0;  // V1 texels per sample
  const uint32_t orows = u(eo[0]) * mt_rows;
  const uint64_t mt_xi = static_cast<uint64_t>(p_.cout) * orows * Tx;  // floats per (sample, set)
  const int64_t out_n = out.numel() / N;
  // The transformed input and the products go to two scratch buffers every Winograd conv of the recording shares,
  // in chunks of samples that keep them to ~64 MiB together (at least one sample).
  constexpr int64_t kScratchFloats = 16 << 20;
  const int64_t per_sample = static_cast<int64_t>((n_v + n_v1) * 4 + mt_xi * S);
  int64_t chunk = std::min<int64_t>({per, N, std::max<int64_t>(1, kScratchFloats / per_sample)});
  if (chunk < std::min(per, N)) {
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(ctx_.physical(), &props);
    const uint64_t ssbo_align = std::max<uint64_t>(16, props.limits.minStorageBufferOffsetAlignment);
    chunk = aligned_samples(chunk, N, {static_cast<int64_t>(T * 4), static_cast<int64_t>(n_v * 4), out_n}, name_,
                            ssbo_align);
  }
  per = chunk;
  const vk::Tensor v = transformed ? packed : rec.scratch("conv_winograd.v", static_cast<int64_t>(n_v * 4) * per);
  const vk::Tensor mt = rec.scratch("conv_winograd.m", static_cast<int64_t>(mt_xi * S) * per);
  // K-block offsets in a set's layout [c4][D][v_rows][Tx]: (z, y) taps, or z taps only along both axes (x and y
  // are in the transform).
  const uint32_t sv1 = v_rows * Tx, sv0 = L.ext[0] * sv1;
  const uint32_t c4 = L.c4;
  std::vector<uint32_t> koff(wg.k4p, 0);
  for (uint32_t kb = 0; kb < wg.taps.size() * c4; ++kb) {
    const auto& o = wg.taps[kb / c4];
    koff[kb] = (kb % c4) * sv0 + u(o[0] + L.pad[0]) * sv1 + (two_axis ? 0u : u(o[1] + L.pad[1]) * Tx);
  }
  vk::Tensor koffs = vk::Tensor::create(ctx_, {static_cast<int64_t>(wg.k4p)}, name_ + ".winograd_koff");
  koffs.upload_words(ctx_, koff);
  rec.keep(koffs.allocation());

  const auto& in_pipe = ctx_.pipelines().get({"conv_winograd_input",
                                              {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
                                              sizeof(InputPush), with_matrix({A, m}, wg.t.bt), 0});
  const vk::Pipeline* in_y_pipe = nullptr;
  vk::Tensor v1;
  if (two_axis) {
    std::vector<uint32_t> spec{A};
    append_y(spec, wg.ty, true);
    in_y_pipe = &ctx_.pipelines().get({"conv_winograd_input_y", {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
                                       sizeof(InputYPush), spec, 0});
    v1 = rec.scratch("conv_winograd.v1", static_cast<int64_t>(n_v1 * 4) * per);
  }
  // The output transform folds 4 tiles per invocation, reading their products as RGBA32F texels, where a
  // channel's products are whole texels (every network layer); else one tile, R32F.
  const uint32_t quads = (static_cast<uint64_t>(orows) * Tx) % 4 == 0 ? 4u : 1u;
  std::vector<uint32_t> out_spec =
      with_matrix({static_cast<uint32_t>(p_.residual), static_cast<uint32_t>(p_.act), A, m}, wg.t.at);
  out_spec.push_back(quads);
  append_y(out_spec, wg.ty, false);
  const auto& out_pipe = ctx_.pipelines().get(
      {"conv_winograd_output",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorage},
       sizeof(OutputPush), out_spec, 0});
  const uint32_t Jz = u(eo[0]), Jy = mt_rows;
  const uint32_t npos = Jz * Jy * Tx;
  const uint32_t tm = rows_per_tile(npos);
  const auto& gemm = conv_pipeline(tm, false);
  const uint32_t ly = 128 / sg_;
  const uint32_t tiles_per_sg = tiles_per_subgroup(), lanes = channel_lanes();
  const uint32_t tiles = (npos + tm - 1) / tm;
  const uint32_t per_dispatch = 65535 * ly * tiles_per_sg;
  const uint32_t x0 = L.pad[2] - static_cast<uint32_t>(p_.pad[2]);  // packed x of output 0's first tap
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    const vk::Region vr = v.region(transformed ? n0 * static_cast<int64_t>(n_v) * 4 : 0, cnt * static_cast<int64_t>(n_v) * 4);
    const vk::Region mr = mt.region(0, cnt * static_cast<int64_t>(mt_xi) * S);
    const vk::Region o = out.region(n0 * out_n, cnt * out_n);
    const vk::Region rr = residual ? residual->region(n0 * out_n, cnt * out_n) : o;
    for (int64_t c = 0; c < yc.count; ++c) {  // chunks along y: two-axis only, else one
      // Two-axis: the chunk's tile rows ty0 .. ty0 + v_rows - 1 read the packed rows ys .. ys + hw - 1 of each plane.
      const uint32_t ty0 = u(c * yc.rows);
      const uint32_t ys = two_axis ? L.pad[1] - u(p_.pad[1]) + ty0 * my : 0u;
      const uint32_t hw = two_axis ? std::min(u(yc.window), L.ext[1] - ys) : L.ext[1];
      const uint64_t n_v1c = static_cast<uint64_t>(A) * planes * hw * Tx;
      if (!transformed) {
        const vk::Region xp = packed.region(n0 * static_cast<int64_t>(T) * 4, cnt * static_cast<int64_t>(T) * 4);
        const vk::Region xr = two_axis ? v1.region(0, cnt * static_cast<int64_t>(n_v1c) * 4) : vr;
        InputPush ip{planes * hw, L.ext[2], Tx, Tq, dil, x0, u(static_cast<int64_t>(T)),
                     u(static_cast<int64_t>(two_axis ? n_v1c : n_v)), L.ext[1], hw, ys};
        rec.dispatch(in_pipe,
                     {read_texels(xp, VK_FORMAT_R32G32B32A32_SFLOAT), write_texels(xr, VK_FORMAT_R32G32B32A32_SFLOAT)},
                     &ip, sizeof ip, groups(static_cast<uint64_t>(planes) * hw * Tx, 64), u(cnt), 1, name_ + ".winograd_input");
        if (two_axis) {
          InputYPush yp{u(static_cast<int64_t>(xi_texels)), Tx, v_rows, hw, 0u, u(static_cast<int64_t>(n_v1c))};
          rec.dispatch(*in_y_pipe,
                       {read_texels(xr, VK_FORMAT_R32G32B32A32_SFLOAT), write_texels(vr, VK_FORMAT_R32G32B32A32_SFLOAT)},
                       &yp, sizeof yp, groups(xi_texels, 64), A, u(cnt), name_ + ".winograd_input_y");
        }
      }
      // The GEMMs: dispatch z runs over (sample, set) of the chunk; where one sample's products exceed a storage
      // binding (winograd_samples then gives chunks of one sample), over groups of g sets.
      const uint32_t g = static_cast<uint64_t>(cnt) * mt_xi * S * 4 <= ctx_.max_bind_range()
                             ? S : static_cast<uint32_t>(ctx_.max_bind_range() / (mt_xi * 4));
      const int64_t wset = static_cast<int64_t>(wg.k4p) * 4 * co4p_ * 4;  // floats per set
      for (uint32_t xi0 = 0; xi0 < S; xi0 += g) {
        const uint32_t gn = std::min(g, S - xi0);
        const vk::Region vg = g == S ? vr : vr.sub(xi0 * xi_texels * 16, gn * xi_texels * 16);
        const vk::Region mg = g == S ? mr : mt.region(xi0 * static_cast<int64_t>(mt_xi), gn * static_cast<int64_t>(mt_xi));
        const vk::Region wr = wg.weights.region(xi0 * wset, gn * wset);
        for (uint32_t t0 = 0; t0 < tiles; t0 += per_dispatch) {
          const uint32_t nt = std::min(tiles - t0, per_dispatch);
          ConvPush cp{Tx, Jy, Jz, npos, tiles, t0, u(p_.cout), co4p_, wg.k4p, Tx, sv1, u(static_cast<int64_t>(xi_texels)),
                      1, u(p_.stride[1]), u(p_.stride[0]), Tx, Jy, Jz, 1, 1, 1, 0, 0, 0};
          cp.nxi = gn;
          cp.wxi = wg.k4p * 4 * co4p_;
          rec.dispatch(gemm,
                       {read_texels(vg, VK_FORMAT_R32G32B32A32_SFLOAT), read_texels(wr, VK_FORMAT_R32G32B32A32_SFLOAT),
                        read_texels(koffs, VK_FORMAT_R32_SINT), read_texels(wg.unit, VK_FORMAT_R32G32B32A32_SFLOAT),
                        read_texels(koffs), vk::Binding{vk::BindKind::kStorage, mg, true}},
                       &cp, sizeof cp, co4p_ / lanes, groups(nt, ly * tiles_per_sg), u(cnt) * gn, name_);
        }
      }
      OutputPush op{orows, Tx, Tq, dil, u(eo[2]), u(p_.cout), co4p_, u(eo[1]), mt_rows, ty0 * my};
      rec.dispatch(out_pipe,
                   {read_texels(mr, quads == 4 ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT),
                    read_texels(scale_shift_, VK_FORMAT_R32G32B32A32_SFLOAT),
                    residual ? read_texels(rr) : read_texels(mr), vk::Binding{vk::BindKind::kStorage, o, true}},
                   &op, sizeof op, groups(static_cast<uint64_t>(orows) * Tx / quads, 64), u(p_.cout), u(cnt),
                   name_ + ".winograd_output");
    }
  }
}

}  // namespace snvc::ops
