#version 450
#extension GL_EXT_control_flow_attributes : enable
// Transpose of the last two axes: [Q, H, W] -> [Q, W, H],  out[q, w, h] = in[q, h, w],
// over one box of (q, w, h) = (gz, gy, x) of the output; bindings start at the box origin (the input at its
// source element), less their skew. Lanes run along h: contiguous writes, reads W apart.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint e2;          // box extent along h
  uint si0, Wi;     // input strides (H*W, W)
  uint so0, so1;    // output strides (W*H, H)
  uint ki, ko;      // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint w = gl_WorkGroupID.y, q = gl_WorkGroupID.z;
  const uint ib = pc.ki + q * pc.si0 + w;
  const uint ob = pc.ko + q * pc.so0 + w * pc.so1;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint h = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (h < pc.e2) imageStore(Out, int(ob + h), texelFetch(In, int(ib + h * pc.Wi)));
  }
}
