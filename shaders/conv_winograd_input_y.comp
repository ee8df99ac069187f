#version 450
#extension GL_EXT_control_flow_attributes : enable
#extension GL_GOOGLE_include_directive : require
// Two-axis Winograd, step 1b (engine/ops/conv_winograd.cpp): the rows conv_winograd_input.comp transformed along x,
// V1[n][xi][plane][y][t] (every packed row y < Hp of a plane), become ALPHA_Y sets per xi along y:
//   V[n][yi*ALPHA + xi][plane][ty][t] = sum_ky BT_y[yi][ky] * V1[n][xi][plane][y0 + ty*M_Y + ky][t]   (zero past Hp)
// In two passes each input row is transformed along x once, not once per tile row that reads it (ALPHA_Y / M_Y = 4
// tile rows for F(2, 7)).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALPHA = 10;  // sets along x
layout(constant_id = 1) const uint ALPHA_Y = 8;
layout(constant_id = 2) const uint M_Y = 2;
#define WMATY_ID 3
#include "winograd_matrix_y.glsl"  // BT_y
layout(push_constant) uniform PC {
  uint per_set;  // transformed texels per set and sample (planes * Ty * Tx)
  uint Tx;       // tiles per row
  uint Ty;       // tile rows per plane
  uint Hp;       // rows per plane of V1
  uint y0;       // row of V1 of the first tap of output y = 0
  uint n_v1;     // V1 texels per sample (ALPHA * planes * Hp * Tx)
} pc;
layout(binding = 0) uniform samplerBuffer V1;
layout(binding = 1, rgba32f) uniform writeonly imageBuffer V;  // a texel buffer: V spans more than a storage binding

void main() {
  WMATY_ARRAY;
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.per_set) return;
  const uint xi = gl_GlobalInvocationID.y, n = gl_GlobalInvocationID.z;
  const uint t = i % pc.Tx, row = i / pc.Tx;
  const uint plane = row / pc.Ty, yb = pc.y0 + (row % pc.Ty) * M_Y;
  const uint planes = pc.per_set / (pc.Ty * pc.Tx);
  const int src = int(n * pc.n_v1 + ((xi * planes + plane) * pc.Hp + yb) * pc.Tx + t);
  vec4 d[ALPHA_Y];
  [[unroll]] for (uint k = 0u; k < ALPHA_Y; k++)
    d[k] = yb + k < pc.Hp ? texelFetch(V1, src + int(k * pc.Tx)) : vec4(0.0);
  const int dst = int((n * ALPHA_Y * ALPHA + xi) * pc.per_set + i);
  [[unroll]] for (uint yi = 0u; yi < ALPHA_Y; yi++) {
    vec4 s = vec4(0.0);
    [[unroll]] for (uint k = 0u; k < ALPHA_Y; k++) s += WMATY[yi * ALPHA_Y + k] * d[k];
    imageStore(V, dst + int(yi * ALPHA * pc.per_set), s);
  }
}
