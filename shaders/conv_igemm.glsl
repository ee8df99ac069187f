// Implicit-GEMM convolution, lavapipe/CPU family (see docs/spec/lavapipe.md for why it looks like this).
//   out[n, co, j*os + oa] = act(epilogue(sum_k W[k, co] * Xp[n, k-block(k), tap(k) + j*s]))   per axis
// j runs over the iteration extent (Dj, Hj, Wj). A forward conv has os = 1, oa = 0; a transposed conv runs as
// one dispatch per output phase oa in [0, stride) with os = stride and that phase's taps (sub-pixel form).
// Xp is the input re-laid by conv_pack.comp: zero-padded, channels in blocks of 4 (one RGBA32F texel holds
// channels 4*c4 .. 4*c4+3 of one voxel): texel index n*n_in + c4*s_c + z*HpWp + y*Wp + x, where HpWp and Wp
// are the plane and row strides of the layout's texel order (channel-major: s_c = Dp*Hp*Wp; slab-major, see
// PackedLayout: planes outermost) and s_c only enters through koff.
// K is walked in blocks of 4 channels (kb = tap*C4 + c4); koff[kb] is that block's texel offset from a row base.
// Tile: a subgroup (SG lanes) computes TM consecutive iteration positions (in (d, h, w) order, so a tile may span
// rows: short rows waste no lanes) x SG*4 output channels
// (each lane owns 4 channels, one vec4 column of W). Each lane fetches one input texel per row per K step and
// the lanes exchange them with constant-index subgroupShuffle (one shufflevector on llvmpipe).
// With SPLIT defined, the subgroup is two halves of SG/2 lanes: each half covers SG/2*4 channels of its own
// tile (for layers with few output channels, e.g. 16 on 8-lane subgroups, where the full width would idle half
// the lanes); a half picks its row values from two constant-index shuffles.
// The including file defines SG (subgroup size, uint), SG_INT (the same for #if), LY (subgroups per
// workgroup), TM (rows per tile, default 8) and optionally SPLIT.
// With XSHARED defined (conv_igemm_wg*.comp) the lanes exchange their input texels through workgroup shared
// memory instead of subgroup shuffles: SG is then a width of the kernel's choosing (a row of the workgroup acts
// as the subgroup), so the kernel runs on devices of any subgroup size or without subgroup shuffles (64-lane
// GPUs without subgroup size control); the arithmetic, the tiling and the host side are the same.
// With SG_INT 1 (conv_igemm_x1_*.comp, layers of at most 4 output channels) there is no exchange: each invocation
// is a "subgroup" of one lane, fetches its own texels and computes TM positions x 4 channels (no padding to a
// subgroup's 16-128 channels for a 1-channel head).
// With SUMK (conv_igemm_sg*_sumk.comp, at most 4 output channels, devices with subgroup arithmetic) the lanes of
// a subgroup split K instead of the channels: all work on the same tile and its 4 channels, lane l on K blocks
// l, l + SG, ... with its own fetches (no exchange), and subgroupAdd sums their partial products.
#if !defined(XSHARED) && SG_INT > 1
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#endif
#ifdef SUMK
#extension GL_KHR_shader_subgroup_arithmetic : require
#endif
#extension GL_EXT_control_flow_attributes : enable

#ifndef TM
#define TM 8
#endif
#ifdef SPLIT
#define CL (SG / 2u)  // lanes across channels
#define CL_INT (SG_INT / 2)
#define RG 2u         // tiles per subgroup
#elif defined(SUMK)
#define CL 1u
#define CL_INT 1
#define RG 1u
#else
#define CL SG
#define CL_INT SG_INT
#define RG 1u
#endif

layout(local_size_x = SG, local_size_y = LY) in;
layout(constant_id = 0) const uint RESIDUAL = 0;  // 0 none, 1 added before the activation, 2 after
layout(constant_id = 1) const uint ACT = 0;       // 0 none, 1 ReLU, 2 sigmoid

