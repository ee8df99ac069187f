#include "snvc/ops/conv.hpp"

#include <algorithm>
#include <cstdlib>

#include "snvc/error.hpp"
#include "conv_internal.hpp"
#include "split.hpp"

namespace snvc::ops {

using detail::ConvPush;
using detail::round_up;
using detail::tile_rows;

namespace {

struct PackPush {
  uint32_t C, Ca, C4, Di, Hi, Wi, Dp, Hp, Wp, pad_d, pad_h, pad_w, up_d, up_h, up_w;
  uint32_t c4_0, C4d, zp0, yp0, rows, s_c, s_z, s_y, n_out, a_off, b_off, o_off;
};
static_assert(sizeof(PackPush) <= 128 && sizeof(ConvPush) <= 128, "push constants over the 128-byte minimum");
struct ScatterPush {
  uint32_t np_rest, plane, s_skew, o_skew, r_skew;
};

int axis_first(int dims) { return dims == 3 ? 0 : 1; }

}  // namespace

std::array<int64_t, 3> spatial_extent(const vk::Shape& s, int dims) {
  if (dims == 2) return {1, s[2], s[3]};
  return {s[2], s[3], s[4]};
}

void ConvParams::validate() const {
  if (dims != 2 && dims != 3) throw Error("conv: dims must be 2 or 3, got " + std::to_string(dims));
  if (cin <= 0 || cout <= 0) throw Error("conv: channel counts must be positive");
  if (winograd_tile_y < -1) throw Error("conv: winograd_tile_y must be -1 (the default), 0 (none) or a tile size");
  for (int a = axis_first(dims); a < 3; ++a) {
    if (kernel[a] < 1) throw Error("conv: kernel size must be >= 1");
    if (stride[a] < 1 || dilation[a] < 1) throw Error("conv: stride and dilation must be >= 1");
    if (pad[a] < 0 || output_padding[a] < 0) throw Error("conv: padding must be >= 0");
    if (transposed && pad[a] > dilation[a] * (kernel[a] - 1))
      throw Error("conv: transposed padding above dilation*(kernel-1) is not supported");
    if (transposed && output_padding[a] >= std::max(stride[a], dilation[a]))
      throw Error("conv: output_padding must be smaller than stride or dilation");
  }
}

std::array<int64_t, 3> ConvParams::output_extent(const std::array<int64_t, 3>& in) const {
  std::array<int64_t, 3> out{1, 1, 1};
  for (int a = axis_first(dims); a < 3; ++a) {
    const int64_t k = kernel[a], s = stride[a], p = pad[a], d = dilation[a];
    out[a] = transposed ? (in[a] - 1) * s - 2 * p + d * (k - 1) + output_padding[a] + 1
                        : (in[a] + 2 * p - d * (k - 1) - 1) / s + 1;
    if (out[a] <= 0 || (!transposed && in[a] + 2 * p - d * (k - 1) - 1 < 0))
      throw Error("conv: input extent " + std::to_string(in[a]) + " too small for kernel " + std::to_string(k));
  }
  return out;
}

double conv_macs(const ConvParams& p, const vk::Shape& in) {
  const auto ei = spatial_extent(in, p.dims);
  const auto eo = p.output_extent(ei);
  double taps = 1;
  for (int a = axis_first(p.dims); a < 3; ++a) taps *= p.kernel[a];
  const auto& e = p.transposed ? ei : eo;  // a transposed conv scatters every input voxel through every tap
  return static_cast<double>(in[0]) * p.cin * p.cout * taps * static_cast<double>(e[0] * e[1] * e[2]);
}

Conv::Conv(vk::Context& ctx, const ConvParams& p, const ConvWeights& w, const std::string& name)
    : ctx_(ctx), p_(p), name_(name) {
  p.validate();
  if (p.dims == 2) p_.kernel[0] = 1, p_.stride[0] = 1, p_.pad[0] = 0, p_.dilation[0] = 1, p_.output_padding[0] = 0;
  const auto& K = p_.kernel;
  const int taps = K[0] * K[1] * K[2];
  const size_t expect = static_cast<size_t>(p.cin) * p.cout * taps;
  if (w.weight.size() != expect)
    throw Error(name + ": weight has " + std::to_string(w.weight.size()) + " values, expected " + std::to_string(expect));
  for (const auto* v : {&w.bias, &w.scale, &w.shift})
    if (!v->empty() && v->size() != static_cast<size_t>(p.cout))
      throw Error(name + ": bias/scale/shift must have " + std::to_string(p.cout) + " values");
  const ConvKernelChoice kc = conv_kernel_choice(ctx.info(), p.cout, std::getenv("SNVC_CONV_EXCHANGE"));
  sg_ = kc.width;
  shared_ = kc.shared;
  // Few output channels: run the split kernel (two tiles per subgroup, each half covering sg/2 * 4 channels).
  // Not on 4-lane subgroups: the kernel walks K in steps of at least 4 lanes.
  sumk_ = kc.sum_k;
  split_ = !sumk_ && sg_ >= 8 && static_cast<uint32_t>(p.cout) <= 2 * sg_;
  co4p_ = round_up((static_cast<uint32_t>(p.cout) + 3) / 4, channel_lanes());
  const uint32_t c4 = (static_cast<uint32_t>(p.cin) + 3) / 4;

  // Tap t = (td, th, tw) reads input offset t*dilation - pad (forward, relative to j*stride) or, for a transposed
  // conv's phase a, (a + pad - t*dilation) / stride where that divides exactly (relative to j).
  std::vector<std::array<int, 3>> phases;
  if (!p_.transposed) {
    phases.push_back({0, 0, 0});
  } else {
    for (int a0 = 0; a0 < p_.stride[0]; ++a0)
      for (int a1 = 0; a1 < p_.stride[1]; ++a1)
        for (int a2 = 0; a2 < p_.stride[2]; ++a2) phases.push_back({a0, a1, a2});
  }
  for (const auto& ph : phases) {
    Part part;
    part.phase = ph;
    std::vector<int> tap_index;
    for (int t = 0; t < taps; ++t) {
      const int tt[3] = {t / (K[1] * K[2]), (t / K[2]) % K[1], t % K[2]};
      std::array<int, 3> off{};
      bool hit = true;
      for (int a = 0; a < 3; ++a) {
        if (!p_.transposed) {
          off[a] = tt[a] * p_.dilation[a] - p_.pad[a];
        } else {
          const int num = ph[a] + p_.pad[a] - tt[a] * p_.dilation[a];
          const int s = p_.stride[a];
          if (((num % s) + s) % s != 0) { hit = false; break; }
          off[a] = (num - ((num % s) + s) % s) / s;
        }
      }
      if (!hit) continue;
      part.taps.push_back(off);
      tap_index.push_back(t);
    }
    // A phase that no tap reaches still gets its epilogue (bias, shift): one all-zero K block.
    part.k4p = round_up(std::max<uint32_t>(1, static_cast<uint32_t>(part.taps.size()) * c4), k_lanes());
    // W as GEMM operand: row k = (tap*C4 + ci/4)*4 + ci%4, column co; rows past K and columns past Cout are zero.
    std::vector<float> packed(static_cast<size_t>(part.k4p) * 4 * co4p_ * 4, 0.0f);
    for (size_t ti = 0; ti < tap_index.size(); ++ti)
      for (int co = 0; co < p.cout; ++co)
        for (int ci = 0; ci < p.cin; ++ci) {
          const int t = tap_index[ti];
          const float v = p_.transposed ? w.weight[(static_cast<size_t>(ci) * p.cout + co) * taps + t]
                                        : w.weight[(static_cast<size_t>(co) * p.cin + ci) * taps + t];
          const size_t k = (ti * c4 + ci / 4) * 4 + ci % 4;
          packed[(k * co4p_ + co / 4) * 4 + co % 4] = v;
        }
    part.weights = vk::Tensor::create(ctx, {static_cast<int64_t>(packed.size())}, name + ".weight", vk::PoolKind::kWeights);
    part.weights.upload(ctx, packed);
    parts_.push_back(std::move(part));
  }
  std::vector<float> ss(static_cast<size_t>(co4p_) * 8, 0.0f);
  for (int co = 0; co < p.cout; ++co) {
    const float scale = w.scale.empty() ? 1.0f : w.scale[co];
    const float bias = w.bias.empty() ? 0.0f : w.bias[co];
    const float shift = w.shift.empty() ? 0.0f : w.shift[co];
    ss[co] = scale;
    ss[co4p_ * 4 + co] = bias * scale + shift;
  }
  scale_shift_ = vk::Tensor::create(ctx, {static_cast<int64_t>(ss.size())}, name + ".scale_shift", vk::PoolKind::kWeights);
  scale_shift_.upload(ctx, ss);
  const ConvAlgo algo = p_.algo == ConvAlgo::kAuto ? (winograd_supported(p_) ? ConvAlgo::kWinograd : ConvAlgo::kDirect) : p_.algo;
  auto_ = p_.algo == ConvAlgo::kAuto;
  if (algo == ConvAlgo::kWinograd) init_winograd(w);
}

vk::Shape Conv::output_shape(const vk::Shape& in) const {
  if (static_cast<int>(in.size()) != p_.dims + 2)
    throw Error(name_ + ": expected a rank-" + std::to_string(p_.dims + 2) + " input, got " + vk::shape_str(in));
  const auto eo = p_.output_extent(spatial_extent(in, p_.dims));
  if (p_.dims == 2) return {in[0], p_.cout, eo[1], eo[2]};
  return {in[0], p_.cout, eo[0], eo[1], eo[2]};
}

std::array<uint64_t, 3> PackedLayout::strides() const {
  const uint64_t e0 = ext[0], e1 = ext[1], e2 = ext[2];
  if (!slab_major) return {e0 * e1 * e2, e1 * e2, e2};
  if (slab_axis() == 0) return {e1 * e2, c4 * e1 * e2, e2};  // [D][c4][H][W]
  return {e2, c4 * e1 * e2, c4 * e2};                        // [H][c4][W] (ext[0] == 1)
}

PackedLayout PackedLayout::cover(const PackedLayout& a, const PackedLayout& b) {
  if (a.c4 != b.c4) throw Error("PackedLayout::cover: different channel blocks");
  if (a.xi != 1 || b.xi != 1) throw Error("PackedLayout::cover: a Winograd-transformed layout is one conv's own");
  PackedLayout c;
  c.c4 = a.c4;
  c.slab_major = a.slab_major || b.slab_major;
  for (int i = 0; i < 3; ++i) {
    c.pad[i] = std::max(a.pad[i], b.pad[i]);
    c.ext[i] = std::max(c.pad[i] - a.pad[i] + a.ext[i], c.pad[i] - b.pad[i] + b.ext[i]);
  }
  return c;
}

bool PackedLayout::covers(const PackedLayout& need) const {
  if (c4 != need.c4 || xi != need.xi) return false;
  if (xi > 1) return pad == need.pad && ext == need.ext;
  for (int i = 0; i < 3; ++i)
    if (pad[i] < need.pad[i] || ext[i] - pad[i] < need.ext[i] - need.pad[i]) return false;
  return true;
}

namespace {

// Range of the input offsets (before padding) that the taps of p read, per axis: forward tap t reads
// t*dilation - pad relative to j*stride; a transposed conv's phase a reads (a + pad - t*dilation) / stride
// relative to j, for the taps where that divides exactly.
void tap_offset_range(const ConvParams& p, std::array<int, 3>& lo, std::array<int, 3>& hi) {
  for (int a = 0; a < 3; ++a) {
    const int k = p.dims == 2 && a == 0 ? 1 : p.kernel[a];
    const int d = p.dims == 2 && a == 0 ? 1 : p.dilation[a], pad = p.dims == 2 && a == 0 ? 0 : p.pad[a];
    const int s = p.dims == 2 && a == 0 ? 1 : p.stride[a];
    bool first = true;
    for (int ph = 0; ph < (p.transposed ? s : 1); ++ph)
      for (int t = 0; t < k; ++t) {
        int off;
        if (!p.transposed) {
          off = t * d - pad;
        } else {
          const int num = ph + pad - t * d;
          if (((num % s) + s) % s != 0) continue;
          off = (num - ((num % s) + s) % s) / s;
        }
        lo[a] = first ? off : std::min(lo[a], off);
        hi[a] = first ? off : std::max(hi[a], off);
        first = false;
      }
    if (first) lo[a] = hi[a] = 0;
  }
}

}  // namespace

PackedLayout conv_packed_layout(const ConvParams& p, const vk::Shape& in) {
  if (static_cast<int>(in.size()) != p.dims + 2)
    throw Error("conv: expected a rank-" + std::to_string(p.dims + 2) + " input, got " + vk::shape_str(in));
  std::array<int, 3> lo{}, hi{};
  tap_offset_range(p, lo, hi);
  ConvParams q = p;
  if (q.dims == 2) q.kernel[0] = 1, q.stride[0] = 1, q.pad[0] = 0, q.dilation[0] = 1, q.output_padding[0] = 0;
  const auto ei = spatial_extent(in, q.dims);
  const auto eo = q.output_extent(ei);
  PackedLayout L;
  L.c4 = (static_cast<uint32_t>(q.cin) + 3) / 4;
  for (int a = 0; a < 3; ++a) {
    const int64_t cs = q.transposed ? 1 : q.stride[a], os = q.transposed ? q.stride[a] : 1;
    L.pad[a] = static_cast<uint32_t>(std::max(0, -lo[a]));
    const int64_t jmax = (eo[a] + os - 1) / os;  // the largest phase's iteration extent
    const int64_t need = L.pad[a] + (jmax - 1) * cs + hi[a] + 1;
    L.ext[a] = static_cast<uint32_t>(std::max<int64_t>(need, L.pad[a] + ei[a]));
  }
  return L;
}

PackedLayout Conv::plain_layout(const vk::Shape& in) const {
  PackedLayout L = conv_packed_layout(p_, in);
  // Only a sample too large for one RGBA32F binding changes the texel order (record_slabs binds slabs of it).
  if (L.texels_per_n() > ctx_.max_texels(16)) L.slab_major = true;
  return L;
}

PackedLayout Conv::packed_layout(const vk::Shape& in) const {
  const PackedLayout L = plain_layout(in);
  if (wino_ && !wino_->ty.m) {  // two-axis Winograd transforms in its own dispatch, from this plain layout
    const auto eo = p_.output_extent(spatial_extent(in, p_.dims));
    const int64_t out_n = static_cast<int64_t>(p_.cout) * eo[0] * eo[1] * eo[2];
    if (winograd_samples(L, in, out_n) > 0) return winograd_layout(L, in);
  }
  return L;
}

vk::Shape Conv::scratch_shape(const vk::Shape& in) const { return packed_layout(in).shape(in[0]); }

int64_t Conv::samples_per_dispatch(int64_t in_n, int64_t out_n, uint64_t texels_per_n) const {
  const uint64_t lim1 = ctx_.max_texels(4), lim4 = ctx_.max_texels(16);
  const uint64_t worst1 = static_cast<uint64_t>(std::max(in_n, out_n));
  if (worst1 > lim1 || texels_per_n > lim4) return 0;
  return static_cast<int64_t>(std::min(lim1 / worst1, lim4 / texels_per_n));
}

void Conv::record(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, const vk::Tensor* residual,
                  const vk::Tensor* in2, const vk::Tensor* scratch) const {
  if (in.rank() != p_.dims + 2) throw Error(name_ + ": input '" + in.name() + "' has shape " + vk::shape_str(in.shape()));
  vk::Shape full = in.shape();
  full[1] = in.dim(1) + (in2 ? in2->dim(1) : 0);
  vk::Tensor packed;
  if (scratch) {
    packed = *scratch;
  } else {
    packed = vk::Tensor::create(ctx_, scratch_shape(full), name_ + ".packed_input");
    rec.keep(packed.allocation());
  }
  pack(rec, in, in2, packed);
  record_packed(rec, packed, packed_layout(full), full, out, residual);
}

void Conv::pack(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed) const {
  const int rank = p_.dims + 2;
  if (in.rank() != rank) throw Error(name_ + ": input '" + in.name() + "' has shape " + vk::shape_str(in.shape()));
  const int64_t N = in.dim(0);
  const int64_t ca = in.dim(1), cb = in2 ? in2->dim(1) : 0;
  if (ca + cb != p_.cin)
    throw Error(name_ + ": input has " + std::to_string(ca + cb) + " channels, the layer expects " + std::to_string(p_.cin));
  if (in2) {
    vk::Shape s2 = in.shape();
    s2[1] = cb;
    expect_shape(*in2, s2, name_ + " second input");
  }
  vk::Shape full = in.shape();
  full[1] = p_.cin;
  const PackedLayout L = packed_layout(full);
  expect_shape(packed, L.shape(N), name_ + " packed input");
  if (L.xi > 1) {
    pack_winograd(rec, in, in2, packed, L, full);
    return;
  }
  const auto ei = spatial_extent(full, p_.dims);
  const int64_t in_n = in.numel() / N, in2_n = in2 ? in2->numel() / N : 0;
  const int64_t fit = samples_per_dispatch(std::max(in_n, in2_n), 1, L.texels_per_n());
  if (L.slab_major || fit < 1) {
    pack_slabs(rec, in, in2, packed, L);
    return;
  }
  const int64_t per = aligned_samples(fit, N, {in_n, in2 ? in2_n : 4}, name_);
  if (ei[2] % 4 == 0) {
    pack_quads(rec, in, in2, packed, L, full, per);
    return;
  }
  const auto& pipe = ctx_.pipelines().get({"conv_pack",
                                           {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                            vk::BindKind::kStorageTexel},
                                           sizeof(PackPush), {}, 0});
  const uint32_t hw = L.ext[1] * L.ext[2];
  const auto S = L.strides();
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    PackPush pp{static_cast<uint32_t>(p_.cin), static_cast<uint32_t>(ca), L.c4,
                static_cast<uint32_t>(ei[0]), static_cast<uint32_t>(ei[1]), static_cast<uint32_t>(ei[2]),
                L.ext[0], L.ext[1], L.ext[2], L.pad[0], L.pad[1], L.pad[2], 1, 1, 1,
                0, L.c4, 0, 0, L.ext[1], static_cast<uint32_t>(S[0]), static_cast<uint32_t>(S[1]),
                static_cast<uint32_t>(S[2]), static_cast<uint32_t>(L.texels_per_n()), 0, 0, 0};
    const vk::Region a = in.region(n0 * in_n, cnt * in_n);
    const vk::Region b = in2 ? in2->region(n0 * in2_n, cnt * in2_n) : a;
    const int64_t tpn = static_cast<int64_t>(L.texels_per_n()) * 4;
    rec.dispatch(pipe, {read_texels(a), read_texels(b), write_texels(packed.region(n0 * tpn, cnt * tpn),
                                                                     VK_FORMAT_R32G32B32A32_SFLOAT)},
                 &pp, sizeof pp, groups(hw, 64), L.ext[0], static_cast<uint32_t>(cnt * L.c4), name_ + ".pack");
  }
}

