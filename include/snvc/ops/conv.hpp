// Convolution and transposed convolution, 2D (NCHW) and 3D (NCDHW), fp32, with a fused epilogue:
//   y = act((conv(x) + bias) * scale + shift [+ r]) [+ r]   (scale/shift: folded BatchNorm; r: residual)
// Weight layouts as PyTorch: conv [Cout, Cin, (kd,) kh, kw]; transposed [Cin, Cout, (kd,) kh, kw].
// Per-axis arrays are (d, h, w); for 2D only h and w are used.
#pragma once
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "snvc/ops/common.hpp"
#include "snvc/ops/winograd.hpp"

namespace snvc::ops {

// How a forward conv multiplies: kDirect is the implicit GEMM (conv_igemm); kWinograd runs Winograd F(m, r)
// along x (conv_winograd.cpp: alpha = m + r - 1 products per m outputs instead of m * r, for every tap in y and z)
// and throws where the layer does not allow it; kAuto is kWinograd where the layer allows it, else kDirect.
// Winograd's fp32 error is larger than direct's (tests/ops/test_conv_winograd.cpp states the bound per tile).
enum class ConvAlgo : uint32_t { kDirect = 0, kWinograd = 1, kAuto = 2 };

struct ConvParams {
  int dims = 2;  // 2 or 3
  int cin = 0, cout = 0;
  std::array<int, 3> kernel{1, 1, 1}, stride{1, 1, 1}, pad{0, 0, 0}, dilation{1, 1, 1};
  bool transposed = false;
  std::array<int, 3> output_padding{0, 0, 0};  // transposed only
  Activation act = Activation::kNone;
  Residual residual = Residual::kNone;
  ConvAlgo algo = ConvAlgo::kDirect;
  int winograd_tile = 0;  // m of F(m, r) along x; 0: winograd_default_tile(kernel width)
  // m of F(m, r) along y as well (two-axis Winograd: the GEMMs run the z taps only); 0: none; -1 (the default):
  // winograd_default_tile_y(*this). Needs stride 1 and dilation 1 along y.
  int winograd_tile_y = -1;

