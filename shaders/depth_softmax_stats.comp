#version 450
// Depth softmax over plane chunks, statistics pass (an online softmax): for the Dc planes j0.. of one chunk,
// per pixel p of sample n, update the running (M, S, T) = (max, sum_j exp(x_j - M), sum_j exp(x_j - M) * label_j)
// held in State (RGBA32F, one texel per pixel; FIRST: start it):
//   M' = max(M, max_chunk x);  S' = S * exp(M - M') + sum_chunk exp(x_j - M');  T' likewise with labels (DEPTH).
// Bindings start at the box's first pixel of plane j0 (less their skews); State at the box's first pixel.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint FIRST = 1;
layout(constant_id = 1) const uint LABELS = 1;
layout(constant_id = 2) const uint DEPTH = 1;
layout(push_constant) uniform PC {
  uint e2, Dc, j0, P;
  uint sl, sd;          // per-sample strides (D*P, P)
  uint kl, kb, kp, kd;  // skews (kp, kd unused)
} pc;
layout(binding = 0) uniform samplerBuffer L;
layout(binding = 1) uniform samplerBuffer Lab;  // aliases L when LABELS == 0
layout(binding = 2, rgba32f) uniform restrict imageBuffer State;

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.e2) return;
  const uint n = gl_WorkGroupID.y;
  const uint b = pc.kl + n * pc.sl + p;
  const int si = int(n * pc.sd + p);
  float m = texelFetch(L, int(b)).x;
  for (uint j = 1u; j < pc.Dc; j++) m = max(m, texelFetch(L, int(b + j * pc.P)).x);
  float s = 0.0, t = 0.0;
  if (FIRST == 0u) {
    const vec4 st = imageLoad(State, si);
    m = max(m, st.x);
    const float f = exp(st.x - m);
    s = st.y * f;
    t = st.z * f;
  }
  for (uint j = 0u; j < pc.Dc; j++) {
    const float e = exp(texelFetch(L, int(b + j * pc.P)).x - m);
    s += e;
    if (DEPTH != 0u) t += e * (LABELS != 0u ? texelFetch(Lab, int(pc.kb + j)).x : float(pc.j0 + j));
  }
  imageStore(State, si, vec4(m, s, t, 0.0));
}