// Rows of whole texels (Wi % 4 == 0): conv_pack_quads.comp reads the input through RGBA32F views, `per` samples
// per dispatch (their offsets are whole texels: every per-sample size is a multiple of Wi).
void Conv::pack_quads(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                      const PackedLayout& L, const vk::Shape& full, int64_t per) const {
  struct QuadPush {
    uint32_t C, Ca, Di, Hi, Wi, Hp, Wp, pad_d, pad_h, pad_w, s_c, s_z, s_y, n_out, per_row;
  };
  const int64_t N = in.dim(0);
  const auto ei = spatial_extent(full, p_.dims);
  const int64_t in_n = in.numel() / N, in2_n = in2 ? in2->numel() / N : 0;
  const auto S = L.strides();
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const uint32_t per_row = u(ei[2] / 4) + L.ext[2] - u(ei[2]);
  const QuadPush qp{u(p_.cin), u(in.dim(1)), u(ei[0]), u(ei[1]), u(ei[2]), L.ext[1], L.ext[2], L.pad[0], L.pad[1],
                    L.pad[2], u(S[0]), u(S[1]), u(S[2]), u(static_cast<int64_t>(L.texels_per_n())), per_row};
  const auto& pipe = ctx_.pipelines().get({"conv_pack_quads",
                                           {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                            vk::BindKind::kStorageTexel},
                                           sizeof(QuadPush), {}, 0});
  const int64_t tpn = static_cast<int64_t>(L.texels_per_n()) * 4;
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    const vk::Region a = in.region(n0 * in_n, cnt * in_n);
    const vk::Region b = in2 ? in2->region(n0 * in2_n, cnt * in2_n) : a;
    rec.dispatch(pipe,
                 {read_texels(a, VK_FORMAT_R32G32B32A32_SFLOAT), read_texels(b, VK_FORMAT_R32G32B32A32_SFLOAT),
                  write_texels(packed.region(n0 * tpn, cnt * tpn), VK_FORMAT_R32G32B32A32_SFLOAT)},
                 &qp, sizeof qp, groups(static_cast<uint64_t>(L.ext[1]) * per_row, 64), L.ext[0],
                 u(cnt * L.c4), name_ + ".pack");
  }
}

