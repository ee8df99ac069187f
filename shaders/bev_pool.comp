#version 450
// Height pooling into BEV channels (include/snvc/ops/bev_pool.hpp) over one box (q, z, x) = (gz, gy, x) of
// (n*C + c, Z, X): for every y' < Yp, out[q, y', z, x] = mean_t in[q, z, y'*K + t, x].
// Bindings start at the box origin less their skew.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint e2;              // box extent along x
  uint Yp, K;           // pooled height, window
  uint si0, si1, si2;   // input strides of q, z, y (x is 1)
  uint so0, so1, so2;   // output strides of q, y', z (x is 1)
  uint ki, ko;          // skews
  float inv_k;
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint x = gl_GlobalInvocationID.x, z = gl_WorkGroupID.y, q = gl_WorkGroupID.z;
  if (x >= pc.e2) return;
  const uint ib = pc.ki + q * pc.si0 + z * pc.si1 + x;
  const uint ob = pc.ko + q * pc.so0 + z * pc.so2 + x;
  for (uint yp = 0u; yp < pc.Yp; yp++) {
    float s = 0.0;
    for (uint t = 0u; t < pc.K; t++) s += texelFetch(In, int(ib + (yp * pc.K + t) * pc.si2)).x;
    imageStore(Out, int(ob + yp * pc.so1), vec4(s * pc.inv_k));
  }
}