layout(push_constant) uniform PC {
  uint Wj, Hj, Dj;      // iteration extent
  uint npos;            // Dj * Hj * Wj
  uint tiles;           // ceil(npos / TM)
  uint tile0;           // first tile of this dispatch
  uint Co, Co4p;        // output channels; texels per W row (padded to whole channel tiles)
  uint K4p;             // K blocks, padded to a multiple of SG
  uint Wp, HpWp;        // packed input strides (texels) of a row and a plane
  uint n_in;            // texels per sample of the packed input
  uint sx, sy, sz;      // input step per iteration step
  uint Wo, Ho, Do;      // extent of the output tensor
  uint osx, osy, osz;   // output step per iteration step
  uint ax, ay, az;      // output offset (phase)
  uint in0;             // texel offset of iteration position 0 in Xp (a slab of a large sample; else 0)
  uint out0, res0;      // element offsets of output position 0 in Out and Res (likewise)
  uint nxi, wxi;        // weight sets: sample z of the dispatch uses set z % nxi, wxi texels apart (Winograd's
                        // per-xi GEMMs, conv_winograd.cpp); a plain conv has nxi = 1
} pc;
// Every binding starts at the first sample of this dispatch (large batches are split by samples); a sample too
// large for one binding is split into slabs of its outermost spatial axis (engine/ops/conv.cpp), each dispatch
// binding only the planes it reads and writes, positions relative to in0 / out0 / res0.

layout(binding = 0) uniform samplerBuffer Xp;       // RGBA32F packed input
layout(binding = 1) uniform samplerBuffer Wt;       // RGBA32F weights [K][Co4p]
layout(binding = 2) uniform isamplerBuffer Koff;    // R32I per-K-block texel offsets
layout(binding = 3) uniform samplerBuffer ScaleShift;  // RGBA32F: texel co4 = scale, texel Co4p + co4 = shift
layout(binding = 4) uniform samplerBuffer Res;      // R32F residual, NCDHW (same shape as the output)
// The output is a storage buffer: on lavapipe its scalar stores cost a fraction of imageStore (bench ops:
// transposed conv3d 24 -> 37 GFLOP/s, conv3d 3^3 32->32 44 -> 47).
layout(std430, binding = 5) writeonly buffer Out_ { float outv[]; };  // NCDHW

vec4 acc[TM];
vec4 av[TM];

// ROW(i, c, l): component c of row i of the texel lane l of this lane's half fetched.
#ifdef XSHARED
shared vec4 xs[LY][SG][TM];  // 128 * TM texels: 16 KiB at TM = 8, 24 KiB at TM = 12
#ifdef SPLIT
#define ROW(i, c, l) xs[gl_LocalInvocationID.y][(half_hi ? CL : 0u) + l][i][c]
#else
#define ROW(i, c, l) xs[gl_LocalInvocationID.y][l][i][c]
#endif
#elif SG_INT == 1
#define ROW(i, c, l) av[i][c]
#else
#ifdef SPLIT
#define ROW(i, c, l) (half_hi ? subgroupShuffle(av[i][c], l + CL) : subgroupShuffle(av[i][c], l))
#else
#define ROW(i, c, l) subgroupShuffle(av[i][c], l)
#endif
#endif
#define STEP(l, c) { \
  vec4 b = texelFetch(Wt, int(wbase + ((kb0 + l) * 4u + c) * pc.Co4p + co4)); \
  [[unroll]] for (uint i = 0u; i < TM; i++) acc[i] += vec4(ROW(i, c, l)) * b; }
#define STEPL(l) STEP(l, 0u) STEP(l, 1u) STEP(l, 2u) STEP(l, 3u)
#define STEP4(o) STEPL(o + 0u) STEPL(o + 1u) STEPL(o + 2u) STEPL(o + 3u)
#define STEP8(o) STEP4(o) STEP4(o + 4u)

