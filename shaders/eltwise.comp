#version 450
#extension GL_EXT_control_flow_attributes : enable
// Element-wise ops over one box of a 3-level index space (i0, i1, i2) = (gz, gy, x):
//   Out[o(i)] = act(A[a(i)] op B[b(i)]),  a(i) = i0*sa0 + i1*sa1 + i2 (same for b, o with their strides)
// OP 0: a + b; OP 1: a * b (b strides 0 along the broadcast axis: the foreground gate); OP 2: a (copy; with ACT
// this is ReLU / sigmoid, with output strides it is one input of a channel concat).
// Each binding starts at the box origin (less its skew: views begin on 16-byte boundaries).
// Each invocation handles 4 elements of i2, 64 apart, so that neighbouring lanes touch neighbouring elements.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint OP = 0;
layout(constant_id = 1) const uint ACT = 0;  // 0 none, 1 ReLU, 2 sigmoid
layout(push_constant) uniform PC {
  uint e2;                     // extent of the box along i2
  uint sa0, sa1, sb0, sb1, so0, so1;
  uint ka, kb, ko;             // skews
} pc;
layout(binding = 0) uniform samplerBuffer A;
layout(binding = 1) uniform samplerBuffer B;  // unused (aliases A) when OP == 2
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint i1 = gl_WorkGroupID.y, i0 = gl_WorkGroupID.z;
  const uint a0 = pc.ka + i0 * pc.sa0 + i1 * pc.sa1;
  const uint b0 = pc.kb + i0 * pc.sb0 + i1 * pc.sb1;
  const uint o0 = pc.ko + i0 * pc.so0 + i1 * pc.so1;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint i2 = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (i2 < pc.e2) {
      float v = texelFetch(A, int(a0 + i2)).x;
      if (OP == 0u) v += texelFetch(B, int(b0 + i2)).x;
      else if (OP == 1u) v *= texelFetch(B, int(b0 + i2)).x;
      if (ACT == 1u) v = max(v, 0.0);
      else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
      imageStore(Out, int(o0 + i2), vec4(v));
    }
  }
}