// One sample at a time, in boxes of (channel blocks, padded planes of the slab axis) whose input spans (NCDHW
// planes of the box's channels) and packed span (in L's texel order) each fit one binding: all channel blocks
// at once when that fits, else one block at a time. A box's channels are read through two bindings (A: its
// first half, or the channels from `in`; B: the rest), so one binding spans at most 2 channels of a block (3
// where the concatenation boundary cuts the block) plus the box's planes.
void Conv::pack_slabs(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                      const PackedLayout& L) const {
  const int64_t N = in.dim(0);
  const int64_t ca = in.dim(1), cb = in2 ? in2->dim(1) : 0, C = p_.cin;
  vk::Shape full = in.shape();
  full[1] = C;
  const auto ei = spatial_extent(full, p_.dims);
  const int ax = L.slab_axis();
  const auto S = L.strides();
  const int64_t P = L.ext[ax], pad = L.pad[ax];
  const int64_t sa = static_cast<int64_t>(S[ax == 0 ? 1 : 2]);  // texels between planes
  const int64_t rest = ax == 0 ? static_cast<int64_t>((L.ext[1] - 1) * S[2] + L.ext[2]) : L.ext[2];
  const int64_t sc = static_cast<int64_t>(S[0]);
  const int64_t vol = ei[0] * ei[1] * ei[2], ipl = ax == 0 ? ei[1] * ei[2] : ei[2];  // input elements per channel / plane
  const int64_t lim1 = detail::span_limit(ctx_), lim4 = static_cast<int64_t>(ctx_.max_texels(16));
  // Channel split point of a box of blocks [a4, a4 + g): the concatenation boundary if it cuts the box, else
  // the middle.
  auto split_at = [&](int64_t a4, int64_t g) {
    const int64_t c0 = 4 * a4, c1 = std::min<int64_t>(4 * (a4 + g), C);
    if (in2 && c0 < ca && ca < c1) return ca;
    return c0 + (c1 - c0 + 1) / 2;
  };
  auto in_span = [&](int64_t nc, int64_t np) { return nc <= 0 ? 0 : (nc - 1) * vol + np * ipl; };
  auto fits = [&](int64_t a4, int64_t g, int64_t np) {
    const int64_t c0 = 4 * a4, c1 = std::min<int64_t>(4 * (a4 + g), C), m = split_at(a4, g);
    return in_span(m - c0, np) <= lim1 && in_span(c1 - m, np) <= lim1 && (g - 1) * sc + (np - 1) * sa + rest <= lim4;
  };
  // The most planes a box of blocks [a4, a4 + g) fits (0: none).
  auto planes_fit = [&](int64_t a4, int64_t g) {
    if (!fits(a4, g, 1)) return int64_t{0};
    int64_t lo = 1, hi = std::min<int64_t>(P, detail::kMaxGroups);
    while (lo < hi) {
      const int64_t mid = lo + (hi - lo + 1) / 2;
      if (fits(a4, g, mid)) lo = mid; else hi = mid - 1;
    }
    return lo;
  };
  struct Box {
    int64_t a4, g, p0, np;
  };
  std::vector<Box> boxes;
  const int64_t all = planes_fit(0, L.c4);
  for (int64_t a4 = 0; a4 < L.c4; a4 += all ? L.c4 : 1) {
    const int64_t g = all ? L.c4 : 1, np = all ? all : planes_fit(a4, 1);
    if (np == 0)
      throw Error(name_ + ": one plane of channel block " + std::to_string(a4) + " of an input of " +
                  vk::shape_str(full) + " exceeds the device's texel-buffer limit; use a smaller grid");
    for (int64_t p0 = 0; p0 < P; p0 += np) boxes.push_back({a4, g, p0, std::min(np, P - p0)});
  }
  const auto& pipe = ctx_.pipelines().get({"conv_pack",
                                           {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                            vk::BindKind::kStorageTexel},
                                           sizeof(PackPush), {}, 0});
  const int64_t tpn = static_cast<int64_t>(L.texels_per_n());
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (int64_t n = 0; n < N; ++n)
    for (const auto& box : boxes) {
      // Input planes of this box (none where it lies in the padding).
      const int64_t i0 = std::clamp<int64_t>(box.p0 - pad, 0, ei[ax]);
      const int64_t i1 = std::clamp<int64_t>(box.p0 + box.np - pad, 0, ei[ax]);
      const int64_t c0 = 4 * box.a4, c1 = std::min<int64_t>(4 * (box.a4 + box.g), C), m = split_at(box.a4, box.g);
      // Channels [lo, hi) of the concatenated input, planes [i0, i1), from whichever tensor holds them; `skew`
      // elements precede channel lo's first plane in the binding.
      auto bind = [&](int64_t lo, int64_t hi, uint32_t& skew) {
        skew = 0;
        if (hi <= lo || i1 <= i0) return detail::read(detail::span(in, 0, 1));  // never read
        const bool second = lo >= ca;
        const vk::Tensor& t = second ? *in2 : in;
        const int64_t tc = second ? cb : ca, tl = second ? lo - ca : lo;
        const auto sp = detail::span(t, (n * tc + tl) * vol + i0 * ipl, (hi - lo - 1) * vol + (i1 - i0) * ipl);
        skew = sp.skew;
        return detail::read(sp);
      };
      uint32_t ska = 0, skb = 0;
      const vk::Binding ba = bind(c0, m, ska), bb = bind(m, c1, skb);
      // The shader reads channel c < m at A[c*vol + pos - a_off], c >= m at B[(c - m)*vol + pos - b_off].
      const uint32_t a_off = u(c0 * vol + i0 * ipl) - ska, b_off = u(i0 * ipl) - skb;
      const int64_t o_first = box.a4 * sc + box.p0 * sa;
      const vk::Region o = packed.region((n * tpn + o_first) * 4, ((box.g - 1) * sc + (box.np - 1) * sa + rest) * 4);
      const uint32_t rows = ax == 0 ? L.ext[1] : u(box.np);
      PackPush pp{u(C), u(m), L.c4, u(ei[0]), u(ei[1]), u(ei[2]), L.ext[0], L.ext[1], L.ext[2],
                  L.pad[0], L.pad[1], L.pad[2], 1, 1, 1,
                  u(box.a4), u(box.g), ax == 0 ? u(box.p0) : 0u, ax == 0 ? 0u : u(box.p0), rows,
                  u(sc), static_cast<uint32_t>(S[1]), static_cast<uint32_t>(S[2]), u(tpn), a_off, b_off, u(o_first)};
      rec.dispatch(pipe, {ba, bb, write_texels(o, VK_FORMAT_R32G32B32A32_SFLOAT)}, &pp, sizeof pp,
                   groups(static_cast<uint64_t>(rows) * L.ext[2], 64), ax == 0 ? u(box.np) : 1u, u(box.g),
                   name_ + ".pack");
    }
}

