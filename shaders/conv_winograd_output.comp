#version 450
#extension GL_EXT_control_flow_attributes : enable
#extension GL_GOOGLE_include_directive : require
// Winograd along x (and optionally y), step 3 of 3 (engine/ops/conv_winograd.cpp): the ALPHA_Y * ALPHA products
// of each tile (step 2, the per-set GEMMs conv_igemm computes into Mt[n][yi*ALPHA + xi][co][r][t]) become
// M_Y x M outputs, with the conv's epilogue:
//   out[n][co][z][y][x] = act(sum_yi AT_y[jy][yi] sum_xi AT[i][xi] * Mt[n][yi*ALPHA + xi][co][r][t] * scale + shift
//                             [+ res]) [+ res],
//   r = z*Ty + ty, y = yo + ty*M_Y + jy, x = rho + DIL*(q*M + i), t = rho*Tq + q
// (conv_winograd_input.comp: residues of a conv dilated along x). Along x only, ALPHA_Y = M_Y = 1 and Ty = Ho.
// Outputs y >= Ho or x >= Wo are not written.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint RESIDUAL = 0;  // 0 none, 1 added before the activation, 2 after
layout(constant_id = 1) const uint ACT = 0;       // 0 none, 1 ReLU, 2 sigmoid
layout(constant_id = 2) const uint ALPHA = 6;
layout(constant_id = 3) const uint M = 4;
#define WMAT_ID 4
#include "winograd_matrix.glsl"  // AT
// QUADS = 4: each invocation folds 4 consecutive tiles (i = 4g .. 4g+3 of a channel's rows * Tx), reading each
// point's 4 products as one RGBA32F texel (a channel's rows * Tx is a multiple of 4); 1: one tile, R32F reads.
layout(constant_id = 104) const uint QUADS = 1;
layout(constant_id = 105) const uint ALPHA_Y = 1;
layout(constant_id = 106) const uint M_Y = 1;
#define WMATY_ID 107
#include "winograd_matrix_y.glsl"  // AT_y
layout(push_constant) uniform PC {
  uint rows;   // product rows per channel (Do * Ty)
  uint Tx;     // tiles per row (DIL * Tq)
  uint Tq;     // tiles per residue
  uint dil;    // dilation along x
  uint Wo;     // output row length
  uint Co;     // output channels
  uint Co4p;   // channel blocks of ScaleShift's scale half
  uint Ho;     // output rows per plane
  uint Ty;     // tile rows per plane (Ho along x only)
  uint yo;     // output row of tile row 0 (two-axis Winograd's chunks along y; else 0)
} pc;
layout(binding = 0) uniform samplerBuffer Mt;          // the products: RGBA32F view if QUADS = 4, else R32F
layout(binding = 1) uniform samplerBuffer ScaleShift;  // RGBA32F: texel co4 = scale, texel Co4p + co4 = shift
layout(binding = 2) uniform samplerBuffer Res;         // R32F residual, NCDHW like the output
layout(std430, binding = 3) writeonly buffer Out_ { float outv[]; };  // NCDHW

void main() {
  WMAT_ARRAY;
  WMATY_ARRAY;
  const uint g = gl_GlobalInvocationID.x;
  const uint per_co = pc.rows * pc.Tx;
  if (g * QUADS >= per_co) return;
  const uint co = gl_GlobalInvocationID.y;
  const uint n = gl_GlobalInvocationID.z;
  const uint set_stride = pc.Co * per_co;
  const uint src = (n * ALPHA_Y * ALPHA * pc.Co + co) * per_co + g * QUADS;
  // acc[e][jy][j]: the x-transformed products of tile e's set row yi, folded along y as they come.
  float acc[QUADS][M_Y][M];
  [[unroll]] for (uint e = 0u; e < QUADS; e++)
    [[unroll]] for (uint jy = 0u; jy < M_Y; jy++)
      [[unroll]] for (uint j = 0u; j < M; j++) acc[e][jy][j] = 0.0;
  [[unroll]] for (uint yi = 0u; yi < ALPHA_Y; yi++) {
    float m[QUADS][ALPHA];
    [[unroll]] for (uint xi = 0u; xi < ALPHA; xi++) {
      const uint at = src + (yi * ALPHA + xi) * set_stride;
      if (QUADS == 4u) {
        const vec4 q = texelFetch(Mt, int(at / 4u));
        [[unroll]] for (uint e = 0u; e < QUADS; e++) m[e][xi] = q[e];
      } else {
        m[0][xi] = texelFetch(Mt, int(at)).x;
      }
    }
    [[unroll]] for (uint e = 0u; e < QUADS; e++)
      [[unroll]] for (uint j = 0u; j < M; j++) {
        float px = 0.0;
        [[unroll]] for (uint xi = 0u; xi < ALPHA; xi++) px += WMAT[j * ALPHA + xi] * m[e][xi];
        [[unroll]] for (uint jy = 0u; jy < M_Y; jy++) acc[e][jy][j] += WMATY[jy * ALPHA_Y + yi] * px;
      }
  }
  const float scale = texelFetch(ScaleShift, int(co / 4u))[co % 4u];
  const float shift = texelFetch(ScaleShift, int(pc.Co4p + co / 4u))[co % 4u];
  [[unroll]] for (uint e = 0u; e < QUADS; e++) {
    const uint i = g * QUADS + e;
    if (i >= per_co) break;
    const uint r = i / pc.Tx, t = i % pc.Tx;
    const uint z = r / pc.Ty, yb = pc.yo + (r % pc.Ty) * M_Y;
    const uint x0 = t / pc.Tq + pc.dil * (t % pc.Tq) * M;
    [[unroll]] for (uint jy = 0u; jy < M_Y; jy++) {
      if (yb + jy >= pc.Ho) break;
      const uint obase = ((n * pc.Co + co) * (pc.rows / pc.Ty) + z) * pc.Ho * pc.Wo + (yb + jy) * pc.Wo + x0;
      [[unroll]] for (uint j = 0u; j < M; j++) {
        if (x0 + pc.dil * j >= pc.Wo) break;
        float v = acc[e][jy][j] * scale + shift;
        const uint o = obase + pc.dil * j;
        if (RESIDUAL == 1u) v += texelFetch(Res, int(o)).x;
        if (ACT == 1u) v = max(v, 0.0);
        else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
        if (RESIDUAL == 2u) v += texelFetch(Res, int(o)).x;
        outv[o] = v;
      }
    }
  }
}
