#version 450
#extension GL_EXT_control_flow_attributes : enable
#extension GL_GOOGLE_include_directive : require
// Winograd along x, step 1 of 3 (engine/ops/conv_winograd.cpp): each packed input row (conv_pack's channel-major
// layout, one RGBA32F texel per voxel and block of 4 channels) becomes ALPHA transformed rows of one texel per
// output tile of M positions:
//   V[n][xi][row][t] = sum_k BT[xi][k] * Xp[n][row][x0 + rho + DIL*(q*M + k)]   (zero past the packed row)
// row = (c4*D + z)*H + y runs over every packed row of a sample, t = rho*Tq + q over the tiles: a conv dilated by
// DIL along x is DIL interleaved undilated ones, residue rho in [0, DIL), Tq tiles each. A window of Hw rows per
// plane from packed row ys (two-axis Winograd's chunks along y; else Hw = Hp, ys = 0): row = plane*Hw + yl reads
// packed row plane*Hp + ys + yl.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALPHA = 6;
layout(constant_id = 1) const uint M = 4;
#define WMAT_ID 2
#include "winograd_matrix.glsl"  // BT
layout(push_constant) uniform PC {
  uint rows;       // packed rows per sample
  uint Wp;         // packed row length (texels)
  uint Tx;         // tiles per row (DIL * Tq)
  uint Tq;         // tiles per residue
  uint dil;        // dilation along x
  uint x0;         // packed x of the first tap of output x = 0
  uint n_in;       // packed texels per sample
  uint n_v;        // transformed texels per sample (ALPHA * rows * Tx)
  uint Hp;         // packed rows per plane
  uint Hw;         // rows per plane of the window
  uint ys;         // its first packed row
} pc;
layout(binding = 0) uniform samplerBuffer Xp;
layout(binding = 1, rgba32f) uniform writeonly imageBuffer V;

void main() {
  WMAT_ARRAY;
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.rows * pc.Tx) return;
  const uint n = gl_GlobalInvocationID.y;
  const uint row = i / pc.Tx, t = i % pc.Tx;
  const uint xb = pc.x0 + t / pc.Tq + pc.dil * (t % pc.Tq) * M;
  const int src = int(n * pc.n_in + ((row / pc.Hw) * pc.Hp + pc.ys + row % pc.Hw) * pc.Wp + xb);
  vec4 d[ALPHA];
  [[unroll]] for (uint k = 0u; k < ALPHA; k++)
    d[k] = xb + pc.dil * k < pc.Wp ? texelFetch(Xp, src + int(pc.dil * k)) : vec4(0.0);
  const int dst = int(n * pc.n_v + i);
  const uint xi_stride = pc.rows * pc.Tx;
  [[unroll]] for (uint xi = 0u; xi < ALPHA; xi++) {
    vec4 v = vec4(0.0);
    [[unroll]] for (uint k = 0u; k < ALPHA; k++) v += WMAT[xi * ALPHA + k] * d[k];
    imageStore(V, dst + int(xi * xi_stride), v);
  }
}
