#version 450
#extension GL_EXT_control_flow_attributes : enable
// GroupNorm pass 3 of 3: y = act((x - mean[q]) * a[q] + beta[q]) with plane q = n*C + c's entries from pass 2.
// Box: planes (gz) x elements [0, e2) of each plane; bindings start at the box origin (less their skew).
// 4 elements per invocation, 64 apart.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ACT = 0;  // 0 none, 1 ReLU
layout(push_constant) uniform PC {
  uint e2;          // elements per plane in this box
  uint S;           // plane stride (spatial elements per channel)
  uint kx, kt, ko;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer X;
layout(binding = 1) uniform samplerBuffer Table;
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint q = gl_WorkGroupID.z;
  const float a = texelFetch(Table, int(pc.kt + q * 3u)).x, mean = texelFetch(Table, int(pc.kt + q * 3u + 1u)).x;
  const float b = texelFetch(Table, int(pc.kt + q * 3u + 2u)).x;
  const uint base = q * pc.S;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint i = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (i < pc.e2) {
      float v = (texelFetch(X, int(pc.kx + base + i)).x - mean) * a + b;
      if (ACT == 1u) v = max(v, 0.0);
      imageStore(Out, int(pc.ko + base + i), vec4(v));
    }
  }
}