std::vector<vk::Tensor> Conv::koff_tables(vk::Recorder& rec, const PackedLayout& L) const {
  // K-block texel offsets of each part from a row base, padded with block 0 (its weights are zero).
  const auto S = L.strides();
  const uint32_t c4 = L.c4;
  std::vector<vk::Tensor> koffs;
  for (const auto& part : parts_) {
    std::vector<uint32_t> koff(part.k4p, 0);
    for (uint32_t kb = 0; kb < part.taps.size() * c4; ++kb) {
      const auto& o = part.taps[kb / c4];
      koff[kb] = static_cast<uint32_t>((kb % c4) * S[0] + (o[0] + L.pad[0]) * S[1] + (o[1] + L.pad[1]) * S[2] +
                                       (o[2] + L.pad[2]));
    }
    koffs.push_back(vk::Tensor::create(ctx_, {static_cast<int64_t>(part.k4p)}, name_ + ".koff"));
    koffs.back().upload_words(ctx_, koff);
    rec.keep(koffs.back().allocation());
  }
  return koffs;
}

const vk::Pipeline& Conv::conv_pipeline(uint32_t tm, bool epilogue) const {
  const uint32_t res = epilogue ? static_cast<uint32_t>(p_.residual) : 0u, act = epilogue ? static_cast<uint32_t>(p_.act) : 0u;
  return ctx_.pipelines().get(
      {(sg_ == 1 ? std::string("conv_igemm_x") : std::string(shared_ ? "conv_igemm_wg" : "conv_igemm_sg")) +
           std::to_string(sg_) + "_tm" + std::to_string(tm) + (split_ ? "_split" : sumk_ ? "_sumk" : ""),
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
        vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorage},
       sizeof(ConvPush), {res, act}, shared_ || sg_ == 1 ? 0u : sg_});
}