  // Output spatial extent for an input extent (d, h, w); throws if non-positive.
  std::array<int64_t, 3> output_extent(const std::array<int64_t, 3>& in) const;
  void validate() const;  // throws snvc::Error naming the bad field
};

struct ConvWeights {
  std::vector<float> weight;       // layout above
  std::vector<float> bias;         // empty or cout
  std::vector<float> scale, shift; // empty or cout each
};

// Whether Winograd along x applies to p: a forward conv with stride 1 and 2..8 taps along x (any dilation).
bool winograd_supported(const ConvParams& p);
// The tile m per kernel width r (F(4, 3), F(6, 5), F(4, 7)): measured in `snvc bench ops` (docs/performance.md).
int winograd_default_tile(int r);
// m along y of a Winograd conv, 0 for none (measured: docs/performance.md).
int winograd_default_tile_y(const ConvParams& p);
// The algorithm the network builders give their convs: SNVC_CONV=auto (unset: the same: Winograd where a layer
// allows it) or direct (every conv direct, e.g. to compare).
// Throws snvc::Error naming the variable for any other value.
ConvAlgo conv_algo_from_env();

// Spatial extent (d, h, w) of an NCHW / NCDHW shape (d = 1 for 2D).
std::array<int64_t, 3> spatial_extent(const vk::Shape& s, int dims);

// Multiply-accumulates of one run (zeros inserted by a transposed conv's stride not counted).
double conv_macs(const ConvParams& p, const vk::Shape& in);

// The re-laid input a conv reads (shaders/conv_pack.comp): per sample, channel blocks of 4 (one RGBA32F texel
// per voxel and block), each block a zero-padded (D, H, W) volume: input voxel (z, y, x) sits at
// (z + pad[0], y + pad[1], x + pad[2]) of an ext[0] x ext[1] x ext[2] box. Several convs (or a producer such as
// ops::grid_sample_packed) can share one layout that covers all of them.
//
// Texel order within a sample: channel-major by default, [c4][D][H][W]. A sample whose packed texels exceed one
// texel-buffer binding (ctx.max_texels(16)) is laid out slab-major instead, so that a slab of planes along the
// outermost spatial axis is contiguous across channel blocks: [D][c4][H][W] when ext[0] > 1 (3D), else
// [H][c4][W] (2D). Conv::packed_layout picks slab-major automatically only when a sample does not fit (the
// free conv_packed_layout never does); ops::grid_sample_packed writes channel-major layouts only (it rejects
// samples that large). The size and the shape() are the same in both orders.
struct PackedLayout {
  std::array<uint32_t, 3> pad{0, 0, 0}, ext{1, 1, 1};
  uint32_t c4 = 1;  // channel blocks
  bool slab_major = false;
  // > 1: a conv's own Winograd-transformed input (conv_winograd.cpp): xi sets of the rows above, one per
  // transform point, each row ext[2] tiles long ([xi][c4][D][H][tiles] per sample). Only that conv reads it.
  uint32_t xi = 1;
  uint64_t texels_per_n() const { return static_cast<uint64_t>(xi) * c4 * ext[0] * ext[1] * ext[2]; }
  // The tensor shape holding N samples: [N, texels * 4].
  vk::Shape shape(int64_t n) const { return {n, static_cast<int64_t>(texels_per_n() * 4)}; }
  // The spatial axis whose planes are outermost in slab-major order (0: D, 1: H).
  int slab_axis() const { return ext[0] > 1 ? 0 : 1; }
  // Texel strides of a channel block, a D plane and an H row within a sample (the W stride is 1).
  std::array<uint64_t, 3> strides() const;
  // The smallest layout both a and b can read (same channel blocks; slab-major if either is; neither transformed).
  static PackedLayout cover(const PackedLayout& a, const PackedLayout& b);
  // Whether a conv needing `need` can read this layout (pads and extents; the texel order does not matter).
  bool covers(const PackedLayout& need) const;
};

// The re-layout a conv with parameters p needs for an input of shape `in` (= Conv::packed_layout).
PackedLayout conv_packed_layout(const ConvParams& p, const vk::Shape& in);

class Conv {
 public:
  Conv(vk::Context& ctx, const ConvParams& p, const ConvWeights& w, const std::string& name);
  const ConvParams& params() const { return p_; }
  const std::string& name() const { return name_; }
  vk::Shape output_shape(const vk::Shape& in) const;
  // Records the convolution of `in` (or of channels-concatenated `in` ++ `in2`) into `out`. The re-laid input
  // goes to `scratch` (shape scratch_shape(in)) when given, else to memory the recorder keeps alive.
  void record(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, const vk::Tensor* residual = nullptr,
              const vk::Tensor* in2 = nullptr, const vk::Tensor* scratch = nullptr) const;
  // The shape of the re-laid input for an input of shape `in` (channels of in ++ in2 counted as cin).
  vk::Shape scratch_shape(const vk::Shape& in) const;
  // Re-lays `in` (++ `in2`) into `packed` (shape scratch_shape of the concatenated input): the first half of
  // record(); record_packed() is the second.
  void pack(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed) const;
  // This conv's own re-layout of an input of shape `in` (slab-major when one sample exceeds a binding; for a
  // Winograd conv whose batch fits its bindings, the transformed rows, xi > 1: pack() transforms as it re-lays).
  PackedLayout packed_layout(const vk::Shape& in) const;
  // F(m, r)'s m when this conv runs Winograd along x where it can (record falls back to direct for packed layouts
  // that are slab-major, or samples too large for its bindings), else 0.
  int winograd_tile() const { return wino_ ? wino_->t.m : 0; }
  // m along y of a two-axis Winograd conv, else 0.
  int winograd_tile_y() const { return wino_ ? wino_->ty.m : 0; }
  // The convolution of an input of shape `in_shape` already re-laid into `packed` with `layout` (which must cover
  // packed_layout(in_shape)).
  void record_packed(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& layout, const vk::Shape& in_shape,
                     const vk::Tensor& out, const vk::Tensor* residual = nullptr) const;

