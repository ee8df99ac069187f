#version 450
#extension GL_EXT_control_flow_attributes : enable
// conv_pack.comp for inputs whose rows are whole texels (Wi % 4 == 0; no zero insertion; one sample's channel
// blocks in channel-major order): reads the NCDHW input through an RGBA32F view, one vector fetch for 4
// consecutive x of a channel instead of 4 scalar fetches (lavapipe scalarises R32F fetches per lane), and writes
// the 4 packed texels those 4 fetches fill (channels transposed into each texel):
//   Xp[n*n_out + c4*s_c + zp*s_z + yp*s_y + pad_w + 4q + m] = (X[n, 4*c4 + j, z, y, 4q + m])_j,  m < 4
// Per packed row of Wp texels there are Wi/4 such quad invocations and Wp - Wi edge invocations, each writing one
// texel of the zero padding columns; rows and planes in the padding are zeros.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint C, Ca;          // channels in total, channels taken from A (the rest from B)
  uint Di, Hi, Wi;     // input extent
  uint Hp, Wp;         // packed rows per plane, texels per row
  uint pad_d, pad_h, pad_w;
  uint s_c, s_z, s_y;  // packed texel strides of a channel block, a plane and a row
  uint n_out;          // packed texels per sample
  uint per_row;        // invocations per packed row: Wi/4 + Wp - Wi
} pc;
// Bindings start at the first sample of this dispatch.
layout(binding = 0) uniform samplerBuffer A;  // RGBA32F view of NCDHW, channels [0, Ca)
layout(binding = 1) uniform samplerBuffer B;  // RGBA32F view of NCDHW, channels [Ca, C)
layout(binding = 2, rgba32f) uniform writeonly imageBuffer Out;

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.Hp * pc.per_row) return;
  const uint zp = gl_GlobalInvocationID.y;
  const uint C4 = (pc.C + 3u) / 4u;
  const uint n = gl_GlobalInvocationID.z / C4, c4 = gl_GlobalInvocationID.z % C4;
  const uint yp = i / pc.per_row, q = i % pc.per_row;
  const uint q4 = pc.Wi / 4u;
  const uint obase = n * pc.n_out + c4 * pc.s_c + zp * pc.s_z + yp * pc.s_y;
  if (q >= q4) {
    const uint e = q - q4;  // left padding columns first, then the right ones
    imageStore(Out, int(obase + (e < pc.pad_w ? e : pc.Wi + e)), vec4(0.0));
    return;
  }
  vec4 t[4];  // t[j]: channel 4*c4 + j at x = 4q .. 4q + 3
  [[unroll]] for (uint j = 0u; j < 4u; j++) t[j] = vec4(0.0);
  const int z = int(zp) - int(pc.pad_d), y = int(yp) - int(pc.pad_h);
  if (z >= 0 && z < int(pc.Di) && y >= 0 && y < int(pc.Hi)) {
    const uint plane = pc.Di * pc.Hi * q4;  // texels per channel
    const uint pos = (uint(z) * pc.Hi + uint(y)) * q4 + q;
    [[unroll]] for (uint j = 0u; j < 4u; j++) {
      const uint c = c4 * 4u + j;
      if (c < pc.Ca) t[j] = texelFetch(A, int((n * pc.Ca + c) * plane + pos));
      else if (c < pc.C) t[j] = texelFetch(B, int((n * (pc.C - pc.Ca) + (c - pc.Ca)) * plane + pos));
    }
  }
  const uint xb = obase + pc.pad_w + 4u * q;
  [[unroll]] for (uint m = 0u; m < 4u; m++) imageStore(Out, int(xb + m), vec4(t[0][m], t[1][m], t[2][m], t[3][m]));
}
