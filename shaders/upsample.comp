#version 450
#extension GL_EXT_control_flow_attributes : enable
// Nearest upsampling of NCHW by F = 2^S along H and W, optionally adding a residual and an activation (the HRNet
// fuse: y = act(up(x) + r)):   out[q, y, x] = act(in[q, y >> S, x >> S] (+ r[q, y, x]))
// over one box of (q, y, x) of the output (q = n*C + c, gl_WorkGroupID.y); r1, r2 are the box origin's y, x mod F.
// Each invocation takes 4 consecutive elements of the box's (y, x) plane walked row by row, so that a workgroup
// is busy whatever the row length (one workgroup per row of 32 left 7 of its 8 SIMD rows idle on lavapipe).
// Bindings start at the box origin (the input at its source element), less their skew.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint RES = 0;  // 1: add R
layout(constant_id = 1) const uint ACT = 0;  // 0 none, 1 ReLU, 2 sigmoid
layout(push_constant) uniform PC {
  uint e2, e1;      // box extent along x and y
  uint si0, Wi;     // input strides (H*W, W)
  uint so0, so1;    // output strides (Ho*Wo, Wo); the residual has the output's layout
  uint S, r1, r2;
  uint ki, kr, ko;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform samplerBuffer R;  // aliases In when RES == 0
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint q = gl_WorkGroupID.y;
  const uint i0 = gl_GlobalInvocationID.x * 4u, n = pc.e1 * pc.e2;
  if (i0 >= n) return;
  uint y = i0 / pc.e2, x = i0 - y * pc.e2;  // then carried
  const uint ib = pc.ki + q * pc.si0;
  const uint ob = q * pc.so0;
  [[unroll]] for (uint t = 0u; t < 4u; t++) {
    if (i0 + t >= n) break;
    const uint o = ob + y * pc.so1 + x;
    float v = texelFetch(In, int(ib + ((pc.r1 + y) >> pc.S) * pc.Wi + ((pc.r2 + x) >> pc.S))).x;
    if (RES != 0u) v += texelFetch(R, int(pc.kr + o)).x;
    if (ACT == 1u) v = max(v, 0.0);
    else if (ACT == 2u) v = 1.0 / (1.0 + exp(-v));
    imageStore(Out, int(pc.ko + o), vec4(v));
    if (++x == pc.e2) {
      x = 0u;
      y++;
    }
  }
}