void main() {
#if defined(XSHARED) || SG_INT == 1
  const uint lane = gl_LocalInvocationID.x;
#else
  const uint lane = gl_SubgroupInvocationID;
#endif
  const uint cl = lane % CL;
#ifdef SUMK
  const bool half_hi = false;
#else
  const bool half_hi = lane >= CL;
#endif
  const uint co4 = gl_WorkGroupID.x * CL + cl;
  const uint tile_raw = pc.tile0 + (gl_WorkGroupID.y * LY + gl_LocalInvocationID.y) * RG + (half_hi ? 1u : 0u);
#ifndef XSHARED
  // (With XSHARED every invocation reaches the barriers: a row past the last tile repeats it, as a half does.)
  if (pc.tile0 + (gl_WorkGroupID.y * LY + gl_LocalInvocationID.y) * RG >= pc.tiles) return;  // whole subgroup
#endif
  // A half past the last tile computes the last tile again (so that every lane joins the shuffles) and stores nothing.
  const bool store = tile_raw < pc.tiles;
  const uint tile = min(tile_raw, pc.tiles - 1u);
  const uint n = gl_WorkGroupID.z;
  const uint wbase = (n % pc.nxi) * pc.wxi;
  // The tile's positions, walked from its first (one division each way, then carries); past the last position
  // the tile repeats it (every lane joins the shuffles) and stores nothing.
  const uint p0 = tile * TM;
  uint ox = p0 % pc.Wj;
  const uint t2 = p0 / pc.Wj;
  uint oh = t2 % pc.Hj;
  uint od = t2 / pc.Hj;
  const int nbase = int(n * pc.n_in + pc.in0);
  int base[TM];
  uint orow[TM];  // output element offset of each position within a channel
  [[unroll]] for (uint i = 0u; i < TM; i++) {
    base[i] = nbase + int(od * pc.sz * pc.HpWp + oh * pc.sy * pc.Wp + ox * pc.sx);
    orow[i] = ((od * pc.osz + pc.az) * pc.Ho + oh * pc.osy + pc.ay) * pc.Wo + ox * pc.osx + pc.ax;
    acc[i] = vec4(0.0);
    if (p0 + i + 1u < pc.npos) {
      ox++;
      if (ox == pc.Wj) {
        ox = 0u;
        oh++;
        if (oh == pc.Hj) {
          oh = 0u;
          od++;
        }
      }
    }
  }
#ifdef SUMK
  // Lane l takes K blocks l, l + SG, ...: its own input texels and weights, no exchange; a sum over the lanes
  // at the end.
  for (uint kb = lane; kb < pc.K4p; kb += SG) {
    const int off = texelFetch(Koff, int(kb)).x;
    [[unroll]] for (uint i = 0u; i < TM; i++) av[i] = texelFetch(Xp, base[i] + off);
    [[unroll]] for (uint c = 0u; c < 4u; c++) {
      const vec4 b = texelFetch(Wt, int(wbase + (kb * 4u + c) * pc.Co4p + co4));
      [[unroll]] for (uint i = 0u; i < TM; i++) acc[i] += av[i][c] * b;
    }
  }
  [[unroll]] for (uint i = 0u; i < TM; i++) acc[i] = subgroupAdd(acc[i]);
#else
  for (uint kb0 = 0u; kb0 < pc.K4p; kb0 += CL) {
    const int off = texelFetch(Koff, int(kb0 + cl)).x;
    [[unroll]] for (uint i = 0u; i < TM; i++) av[i] = texelFetch(Xp, base[i] + off);
#ifdef XSHARED
    [[unroll]] for (uint i = 0u; i < TM; i++) xs[gl_LocalInvocationID.y][lane][i] = av[i];
    barrier();
#endif
#if CL_INT == 1
    STEPL(0u)
#else
    STEP4(0u)
#endif
#if CL_INT >= 8
    STEP4(4u)
#endif
#if CL_INT >= 16
    STEP8(8u)
#endif
#if CL_INT >= 32
    STEP8(16u) STEP8(24u)
#endif
#ifdef XSHARED
    barrier();
#endif
  }
#endif
  if (!store) return;
  const vec4 scale = texelFetch(ScaleShift, int(co4));
  const vec4 shift = texelFetch(ScaleShift, int(pc.Co4p + co4));
  const uint plane = pc.Do * pc.Ho * pc.Wo;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint co = co4 * 4u + j;
    if (co >= pc.Co) break;
    const uint obase = (n * pc.Co + co) * plane;
    [[unroll]] for (uint i = 0u; i < TM; i++) {
      if (p0 + i >= pc.npos) break;
#ifdef SUMK
      if (i % SG != lane) continue;  // every lane holds the sums: each stores its share of the rows
#endif
      const uint o = obase + orow[i];
      float v = acc[i][j] * scale[j] + shift[j];
      if (RESIDUAL == 1u) v += texelFetch(Res, int(o + pc.res0)).x;
      if (ACT == 1u) v = max(v, 0.0);
      else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
      if (RESIDUAL == 2u) v += texelFetch(Res, int(o + pc.res0)).x;
      outv[o + pc.out0] = v;
    }
  }
}
