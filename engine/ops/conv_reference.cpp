// CPU reference for ops/conv: direct loops with double accumulation; a transposed conv is computed by its
// scatter definition out[i*s - p + t*d] += in[i] * w[t], independently of how the device runs it.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"

namespace snvc::ops {

std::vector<float> conv_reference(const ConvParams& p0, const ConvWeights& w, const std::vector<float>& in,
                                  const vk::Shape& in_shape, const std::vector<float>* residual) {
  ConvParams p = p0;
  p.validate();
  if (p.dims == 2) p.kernel[0] = 1, p.stride[0] = 1, p.pad[0] = 0, p.dilation[0] = 1, p.output_padding[0] = 0;
  const int64_t N = in_shape[0], Ci = in_shape[1], Co = p.cout;
  if (Ci != p.cin) throw Error("conv_reference: channel mismatch");
  const auto ei = spatial_extent(in_shape, p.dims);
  const auto eo = p.output_extent(ei);
  const int64_t K[3] = {p.kernel[0], p.kernel[1], p.kernel[2]};
  const int64_t taps = K[0] * K[1] * K[2];
  const int64_t in_plane = ei[0] * ei[1] * ei[2], out_plane = eo[0] * eo[1] * eo[2];
  std::vector<double> acc(static_cast<size_t>(N * Co * out_plane), 0.0);
  for (int64_t n = 0; n < N; ++n)
    for (int64_t co = 0; co < Co; ++co)
      for (int64_t ci = 0; ci < Ci; ++ci)
        for (int64_t t = 0; t < taps; ++t) {
          const int64_t td = t / (K[1] * K[2]), th = (t / K[2]) % K[1], tw = t % K[2];
          const double wv = p.transposed ? w.weight[static_cast<size_t>((ci * Co + co) * taps + t)]
                                         : w.weight[static_cast<size_t>((co * Ci + ci) * taps + t)];
          const float* x = in.data() + (n * Ci + ci) * in_plane;
          double* y = acc.data() + (n * Co + co) * out_plane;
          if (!p.transposed) {
            for (int64_t od = 0; od < eo[0]; ++od) {
              const int64_t id = od * p.stride[0] - p.pad[0] + td * p.dilation[0];
              if (id < 0 || id >= ei[0]) continue;
              for (int64_t oh = 0; oh < eo[1]; ++oh) {
                const int64_t ih = oh * p.stride[1] - p.pad[1] + th * p.dilation[1];
                if (ih < 0 || ih >= ei[1]) continue;
                for (int64_t ow = 0; ow < eo[2]; ++ow) {
                  const int64_t iw = ow * p.stride[2] - p.pad[2] + tw * p.dilation[2];
                  if (iw < 0 || iw >= ei[2]) continue;
                  y[(od * eo[1] + oh) * eo[2] + ow] += wv * x[(id * ei[1] + ih) * ei[2] + iw];
                }
              }
            }
          } else {
            for (int64_t id = 0; id < ei[0]; ++id) {
              const int64_t od = id * p.stride[0] - p.pad[0] + td * p.dilation[0];
              if (od < 0 || od >= eo[0]) continue;
              for (int64_t ih = 0; ih < ei[1]; ++ih) {
                const int64_t oh = ih * p.stride[1] - p.pad[1] + th * p.dilation[1];
                if (oh < 0 || oh >= eo[1]) continue;
                for (int64_t iw = 0; iw < ei[2]; ++iw) {
                  const int64_t ow = iw * p.stride[2] - p.pad[2] + tw * p.dilation[2];
                  if (ow < 0 || ow >= eo[2]) continue;
                  y[(od * eo[1] + oh) * eo[2] + ow] += wv * x[(id * ei[1] + ih) * ei[2] + iw];
                }
              }
            }
          }
        }
  std::vector<float> out(acc.size());
  for (int64_t n = 0; n < N; ++n)
    for (int64_t co = 0; co < Co; ++co) {
      const double scale = w.scale.empty() ? 1.0 : w.scale[co];
      const double bias = w.bias.empty() ? 0.0 : w.bias[co];
      const double shift = w.shift.empty() ? 0.0 : w.shift[co];
      for (int64_t i = 0; i < out_plane; ++i) {
        const size_t idx = static_cast<size_t>((n * Co + co) * out_plane + i);
        double v = (acc[idx] + bias) * scale + shift;
        if (p.residual == Residual::kBeforeAct) v += (*residual)[idx];
        if (p.act == Activation::kRelu) v = v > 0 ? v : 0;
        if (p.act == Activation::kSigmoid) v = 1.0 / (1.0 + std::exp(-v));
        if (p.residual == Residual::kAfterAct) v += (*residual)[idx];
        out[idx] = static_cast<float>(v);
      }
    }
  return out;
}

}  // namespace snvc::ops
