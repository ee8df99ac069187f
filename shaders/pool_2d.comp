#version 450
// AvgPool2d, kernel = stride = K, no padding (floor mode), over NCHW seen as [Q, H, W]:
//   out[q, y, x] = (sum_{i, j < K} in[q, y*K + i, x*K + j]) / K^2
// One invocation per output of a box of (q, y, x), flat index (q*e1 + y)*e2 + x; bindings start at the box
// origin's output and its window's first input (less their skews). Each window row is summed on its own
// before it is added to the total (keeps the fp32 rounding of K^2 = 4096-term sums small).
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint e1, e2;     // box extent along y and x
  uint n;          // outputs in the box
  uint si0, si1;   // input strides per plane and per output row (H*W, K*W)
  uint so0, so1;   // output strides (Ho*Wo, Wo)
  uint W, K;
  uint ki, ko;     // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1, r32f) uniform writeonly imageBuffer Out;

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.n) return;
  const uint plane = pc.e1 * pc.e2;
  const uint q = i / plane, r = i - q * plane, y = r / pc.e2, x = r - y * pc.e2;
  uint ib = pc.ki + q * pc.si0 + y * pc.si1 + x * pc.K;
  float s = 0.0;
  for (uint a = 0u; a < pc.K; a++, ib += pc.W) {
    float row = 0.0;
    for (uint b = 0u; b < pc.K; b++) row += texelFetch(In, int(ib + b)).x;
    s += row;
  }
  imageStore(Out, int(pc.ko + q * pc.so0 + y * pc.so1 + x), vec4(s / float(pc.K * pc.K)));
}
