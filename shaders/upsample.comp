#version 450
#extension GL_EXT_control_flow_attributes : enable
// Nearest upsampling of NCHW by F = 2^S along H and W, optionally adding a residual and an activation (the HRNet
// fuse: y = act(up(x) + r)):   out[q, y, x] = act(in[q, y >> S, x >> S] (+ r[q, y, x]))
// over one box of (q, y, x) = (gz, gy, x) of the output (q = n*C + c); r1, r2 are the box origin's y, x mod F.
// Bindings start at the box origin (the input at its source element), less their skew.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint RES = 0;  // 1: add R
layout(constant_id = 1) const uint ACT = 0;  // 0 none, 1 ReLU, 2 sigmoid
layout(push_constant) uniform PC {
  uint e2;          // box extent along x
  uint si0, Wi;     // input strides (H*W, W)
  uint so0, so1;    // output strides (Ho*Wo, Wo); the residual has the output's layout
  uint S, r1, r2;
  uint ki, kr, ko;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform samplerBuffer R;  // aliases In when RES == 0
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint y = gl_WorkGroupID.y, q = gl_WorkGroupID.z;
  const uint ib = pc.ki + q * pc.si0 + ((pc.r1 + y) >> pc.S) * pc.Wi;
  const uint ob = q * pc.so0 + y * pc.so1;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint x = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (x < pc.e2) {
      float v = texelFetch(In, int(ib + ((pc.r2 + x) >> pc.S))).x;
      if (RES != 0u) v += texelFetch(R, int(pc.kr + ob + x)).x;
      if (ACT == 1u) v = max(v, 0.0);
      else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
      imageStore(Out, int(pc.ko + ob + x), vec4(v));
    }
  }
}