uint32_t Conv::rows_per_tile(uint64_t positions) const {
  const uint32_t tm = tile_rows(positions);
  // The shared kernels hold 128 * TM texels in shared memory: 24 KiB at TM = 12, above Vulkan's guaranteed 16.
  if (shared_ && tm * 128u * 16u > ctx_.info().max_shared_memory) return 8;
  return tm;
}

void Conv::record_packed(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& L, const vk::Shape& in_shape,
                         const vk::Tensor& out, const vk::Tensor* residual) const {
  if (static_cast<int>(in_shape.size()) != p_.dims + 2 || in_shape[1] != p_.cin)
    throw Error(name_ + ": input shape " + vk::shape_str(in_shape) + " does not fit the layer");
  const int64_t N = in_shape[0];
  const auto ei = spatial_extent(in_shape, p_.dims);
  const auto eo = p_.output_extent(ei);
  expect_shape(out, output_shape(in_shape), name_ + " output");
  if ((p_.residual != Residual::kNone) != (residual != nullptr))
    throw Error(name_ + ": residual tensor " + std::string(residual ? "given but the layer has none" : "missing"));
  if (residual) expect_shape(*residual, out.shape(), name_ + " residual");
  expect_shape(packed, L.shape(N), name_ + " packed input");
  if (L.xi > 1) {  // this conv's own transformed rows (pack() wrote them)
    if (!L.covers(packed_layout(in_shape))) throw Error(name_ + ": the transformed input is not this layer's own");
    const PackedLayout plain = plain_layout(in_shape);
    record_winograd(rec, packed, plain, in_shape, out, residual, winograd_samples(plain, in_shape, out.numel() / N), true);
    return;
  }
  if (!L.covers(conv_packed_layout(p_, in_shape))) throw Error(name_ + ": the packed input's layout does not cover the layer");
  if (wino_) {
    const int64_t per = winograd_samples(L, in_shape, out.numel() / N);
    if (per > 0) {
      record_winograd(rec, packed, L, in_shape, out, residual, per, false);
      return;
    }
  }
  uint32_t cs[3], os[3];
  for (int a = 0; a < 3; ++a) {
    cs[a] = p_.transposed ? 1 : p_.stride[a];
    os[a] = p_.transposed ? p_.stride[a] : 1;
  }
  const uint64_t texels_per_n = L.texels_per_n();
  const int64_t out_n = out.numel() / N;
  const uint64_t out_bytes = static_cast<uint64_t>(out_n) * 4;
  // A sample that does not fit one binding (packed input, output or residual) runs in slabs.
  if (L.slab_major || out_bytes > ctx_.max_bind_range() || samples_per_dispatch(1, out_n, texels_per_n) < 1) {
    record_slabs(rec, packed, L, in_shape, out, residual);
    return;
  }
  const auto S = L.strides();
  const uint32_t hw = static_cast<uint32_t>(S[1]), row = static_cast<uint32_t>(S[2]);
  // The output is a storage buffer (its scalar stores are much cheaper than a texel buffer's on lavapipe), so
  // each dispatch's slice must also stay under maxStorageBufferRange and start on its offset alignment.
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical(), &props);
  const uint64_t ssbo_align = std::max<uint64_t>(16, props.limits.minStorageBufferOffsetAlignment);
  const int64_t fit = std::min<int64_t>(samples_per_dispatch(1, out_n, texels_per_n),
                                        static_cast<int64_t>(ctx_.max_bind_range() / out_bytes));
  int64_t per = aligned_samples(fit, N, {out_n}, name_);
  per = aligned_samples(per, N, {out_n}, name_, ssbo_align);
  const std::vector<vk::Tensor> koffs = koff_tables(rec, L);

  const uint32_t ly = 128 / sg_;
  const uint32_t tiles_per_sg = tiles_per_subgroup(), lanes = channel_lanes();
  const uint32_t max_gy = 65535;
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    const int64_t tpn = static_cast<int64_t>(texels_per_n) * 4;
    const vk::Region xp = packed.region(n0 * tpn, cnt * tpn);
    const vk::Region o = out.region(n0 * out_n, cnt * out_n);
    const vk::Region r = residual ? residual->region(n0 * out_n, cnt * out_n) : o;
    for (size_t pi = 0; pi < parts_.size(); ++pi) {
      const auto& part = parts_[pi];
      uint32_t J[3];
      for (int ax = 0; ax < 3; ++ax)
        J[ax] = static_cast<uint32_t>(std::max<int64_t>(0, (eo[ax] - part.phase[ax] + os[ax] - 1) / os[ax]));
      if (J[0] == 0 || J[1] == 0 || J[2] == 0) continue;
      const uint32_t npos = J[0] * J[1] * J[2];
      const uint32_t tm = rows_per_tile(npos);
      const auto& conv = conv_pipeline(tm, true);
      const uint32_t tiles = (npos + tm - 1) / tm;
      const uint32_t per_dispatch = max_gy * ly * tiles_per_sg;
      for (uint32_t t0 = 0; t0 < tiles; t0 += per_dispatch) {
        const uint32_t nt = std::min(tiles - t0, per_dispatch);
        ConvPush cp{J[2], J[1], J[0], npos, tiles, t0, static_cast<uint32_t>(p_.cout), co4p_, part.k4p, row, hw,
                    static_cast<uint32_t>(texels_per_n), cs[2], cs[1], cs[0],
                    static_cast<uint32_t>(eo[2]), static_cast<uint32_t>(eo[1]), static_cast<uint32_t>(eo[0]),
                    os[2], os[1], os[0], static_cast<uint32_t>(part.phase[2]), static_cast<uint32_t>(part.phase[1]),
                    static_cast<uint32_t>(part.phase[0]), 0, 0, 0};
        // With no residual the Res binding is a dummy (the koff table); the shader never reads it then.
        rec.dispatch(conv,
                     {read_texels(xp, VK_FORMAT_R32G32B32A32_SFLOAT),
                      read_texels(part.weights, VK_FORMAT_R32G32B32A32_SFLOAT),
                      read_texels(koffs[pi], VK_FORMAT_R32_SINT),
                      read_texels(scale_shift_, VK_FORMAT_R32G32B32A32_SFLOAT),
                      residual ? read_texels(r) : read_texels(koffs[pi]),
                      vk::Binding{vk::BindKind::kStorage, o, true}},
                     &cp, sizeof cp, co4p_ / lanes, groups(nt, ly * tiles_per_sg), static_cast<uint32_t>(cnt), name_);
      }
    }
  }
}

