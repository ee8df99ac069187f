#version 450
#extension GL_EXT_control_flow_attributes : enable
// Average pooling along one axis, kernel = stride = K, no padding: the tensor seen as [outer, A, inner],
//   out[o, a, i] = (sum_{t < K} in[o, a*K + t, i]) / K
// over one box of (o, a, i) = (gz, gy, x); bindings start at the box origin (less their skew). 4 elements of i
// per invocation, 64 apart.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint e2;           // box extent along i
  uint si0, si1;     // input strides per o and per output row a (A*inner, K*inner)
  uint so0, so1;     // output strides (Ao*inner, inner)
  uint inner;        // input stride of one tap
  uint K;
  uint ki, ko;       // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint a = gl_WorkGroupID.y, o = gl_WorkGroupID.z;
  const uint ib = pc.ki + o * pc.si0 + a * pc.si1;
  const uint ob = pc.ko + o * pc.so0 + a * pc.so1;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint i = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (i < pc.e2) {
      float s = 0.0;
      for (uint t = 0u; t < pc.K; t++) s += texelFetch(In, int(ib + t * pc.inner + i)).x;
      imageStore(Out, int(ob + i), vec4(s / float(pc.K)));
    }
  }
}
