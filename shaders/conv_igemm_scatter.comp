#version 450
// Second half of a conv_igemm slab whose sample is too large for one output binding (engine/ops/conv.cpp):
// the slab was computed into a compact scratch S[c][i] (channel c of the slab, i over its np_rest elements;
// values before the residual and the activation), and this copies channels [c0, c0 + groups.y) into the NCDHW
// output with the rest of the epilogue: y = act(s [+ r]) [+ r].
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint RESIDUAL = 0;  // 0 none, 1 added before the activation, 2 after
layout(constant_id = 1) const uint ACT = 0;       // 0 none, 1 ReLU, 2 sigmoid
layout(push_constant) uniform PC {
  uint np_rest;   // elements per channel in the slab
  uint plane;     // elements per channel of the output (its channel stride)
  uint s_skew;    // elements before channel c0's first element in S
  uint o_skew;    // elements before the first written element in Out and in Res (same spans)
  uint r_skew;
} pc;
layout(binding = 0) uniform samplerBuffer S;    // R32F scratch, channels [c0, ...) of the slab
layout(binding = 1) uniform samplerBuffer Res;  // R32F residual at the output's positions (dummy without one)
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.np_rest) return;
  const uint c = gl_GlobalInvocationID.y;
  float v = texelFetch(S, int(c * pc.np_rest + i + pc.s_skew)).x;
  const uint o = c * pc.plane + i;
  if (RESIDUAL == 1u) v += texelFetch(Res, int(o + pc.r_skew)).x;
  if (ACT == 1u) v = max(v, 0.0);
  else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
  if (RESIDUAL == 2u) v += texelFetch(Res, int(o + pc.r_skew)).x;
  imageStore(Out, int(o + pc.o_skew), vec4(v));
}