namespace {

// Elements [first, first + count) of t for a binding whose start must be `align`-byte aligned: the view starts
// at the aligned boundary at or below `first`, `skew` elements before it.
detail::Span aligned_span(const vk::Tensor& t, int64_t first, int64_t count, uint64_t align) {
  const vk::Region full = t.region();
  const uint64_t byte = static_cast<uint64_t>(first) * 4;
  const uint64_t skew_bytes = (full.offset + byte) % align;
  vk::Region r = full;
  r.offset = full.offset + byte - skew_bytes;
  r.size = (skew_bytes + static_cast<uint64_t>(count) * 4 + 15) / 16 * 16;
  if (full.mapped) r.mapped = full.mapped + static_cast<std::ptrdiff_t>(byte) - static_cast<std::ptrdiff_t>(skew_bytes);
  return {r, static_cast<uint32_t>(skew_bytes / 4)};
}

}  // namespace

// One sample that does not fit one binding, in slabs of output planes along the outermost spatial axis (D for
// 3D, H for 2D; L.slab_axis()). Each conv dispatch binds only the packed planes its slab reads, the kernel's
// halo included (the whole sample instead when the layout is channel-major and one sample of it fits), and
// writes either straight into the output sample (when one sample's output and residual fit a binding) or into a
// compact scratch [Co][slab planes][rest] without residual and activation, which conv_igemm_scatter then copies
// into the NCDHW output a group of channels at a time, adding the residual and applying the activation.
void Conv::record_slabs(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& L, const vk::Shape& in_shape,
                        const vk::Tensor& out, const vk::Tensor* residual) const {
  const int64_t N = in_shape[0];
  const auto ei = spatial_extent(in_shape, p_.dims);
  const auto eo = p_.output_extent(ei);
  const int ax = L.slab_axis();
  if (ax == 1 && eo[0] != 1)
    throw Error(name_ + ": a sample of " + vk::shape_str(in_shape) +
                " exceeds the device's binding limit and has a single packed D plane; it cannot be split");
  int64_t cs[3], os[3];
  for (int a = 0; a < 3; ++a) {
    cs[a] = p_.transposed ? 1 : p_.stride[a];
    os[a] = p_.transposed ? p_.stride[a] : 1;
  }
  std::array<int, 3> lo{}, hi{};
  tap_offset_range(p_, lo, hi);
  const auto S = L.strides();
  const int64_t sa = static_cast<int64_t>(S[ax == 0 ? 1 : 2]);  // packed texels between planes of the slab axis
  const int64_t T = static_cast<int64_t>(L.texels_per_n()), E = L.ext[ax];
  const int64_t hi_plane = hi[ax] + static_cast<int64_t>(L.pad[ax]);  // furthest packed plane read from j*cs
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical(), &props);
  const uint64_t ssbo_align = std::max<uint64_t>(16, props.limits.minStorageBufferOffsetAlignment);
  const int64_t lim1 = detail::span_limit(ctx_), lim4 = static_cast<int64_t>(ctx_.max_texels(16));
  const int64_t out_lim =
      std::min(lim1, static_cast<int64_t>(ctx_.max_bind_range() / 4) - static_cast<int64_t>(ssbo_align / 4));
  const int64_t Co = p_.cout, out_n = out.numel() / N;
  const int64_t orest = ax == 0 ? eo[1] * eo[2] : eo[2], oplane = eo[0] * eo[1] * eo[2];
  const bool direct = out_n <= out_lim;
  const bool slab_in = L.slab_major;
  if (!slab_in && T > lim4)
    throw Error(name_ + ": the packed input (" + std::to_string(T) +
                " texels per sample, channel-major) exceeds the device's texel-buffer limit; lay it out as "
                "Conv::packed_layout does (slab-major)");
  const int64_t Q = (eo[ax] + os[ax] - 1) / os[ax];  // iteration positions along the slab axis
  auto in_planes = [&](int64_t nq) { return std::min<int64_t>(E, (nq - 1) * cs[ax] + hi_plane + 1); };
  auto out_planes = [&](int64_t nq) { return std::min<int64_t>(eo[ax], nq * os[ax]); };
  auto fits = [&](int64_t nq) {
    if (slab_in && in_planes(nq) * sa > lim4) return false;
    if (!direct && Co * out_planes(nq) * orest > out_lim) return false;
    return true;
  };
  if (!fits(1))
    throw Error(name_ + ": one slab of a sample of " + vk::shape_str(in_shape) + " (" + std::to_string(in_planes(1)) +
                " packed planes of " + std::to_string(sa) + " texels, " + std::to_string(Co * out_planes(1) * orest) +
                " output elements) exceeds the device's binding limit; use a smaller grid");
  int64_t nq = 1;
  for (int64_t hi_q = Q; nq < hi_q;) {  // the largest slab that fits (fits is monotone)
    const int64_t mid = nq + (hi_q - nq + 1) / 2;
    if (fits(mid))
      nq = mid;
    else
      hi_q = mid - 1;
  }
  // The scratch lives as long as the recording: keep it to ~16 MiB (slabs of at least one plane), which costs
  // only a few more dispatches (each still thousands of tiles) on sample sizes that need it.
  constexpr int64_t kScratchElems = 4 << 20;
  if (!direct) nq = std::min(nq, std::max<int64_t>(1, kScratchElems / (Co * os[ax] * orest)));
  vk::Tensor scratch;
  if (!direct) {
    scratch = vk::Tensor::create(ctx_, {Co * out_planes(nq) * orest}, name_ + ".slab_output");
    rec.keep(scratch.allocation());
  }
  const std::vector<vk::Tensor> koffs = koff_tables(rec, L);
  const auto& scatter = ctx_.pipelines().get(
      {"conv_igemm_scatter",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(ScatterPush), {static_cast<uint32_t>(p_.residual), static_cast<uint32_t>(p_.act)}, 0});
  const uint32_t ly = 128 / sg_;
  const uint32_t tiles_per_sg = tiles_per_subgroup(), lanes = channel_lanes();
  const uint32_t per_dispatch = 65535 * ly * tiles_per_sg;
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (int64_t n = 0; n < N; ++n)
    for (int64_t q0 = 0; q0 < Q; q0 += nq) {
      const int64_t q1 = std::min(Q, q0 + nq), o0 = q0 * os[ax], npo = std::min(q1 * os[ax], eo[ax]) - o0;
      vk::Region xp;
      uint32_t in0 = 0;
      if (slab_in) {
        const int64_t p0 = q0 * cs[ax], p1 = std::min<int64_t>(E, (q1 - 1) * cs[ax] + hi_plane + 1);
        xp = packed.region((n * T + p0 * sa) * 4, (p1 - p0) * sa * 4);
      } else {
        xp = packed.region(n * T * 4, T * 4);
        in0 = u(q0 * cs[ax] * sa);
      }
      detail::Span so, sr;
      uint32_t out0 = 0, res0 = 0, Do = u(eo[0]), Ho = u(eo[1]);
      if (direct) {
        so = aligned_span(out, n * out_n, out_n, ssbo_align);
        out0 = u(so.skew + o0 * orest);
        if (residual) {
          sr = detail::span(*residual, n * out_n, out_n);
          res0 = u(sr.skew + o0 * orest);
        }
      } else {
        so = aligned_span(scratch, 0, Co * npo * orest, ssbo_align);
        out0 = so.skew;
        if (ax == 0) Do = u(npo); else Ho = u(npo);
      }
      for (size_t pi = 0; pi < parts_.size(); ++pi) {
        const auto& part = parts_[pi];
        uint32_t J[3];
        for (int a = 0; a < 3; ++a)
          J[a] = u(std::max<int64_t>(0, (eo[a] - part.phase[a] + os[a] - 1) / os[a]));
        const int64_t j1 = std::min<int64_t>(q1, J[ax]);
        if (j1 <= q0 || J[0] == 0 || J[1] == 0 || J[2] == 0) continue;
        J[ax] = u(j1 - q0);
        const uint32_t npos = J[0] * J[1] * J[2];
        const uint32_t tm = rows_per_tile(npos);
        const auto& conv = conv_pipeline(tm, direct);
        const uint32_t tiles = (npos + tm - 1) / tm;
        for (uint32_t t0 = 0; t0 < tiles; t0 += per_dispatch) {
          const uint32_t nt = std::min(tiles - t0, per_dispatch);
          ConvPush cp{J[2], J[1], J[0], npos, tiles, t0, u(Co), co4p_, part.k4p, u(S[2]), u(S[1]), u(T),
                      u(cs[2]), u(cs[1]), u(cs[0]), u(eo[2]), Ho, Do, u(os[2]), u(os[1]), u(os[0]),
                      u(part.phase[2]), u(part.phase[1]), u(part.phase[0]), in0, out0, res0};
          rec.dispatch(conv,
                       {read_texels(xp, VK_FORMAT_R32G32B32A32_SFLOAT),
                        read_texels(part.weights, VK_FORMAT_R32G32B32A32_SFLOAT),
                        read_texels(koffs[pi], VK_FORMAT_R32_SINT),
                        read_texels(scale_shift_, VK_FORMAT_R32G32B32A32_SFLOAT),
                        direct && residual ? detail::read(sr) : read_texels(koffs[pi]),
                        vk::Binding{vk::BindKind::kStorage, so.region, true}},
                       &cp, sizeof cp, co4p_ / lanes, groups(nt, ly * tiles_per_sg), 1, name_);
        }
      }
      if (direct) continue;
      // Scatter the slab into the output, channel groups whose output (and residual) span fits one binding.
      const int64_t np_rest = npo * orest;
      const int64_t cg = std::min<int64_t>({Co, (lim1 - np_rest) / oplane + 1, detail::kMaxGroups});
      for (int64_t c0 = 0; c0 < Co; c0 += cg) {
        const int64_t nc = std::min(cg, Co - c0);
        const auto ss = detail::span(scratch, c0 * np_rest, nc * np_rest);
        const int64_t first = (n * Co + c0) * oplane + o0 * orest, count = (nc - 1) * oplane + np_rest;
        const auto sw = detail::span(out, first, count);
        const auto srr = residual ? detail::span(*residual, first, count) : ss;
        ScatterPush sp{u(np_rest), u(oplane), ss.skew, sw.skew, residual ? srr.skew : 0u};
        rec.dispatch(scatter, {detail::read(ss), detail::read(srr), detail::write(sw)}, &sp, sizeof sp,
                     groups(static_cast<uint64_t>(np_rest), 64), u(nc), 1, name_ + ".scatter");
      }
    }
}

std::vector<float> pack_reference(const std::vector<float>& in, const vk::Shape& s, int dims, const PackedLayout& L) {
  const auto e = spatial_extent(s, dims);
  const int64_t N = s[0], C = s[1];
  std::vector<float> out(static_cast<size_t>(N) * L.texels_per_n() * 4, 0.0f);
  const auto S = L.strides();
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t z = 0; z < e[0]; ++z)
        for (int64_t y = 0; y < e[1]; ++y)
          for (int64_t x = 0; x < e[2]; ++x) {
            const uint64_t texel = static_cast<uint64_t>(n) * L.texels_per_n() + (c / 4) * S[0] +
                                   (z + L.pad[0]) * S[1] + (y + L.pad[1]) * S[2] + x + L.pad[2];
            out[texel * 4 + c % 4] = in[static_cast<size_t>((((n * C + c) * e[0] + z) * e[1] + y) * e[2] + x)];
          }
  return out;
}

}  // namespace snvc::ops
