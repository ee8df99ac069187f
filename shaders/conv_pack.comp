#version 450
#extension GL_EXT_control_flow_attributes : enable
// Re-lays an NCDHW input (or two, concatenated along channels) for conv_igemm: zero padding on every side,
// optional zero insertion (transposed convolution as a convolution), channels in RGBA32F blocks of 4.
//   Xp[n*n_out + c4*s_c + zp*s_z + yp*s_y + xp] = (X[n, 4*c4 + j, z, y, x])_j
//   where zp = pad_d + z*up_d (same for y, x), zero elsewhere and for channels >= C.
// The strides (s_c, s_z, s_y) select the packed order (channel-major or slab-major, see PackedLayout in
// include/snvc/ops/conv.hpp). One dispatch writes a box: channel blocks [c4_0, c4_0 + C4d), padded planes
// [zp0, zp0 + groups.y) and padded rows [yp0, yp0 + rows) of every sample it covers.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint C, Ca, C4;         // channels in total, channels taken from A (the rest from B), blocks of 4
  uint Di, Hi, Wi;        // input extent
  uint Dp, Hp, Wp;        // packed extent
  uint pad_d, pad_h, pad_w;
  uint up_d, up_h, up_w;  // zero-insertion factors (1 = none)
  uint c4_0, C4d;         // first channel block and channel blocks of this dispatch
  uint zp0, yp0, rows;    // first padded plane and row, rows of this dispatch
  uint s_c, s_z, s_y;     // packed texel strides of a channel block, a plane and a row
  uint n_out;             // packed texels per sample
  uint a_off, b_off, o_off;  // element (A, B) and texel (Out) index of each binding's first element
} pc;
// Every binding starts at the first sample of this dispatch (large batches are split by samples), or, when
// one sample is split into boxes, at a_off / b_off / o_off of that sample.
layout(binding = 0) uniform samplerBuffer A;  // R32F NCDHW, channels [0, Ca)
layout(binding = 1) uniform samplerBuffer B;  // R32F NCDHW, channels [Ca, C)
layout(binding = 2, rgba32f) uniform writeonly imageBuffer Out;

int src(uint p, uint pad, uint up, uint extent) {
  if (p < pad) return -1;
  const uint q = p - pad;
  if (q % up != 0u) return -1;
  const uint i = q / up;
  return i < extent ? int(i) : -1;
}

void main() {
  const uint xy = gl_GlobalInvocationID.x;
  if (xy >= pc.rows * pc.Wp) return;
  const uint zp = pc.zp0 + gl_GlobalInvocationID.y;
  const uint slab = gl_GlobalInvocationID.z;
  const uint n = slab / pc.C4d, c4 = pc.c4_0 + slab % pc.C4d;
  const uint yp = pc.yp0 + xy / pc.Wp, xp = xy % pc.Wp;
  const int z = src(zp, pc.pad_d, pc.up_d, pc.Di);
  const int y = src(yp, pc.pad_h, pc.up_h, pc.Hi);
  const int x = src(xp, pc.pad_w, pc.up_w, pc.Wi);
  vec4 v = vec4(0.0);
  if (z >= 0 && y >= 0 && x >= 0) {
    const uint plane = pc.Di * pc.Hi * pc.Wi;
    const uint pos = (uint(z) * pc.Hi + uint(y)) * pc.Wi + uint(x);
    [[unroll]] for (uint j = 0u; j < 4u; j++) {
      const uint c = c4 * 4u + j;
      if (c < pc.Ca) v[j] = texelFetch(A, int((n * pc.Ca + c) * plane + pos - pc.a_off)).x;
      else if (c < pc.C) v[j] = texelFetch(B, int((n * (pc.C - pc.Ca) + (c - pc.Ca)) * plane + pos - pc.b_off)).x;
    }
  }
  imageStore(Out, int(n * pc.n_out + c4 * pc.s_c + zp * pc.s_z + yp * pc.s_y + xp - pc.o_off), v);
}