 private:
  // One implicit-GEMM dispatch: a forward conv is one part; a transposed conv has one part per output phase
  // (sub-pixel decomposition: output j*stride + phase gathers only the taps that land on it, no zero MACs).
  struct Part {
    std::array<int, 3> phase{0, 0, 0};
    std::vector<std::array<int, 3>> taps;  // input offset per axis of each tap, before padding
    uint32_t k4p = 0;
    vk::Tensor weights;
  };
  vk::Context& ctx_;
  ConvParams p_;
  std::string name_;
  uint32_t sg_ = 8;       // lanes per row of the GEMM's workgroup (the subgroup size, or the shared kernels' width)
  bool shared_ = false;   // conv_igemm_wg* (exchange through shared memory) instead of conv_igemm_sg*
  bool split_ = false;    // conv_igemm SPLIT variant (few output channels)
  bool sumk_ = false;     // conv_igemm SUMK variant (at most 4 output channels: the lanes split K)
  uint32_t co4p_ = 0;
  // Lanes of a subgroup across output channel blocks, across K blocks per step, and tiles per subgroup.
  uint32_t channel_lanes() const { return sumk_ ? 1 : split_ ? sg_ / 2 : sg_; }
  uint32_t k_lanes() const { return sumk_ ? sg_ : channel_lanes(); }
  uint32_t tiles_per_subgroup() const { return split_ ? 2 : 1; }
  vk::Tensor scale_shift_;
  std::vector<Part> parts_;
  // Winograd along x (and y): per set (yi, xi), the GEMM weights over the (z, y) taps, or the z taps only
  // (G applied along x, and along y), K blocks as a Part's.
  struct Winograd {
    Winograd1D t;
    Winograd1D ty;  // along y; m = 0 (alpha 0): along x only
    std::vector<std::array<int, 3>> taps;  // (z, y) input offsets before padding (y = 0 along both); x = 0
    uint32_t k4p = 0;
    vk::Tensor weights;    // sets() sets of [k4p * 4][co4p] texels, set yi * alpha + xi
    uint32_t alpha_y() const { return ty.m ? static_cast<uint32_t>(ty.alpha) : 1u; }
    uint32_t m_y() const { return ty.m ? static_cast<uint32_t>(ty.m) : 1u; }
    uint32_t sets() const { return alpha_y() * static_cast<uint32_t>(t.alpha); }
    vk::Tensor unit;       // ScaleShift of the GEMMs: scale 1, shift 0
  };
  std::shared_ptr<Winograd> wino_;
  bool auto_ = false;  // chosen by ConvAlgo::kAuto: small rows fall back to direct

  void init_winograd(const ConvWeights& w);
  // Samples per dispatch of the Winograd path for this input, 0 when it cannot run (then record runs direct).
  int64_t winograd_samples(const PackedLayout& L, const vk::Shape& in_shape, int64_t out_n) const;
  // `transformed`: `packed` already holds this conv's transformed rows (its own packed_layout, xi > 1); else it is
  // the plain re-layout L, transformed here.
  void record_winograd(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& L, const vk::Shape& in_shape,
                       const vk::Tensor& out, const vk::Tensor* residual, int64_t per, bool transformed) const;
  // The plain re-layout of an input of shape `in` (conv_pack's; slab-major when a sample exceeds a binding).
  PackedLayout plain_layout(const vk::Shape& in) const;
  // The transformed layout for plain layout L (xi = alpha, ext[2] = tiles per row).
  PackedLayout winograd_layout(const PackedLayout& L, const vk::Shape& in_shape) const;
  // pack() for a transformed layout T (conv_winograd_pack.comp: reads NCDHW, writes the transformed rows).
  void pack_winograd(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                     const PackedLayout& T, const vk::Shape& full) const;

  // Samples per dispatch of the fast path (whole samples per binding), 0 when one sample does not fit.
  int64_t samples_per_dispatch(int64_t in_n, int64_t out_n, uint64_t texels_per_n) const;
  // K-block texel offsets of each part in layout L (uploaded; kept alive by rec).
  std::vector<vk::Tensor> koff_tables(vk::Recorder& rec, const PackedLayout& L) const;
  // The conv_igemm pipeline for tiles of tm rows, with this layer's residual and activation or without them.
  const vk::Pipeline& conv_pipeline(uint32_t tm, bool epilogue) const;
  // Positions per GEMM tile (8 or 12) for a dispatch over `positions`; 8 where 12 exceeds shared memory.
  uint32_t rows_per_tile(uint64_t positions) const;
  // A sample too large for one binding, split into slabs of its outermost spatial axis (see conv.cpp).
  void pack_quads(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                  const PackedLayout& L, const vk::Shape& full, int64_t per) const;
  void pack_slabs(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor* in2, const vk::Tensor& packed,
                  const PackedLayout& L) const;
  void record_slabs(vk::Recorder& rec, const vk::Tensor& packed, const PackedLayout& L, const vk::Shape& in_shape,
                    const vk::Tensor& out, const vk::Tensor* residual) const;
};

// Reference CPU re-layout into a PackedLayout (for tests of producers that write packed inputs directly).
struct PackedLayout;
std::vector<float> pack_reference(const std::vector<float>& in, const vk::Shape& in_shape, int dims,
                                  const PackedLayout& layout);

// CPU reference (plain loops, double accumulation) with the same semantics.
std::vector<float> conv_reference(const ConvParams& p, const ConvWeights& w, const std::vector<float>& in,
                                  const vk::Shape& in_shape, const std::vector<float>* residual = nullptr);

}  // namespace snvc::ops
