#version 450
#extension GL_EXT_control_flow_attributes : enable
#extension GL_GOOGLE_include_directive : require
// Winograd along x, step 1 fused with the re-layout (engine/ops/conv_winograd.cpp): reads the NCDHW input (or two,
// concatenated along channels) where conv_pack.comp would, and writes the transformed rows directly, as
// conv_winograd_input.comp computes them from conv_pack's output:
//   V[n][xi][row][t] = sum_k BT[xi][k] * X[n][4*c4 .. 4*c4+3][z][y][xb + DIL*k - pad_w]   (zero outside the input)
// row = (c4*Dp + zp)*Hp + yp over the padded planes and rows (z = zp - pad_d, y = yp - pad_h), t = rho*Tq + q,
// xb = x0 + rho + DIL*q*M (x0: the packed x of output 0's first tap, in the plain layout's padding).
// One invocation transforms G consecutive tiles q of one residue and row, reading their (G-1)*M + ALPHA inputs
// once (the tiles' windows overlap by ALPHA - M): 1.5-2.5x fewer input fetches than a tile each.
layout(local_size_x = 64) in;
#define G 4u
layout(constant_id = 0) const uint ALPHA = 6;
layout(constant_id = 1) const uint M = 4;
#define WMAT_ID 2
#include "winograd_matrix.glsl"  // BT
layout(push_constant) uniform PC {
  uint C, Ca;            // channels in total, channels taken from A (the rest from B)
  uint Di, Hi, Wi;       // input extent
  uint Dp, Hp;           // padded planes and rows
  uint pad_d, pad_h, pad_w;
  uint Tx, Tq, dil, x0;  // tiles per row, per residue; dilation along x; x of output 0's first tap (padded)
  uint Tg;               // groups of G tiles per residue (ceil(Tq / G))
  uint rows;             // transformed rows per xi of a sample (C4 * Dp * Hp)
  uint n_v;              // transformed texels per sample
} pc;
layout(binding = 0) uniform samplerBuffer A;   // R32F NCDHW, channels [0, Ca)
layout(binding = 1) uniform samplerBuffer B;   // R32F NCDHW, channels [Ca, C)
layout(binding = 2, rgba32f) uniform writeonly imageBuffer V;

void main() {
  WMAT_ARRAY;
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.rows * pc.dil * pc.Tg) return;
  const uint n = gl_GlobalInvocationID.y;
  const uint row = i / (pc.dil * pc.Tg), rg = i % (pc.dil * pc.Tg);
  const uint rho = rg / pc.Tg, q0 = (rg % pc.Tg) * G;
  const uint c4 = row / (pc.Dp * pc.Hp), zy = row % (pc.Dp * pc.Hp);
  const int z = int(zy / pc.Hp) - int(pc.pad_d), y = int(zy % pc.Hp) - int(pc.pad_h);
  const int xb = int(pc.x0 + rho + pc.dil * q0 * M) - int(pc.pad_w);
  const uint NX = (G - 1u) * M + ALPHA;  // inputs of the group's tiles
  vec4 d[NX];
  [[unroll]] for (uint k = 0u; k < NX; k++) d[k] = vec4(0.0);
  if (z >= 0 && z < int(pc.Di) && y >= 0 && y < int(pc.Hi)) {
    const uint plane = pc.Di * pc.Hi * pc.Wi;
    const uint pos = (uint(z) * pc.Hi + uint(y)) * pc.Wi;
    [[unroll]] for (uint j = 0u; j < 4u; j++) {
      const uint c = c4 * 4u + j;
      if (c >= pc.C) break;
      const bool a = c < pc.Ca;
      const uint base = a ? (n * pc.Ca + c) * plane + pos : (n * (pc.C - pc.Ca) + (c - pc.Ca)) * plane + pos;
      [[unroll]] for (uint k = 0u; k < NX; k++) {
        const int x = xb + int(pc.dil * k);
        if (x >= 0 && x < int(pc.Wi)) d[k][j] = a ? texelFetch(A, int(base) + x).x : texelFetch(B, int(base) + x).x;
      }
    }
  }
  const uint xi_stride = pc.rows * pc.Tx;
  [[unroll]] for (uint g = 0u; g < G; g++) {
    if (q0 + g >= pc.Tq) break;
    const int dst = int(n * pc.n_v + row * pc.Tx + rho * pc.Tq + q0 + g);
    [[unroll]] for (uint xi = 0u; xi < ALPHA; xi++) {
      vec4 v = vec4(0.0);
      [[unroll]] for (uint k = 0u; k < ALPHA; k++) v += WMAT[xi * ALPHA + k] * d[g * M + k];
      imageStore(V, dst + int(xi * xi_stride), v);
    }
  }
}
