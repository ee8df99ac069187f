// Shared by the network builders (V-A, M): the layer objects a recorded network keeps alive, and one helper that
// adds "conv -> norm -> (+ residual) -> activation" to a Graph, fused into one conv when the norm is a BatchNorm
// (folded at load) or absent, else conv, GroupNorm (+ReLU) and an add. Internal to engine/model.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "snvc/model/graph.hpp"
#include "snvc/model/weights.hpp"
#include "snvc/ops/conv.hpp"
#include "snvc/ops/eltwise.hpp"
#include "snvc/ops/group_norm.hpp"

namespace snvc::model::detail {

using ops::Activation;
using ops::ConvParams;
using ops::Residual;
using Id = Graph::Id;

enum class Norm { kBatch, kGroup, kNone };

inline ConvParams cp(int dims, int ci, int co, int k, int s, int pad, Activation act, int dil = 1) {
  ConvParams p;
  p.dims = dims, p.cin = ci, p.cout = co;
  p.kernel = {k, k, k}, p.stride = {s, s, s}, p.pad = {pad, pad, pad}, p.dilation = {dil, dil, dil};
  p.act = act;
  return p;
}

// Transposed conv k3 s2 p1 op1 (output exactly twice the input), bias-free.
inline ConvParams deconv(int dims, int ci, int co) {
  ConvParams p = cp(dims, ci, co, 3, 2, 1, Activation::kNone);
  p.transposed = true;
  p.output_padding = {1, 1, 1};
  return p;
}

struct LayerStore {
  std::vector<std::unique_ptr<ops::Conv>> convs;
  std::vector<std::unique_ptr<ops::GroupNorm>> norms;
  std::map<std::string, LayerCost> costs;  // per conv label
};

inline std::string conv_shape_text(const ConvParams& p, const vk::Shape& in) {
  const auto e = ops::spatial_extent(in, p.dims);
  std::string s = std::string(p.transposed ? "deconv" : "conv") + std::to_string(p.dims) + "d ";
  for (int i = 3 - p.dims; i < 3; ++i) s += std::to_string(p.kernel[i]) + (i < 2 ? "x" : "");
  s += " s" + std::to_string(p.stride[2]) + " " + std::to_string(p.cin) + "->" + std::to_string(p.cout) + " on ";
  for (int i = 3 - p.dims; i < 3; ++i) s += std::to_string(e[i]) + (i < 2 ? "x" : "");
  return s + " (x" + std::to_string(in[0]) + ")";
}

struct LayerBuilder {
  vk::Context& ctx;
  Graph& g;
  WeightReader& wr;
  LayerStore& store;
  double& macs;

  // conv -> norm -> (+ residual before/after the activation) -> activation, as one fused conv when the norm is a
  // BatchNorm (folded) or none, else conv, GroupNorm (+ReLU) and an add.
  // An input already re-laid for the conv (PackedLayout), e.g. written by grid_sample_packed.
  struct Packed {
    Id value = -1;
    ops::PackedLayout layout;
    vk::Shape in_shape;
  };

  Id conv(const std::string& label, ConvParams p, Id in, Norm norm, const std::string& wkey, const std::string& nprefix,
          Id residual = -1, Id in2 = -1, const std::string& bias_key = "", const Packed* packed = nullptr, int gn_groups = 32) {
    p.residual = residual < 0 ? Residual::kNone : (p.residual == Residual::kNone ? Residual::kBeforeAct : p.residual);
    p.algo = ops::conv_algo_from_env();
    vk::Shape ishape = packed ? packed->in_shape : g.shape(in);
    if (in2 >= 0) ishape[1] += g.shape(in2)[1];
    const ConvParams final_p = p;
    ConvParams run_p = p;
    if (norm == Norm::kGroup) run_p.act = Activation::kNone, run_p.residual = Residual::kNone;
    ops::ConvWeights w = norm == Norm::kBatch ? wr.conv_bn(wkey, nprefix, run_p) : wr.conv_plain(wkey, run_p, bias_key);
    store.convs.push_back(std::make_unique<ops::Conv>(ctx, run_p, w, label));
    const ops::Conv* c = store.convs.back().get();
    const double m = ops::conv_macs(run_p, ishape);
    macs += m;
    LayerCost& cost = store.costs[label];
    cost.macs += m;
    cost.shape = conv_shape_text(run_p, ishape);
    const vk::Shape oshape = c->output_shape(ishape);
    const Id out = g.value(oshape, label);
    const bool fused_res = norm != Norm::kGroup && residual >= 0;
    if (packed) {
      std::vector<Id> reads{packed->value};
      if (fused_res) reads.push_back(residual);
      const Packed pk = *packed;
      g.step(reads, {out}, [this, c, pk, out, fused_res, residual](vk::Recorder& r) {
        c->record_packed(r, g.t(pk.value), pk.layout, pk.in_shape, g.t(out), fused_res ? &g.t(residual) : nullptr);
      });
    } else {
      // Two steps, so that the inputs can die once re-laid and the output need not coexist with them.
      const Id scratch = g.value(c->scratch_shape(ishape), label + ".packed_input");
      std::vector<Id> reads{in};
      if (in2 >= 0) reads.push_back(in2);
      g.step(reads, {scratch}, [this, c, in, in2, scratch](vk::Recorder& r) {
        c->pack(r, g.t(in), in2 >= 0 ? &g.t(in2) : nullptr, g.t(scratch));
      });
      std::vector<Id> reads2{scratch};
      if (fused_res) reads2.push_back(residual);
      const ops::PackedLayout L = c->packed_layout(ishape);
      g.step(reads2, {out}, [this, c, L, ishape, out, fused_res, residual, scratch](vk::Recorder& r) {
        c->record_packed(r, g.t(scratch), L, ishape, g.t(out), fused_res ? &g.t(residual) : nullptr);
      });
    }
    if (norm != Norm::kGroup) return out;
    // GroupNorm path.
    auto [gamma, beta] = wr.norm_affine(nprefix, p.cout);
    ops::GroupNormParams gp;
    gp.channels = p.cout;
    gp.groups = gn_groups;
    gp.act = final_p.residual == Residual::kBeforeAct ? Activation::kNone : final_p.act;
    store.norms.push_back(std::make_unique<ops::GroupNorm>(ctx, gp, gamma, beta, label + ".gn"));
    const ops::GroupNorm* gn = store.norms.back().get();
    g.step({out}, {out}, [this, gn, out](vk::Recorder& r) { gn->record(r, g.t(out), g.t(out)); });
    if (residual < 0) return out;
    const Id sum = g.value(oshape, label + ".sum");
    const Activation act = final_p.residual == Residual::kBeforeAct ? final_p.act : Activation::kNone;
    g.step({out, residual}, {sum}, [this, out, residual, sum, act](vk::Recorder& r) {
      ops::add(ctx, r, g.t(out), g.t(residual), g.t(sum), act);
    });
    return sum;
  }
};

}  // namespace snvc::model::detail
