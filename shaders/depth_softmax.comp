#version 450
// Softmax over the depth axis with optional soft-argmax, one pass (all D planes of the box's pixel range in one
// binding): per pixel p of sample n (logits [N, D, H*W], plane stride P):
//   m = max_j x_j;  probs_j = exp(x_j - m) / S,  S = sum_j exp(x_j - m);  depth = sum_j exp(x_j - m) * label_j / S
// with label_j from Lab (LABELS) or j. One pixel per invocation (x), one sample per workgroup row (y); bindings
// start at the box's first pixel (less their skews).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint PROBS = 1;
layout(constant_id = 1) const uint DEPTH = 1;
layout(constant_id = 2) const uint LABELS = 1;
layout(push_constant) uniform PC {
  uint e2, Dc, j0, P;
  uint sl, sd;          // per-sample strides (D*P, P)
  uint kl, kb, kp, kd;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer L;
layout(binding = 1) uniform samplerBuffer Lab;  // aliases L when LABELS == 0
layout(binding = 2, r32f) uniform writeonly imageBuffer Probs;
layout(binding = 3, r32f) uniform writeonly imageBuffer Depth;

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.e2) return;
  const uint n = gl_WorkGroupID.y;
  const uint b = pc.kl + n * pc.sl + p;
  float m = texelFetch(L, int(b)).x;
  for (uint j = 1u; j < pc.Dc; j++) m = max(m, texelFetch(L, int(b + j * pc.P)).x);
  float s = 0.0, t = 0.0;
  for (uint j = 0u; j < pc.Dc; j++) {
    const float e = exp(texelFetch(L, int(b + j * pc.P)).x - m);
    s += e;
    if (DEPTH != 0u) t += e * (LABELS != 0u ? texelFetch(Lab, int(pc.kb + j)).x : float(pc.j0 + j));
  }
  if (PROBS != 0u) {
    const uint o = pc.kp + n * pc.sl + p;
    for (uint j = 0u; j < pc.Dc; j++)
      imageStore(Probs, int(o + j * pc.P), vec4(exp(texelFetch(L, int(b + j * pc.P)).x - m) / s));
  }
  if (DEPTH != 0u) imageStore(Depth, int(pc.kd + n * pc.sd + p), vec4(t / s));
}
