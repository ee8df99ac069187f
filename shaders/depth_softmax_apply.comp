#version 450
// Depth softmax over plane chunks, apply pass: with the final (M, S, T) per pixel from depth_softmax_stats,
//   probs_j = exp(x_j - M) / S for the Dc planes j0.. of one chunk (PROBS), depth = T / S (DEPTH).
// Bindings start at the box's first pixel of plane j0 (less their skews); State at the box's first pixel.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint PROBS = 1;
layout(constant_id = 1) const uint DEPTH = 1;
layout(push_constant) uniform PC {
  uint e2, Dc, j0, P;
  uint sl, sd;          // per-sample strides (D*P, P)
  uint kl, kb, kp, kd;  // skews (kb unused)
} pc;
layout(binding = 0) uniform samplerBuffer L;
layout(binding = 1) uniform samplerBuffer State;  // RGBA32F
layout(binding = 2, r32f) uniform writeonly imageBuffer Probs;
layout(binding = 3, r32f) uniform writeonly imageBuffer Depth;

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.e2) return;
  const uint n = gl_WorkGroupID.y;
  const vec4 st = texelFetch(State, int(n * pc.sd + p));
  if (PROBS != 0u) {
    const uint b = pc.kl + n * pc.sl + p, o = pc.kp + n * pc.sl + p;
    for (uint j = 0u; j < pc.Dc; j++)
      imageStore(Probs, int(o + j * pc.P), vec4(exp(texelFetch(L, int(b + j * pc.P)).x - st.x) / st.y));
  }
  if (DEPTH != 0u) imageStore(Depth, int(pc.kd + n * pc.sd + p), vec4(st.z / st.y));
}
