#include "snvc/model/vernier_net.hpp"

#include <cmath>

#include "layer_builder.hpp"
#include "snvc/error.hpp"
#include "snvc/model/weights.hpp"
#include "snvc/ops/conv.hpp"
#include "snvc/ops/eltwise.hpp"
#include "snvc/ops/grid_sample.hpp"
#include "snvc/ops/grid_sample_3d.hpp"
#include "snvc/ops/group_norm.hpp"
#include "snvc/ops/pool.hpp"
#include "snvc/ops/transpose.hpp"
#include "snvc/ops/upsample.hpp"

namespace snvc::model {

using ops::Activation;
using ops::ConvParams;
using ops::Residual;
using Id = Graph::Id;

struct VernierNet::Layers : detail::LayerStore {};

const std::map<std::string, LayerCost>& VernierNet::layer_costs() const { return layers_->costs; }

namespace {

using detail::cp;
using detail::deconv;
using detail::Norm;

struct Builder : detail::LayerBuilder {
  const Config& cfg;
  using Packed = detail::LayerBuilder::Packed;

  Id conv(const std::string& label, ConvParams p, Id in, Norm norm, const std::string& wkey, const std::string& nprefix,
          Id residual = -1, Id in2 = -1, const std::string& bias_key = "", const Packed* packed = nullptr) {
    return LayerBuilder::conv(label, p, in, norm, wkey, nprefix, residual, in2, bias_key, packed, cfg.gn_groups);
  }

  Norm trunk_norm() const { return cfg.norm == "gn" ? Norm::kGroup : Norm::kBatch; }

  // ---- HRNet (always BatchNorm) ----
  Id bn_conv(const std::string& key, const std::string& bn, ConvParams p, Id in, Id residual = -1) {
    return conv(key, p, in, Norm::kBatch, key + ".weight", bn, residual);
  }

  Id basic_block(const std::string& pre, int c, Id x) {
    const Id h = bn_conv(pre + "conv1", pre + "bn1.", cp(2, c, c, 3, 1, 1, Activation::kRelu), x);
    return bn_conv(pre + "conv2", pre + "bn2.", cp(2, c, c, 3, 1, 1, Activation::kRelu), h, x);
  }

  // fuse output i of a module: relu(sum_j f_ij(x_j)), f_ii = identity (docs/spec/va_model.md §3.2 fuse rule).
  Id fuse(const std::string& pre, int i, const std::vector<Id>& xs, const std::vector<int>& ch) {
    const int nb = static_cast<int>(xs.size());
    Id acc = xs[static_cast<size_t>(i)];
    int remaining = nb - 1;
    for (int j = 0; j < nb; ++j) {
      if (j == i) continue;
      const bool last = --remaining == 0;
      const Activation act = last ? Activation::kRelu : Activation::kNone;
      const std::string f = pre + "fuse_layers." + std::to_string(i) + "." + std::to_string(j) + ".";
      if (j > i) {
        const Id t = bn_conv(f + "0", f + "1.", cp(2, ch[j], ch[i], 1, 1, 0, Activation::kNone), xs[static_cast<size_t>(j)]);
        const Id sum = g.value(g.shape(acc), f + "up");
        const int factor = 1 << (j - i);
        g.step({t, acc}, {sum}, [this, t, acc, sum, factor, act](vk::Recorder& r) {
          ops::upsample_nearest(ctx, r, g.t(t), g.t(sum), factor, &g.t(acc), act);
        });
        acc = sum;
      } else {
        Id y = xs[static_cast<size_t>(j)];
        for (int k = 0; k < i - j; ++k) {
          const std::string s = f + std::to_string(k) + ".";
          const bool end = k == i - j - 1;
          ConvParams p = cp(2, ch[j], end ? ch[i] : ch[j], 3, 2, 1, end ? act : Activation::kRelu);
          y = bn_conv(s + "0", s + "1.", p, y, end ? acc : -1);
        }
        acc = y;
      }
    }
    return acc;
  }

  // Declares the weights of a fuse output that no one reads (stage 4's last module, outputs 1..3).
  void skip_fuse(const std::string& pre, int i, const std::vector<int>& ch) {
    for (int j = 0; j < static_cast<int>(ch.size()); ++j) {
      if (j == i) continue;
      const std::string f = pre + "fuse_layers." + std::to_string(i) + "." + std::to_string(j) + ".";
      auto skip_bn = [&](const std::string& b, int c) {
        for (const char* n : {"weight", "bias", "running_mean", "running_var"}) wr.skip(b + n, {c});
      };
      if (j > i) {
        wr.skip(f + "0.weight", {ch[i], ch[j], 1, 1});
        skip_bn(f + "1.", ch[i]);
      } else {
        for (int k = 0; k < i - j; ++k) {
          const std::string s = f + std::to_string(k) + ".";
          const int co = k == i - j - 1 ? ch[i] : ch[j];
          wr.skip(s + "0.weight", {co, ch[j], 3, 3});
          skip_bn(s + "1.", co);
        }
      }
    }
  }

  Id hrnet(Id crops) {
    const std::string fn = "feat_net.";
    Id x = bn_conv(fn + "conv1", fn + "bn1.", cp(2, 3, 64, 3, 2, 1, Activation::kRelu), crops);
    x = bn_conv(fn + "conv2", fn + "bn2.", cp(2, 64, 64, 3, 2, 1, Activation::kRelu), x);
    for (int b = 0; b < 4; ++b) {
      const std::string pre = fn + "layer1." + std::to_string(b) + ".";
      const int cin = b == 0 ? 64 : 256;
      const Id res = b == 0 ? bn_conv(pre + "downsample.0", pre + "downsample.1.",
                                      cp(2, 64, 256, 1, 1, 0, Activation::kNone), x)
                            : x;
      Id h = bn_conv(pre + "conv1", pre + "bn1.", cp(2, cin, 64, 1, 1, 0, Activation::kRelu), x);
      h = bn_conv(pre + "conv2", pre + "bn2.", cp(2, 64, 64, 3, 1, 1, Activation::kRelu), h);
      x = bn_conv(pre + "conv3", pre + "bn3.", cp(2, 64, 256, 1, 1, 0, Activation::kRelu), h, res);
    }
    const int w = cfg.hrnet_width;
    std::vector<int> ch{w, 2 * w};
    std::vector<Id> xs{
        bn_conv(fn + "transition1.0.0", fn + "transition1.0.1.", cp(2, 256, w, 3, 1, 1, Activation::kRelu), x),
        bn_conv(fn + "transition1.1.0.0", fn + "transition1.1.0.1.", cp(2, 256, 2 * w, 3, 2, 1, Activation::kRelu), x)};
    for (int stage = 2; stage <= 4; ++stage) {
      if (stage > 2) {
        const int nb = static_cast<int>(ch.size());
        const std::string t = fn + "transition" + std::to_string(stage - 1) + "." + std::to_string(nb) + ".0.";
        xs.push_back(bn_conv(t + "0", t + "1.", cp(2, ch.back(), 2 * ch.back(), 3, 2, 1, Activation::kRelu), xs.back()));
        ch.push_back(2 * ch.back());
      }
      const int modules = cfg.hrnet_modules[static_cast<size_t>(stage - 2)];
      for (int m = 0; m < modules; ++m) {
        const std::string pre = fn + "stage" + std::to_string(stage) + "." + std::to_string(m) + ".";
        for (size_t i = 0; i < xs.size(); ++i)
          for (int b = 0; b < cfg.hrnet_blocks; ++b)
            xs[i] = basic_block(pre + "branches." + std::to_string(i) + "." + std::to_string(b) + ".", ch[i], xs[i]);
        const bool final_module = stage == 4 && m == modules - 1;
        std::vector<Id> fused;
        for (int i = 0; i < static_cast<int>(xs.size()); ++i) {
          if (final_module && i > 0) {
            skip_fuse(pre, i, ch);  // the head reads only branch 0
            continue;
          }
          fused.push_back(fuse(pre, i, xs, ch));
        }
        xs = fused;
      }
    }
    return xs[0];
  }

  // ---- hourglass_downsample_16 (3D) / hourglass2d_downsample_16: 4 stride-2 levels and back ----
  Id hourglass(const std::string& pre, int dims, int c, int inner, Id x, Id outer_residual) {
    const Norm nm = trunk_norm();
    auto down = [&](int k, int ci, int s, Id in) {
      const std::string key = pre + "conv" + std::to_string(k) + ".0";
      return conv(key, cp(dims, ci, inner, 3, s, 1, Activation::kRelu), in, nm, key + ".0.weight", key + ".1.");
    };
    const Id c1 = down(1, c, 2, x), c2 = down(2, inner, 1, c1), c3 = down(3, inner, 2, c2), c4 = down(4, inner, 1, c3);
    const Id c5 = down(5, inner, 2, c4), c6 = down(6, inner, 1, c5), c7 = down(7, inner, 2, c6), c8 = down(8, inner, 1, c7);
    auto up = [&](int k, int co, Id in, Id res) {
      const std::string key = pre + "conv" + std::to_string(k);
      return conv(key, deconv(dims, inner, co), in, nm, key + ".0.weight", key + ".1.", res);
    };
    const Id s9 = up(9, inner, c8, c6), s10 = up(10, inner, s9, c4), s11 = up(11, inner, s10, c2);
    return up(12, c, s11, outer_residual);
  }
};

}  // namespace

VernierNet::VernierNet(vk::Context& ctx, const Config& cfg, const SafeTensors& weights, int batch,
                       const NetOptions& opt)
    : ctx_(ctx), cfg_(cfg), batch_(batch), graph_(ctx), layers_(std::make_unique<Layers>()) {
  WeightReader wr(weights);
  build(wr, opt);
}

VernierNet::VernierNet(vk::Context& ctx, const Config& cfg, uint32_t weight_seed, int batch, const NetOptions& opt)
    : ctx_(ctx), cfg_(cfg), batch_(batch), graph_(ctx), layers_(std::make_unique<Layers>()) {
  WeightReader wr(weight_seed);
  build(wr, opt);
}

void VernierNet::build(WeightReader& wr, const NetOptions& opt) {
  vk::Context& ctx = ctx_;
  const Config& cfg = cfg_;
  const int batch = batch_;
  cfg.validate();
  if (batch < 1) throw Error("VernierNet: batch must be >= 1");
  const int64_t N = batch, S = cfg.crop, P = points();
  const int nh = cfg.grid[0], nw = cfg.grid[1], nl = cfg.grid[2], dim = cfg.dim, w = cfg.hrnet_width;
  if (cfg.sampled()) {
    if (!opt.gv)
      throw Error("VernierNet: V-S weights (model snvc-vs) refine from M's geometric volume: run them in the "
                  "cascade (snvc detect --refine vs), not on image crops");
    const vk::Shape gs = opt.gv->shape();
    if (gs.size() != 5 || gs[0] != 1 || gs[1] != 2 * w)
      throw Error("VernierNet: V-S takes a GV [1, " + std::to_string(2 * w) + ", Z, Y, X], M gives " +
                  vk::shape_str(gs) + " (V-S and M configs do not match)");
    gv_grid_ = vk::Tensor::create(ctx, {N, P, 3}, "gv_grid");
  } else {
    crops_ = vk::Tensor::create(ctx, {2 * N, 3, S, S}, "crops");
    left_grid_ = vk::Tensor::create(ctx, {N, P, 2}, "left_grid");
    right_grid_ = vk::Tensor::create(ctx, {N, P, 2}, "right_grid");
  }
  // Coordinate maps (docs/spec/va_model.md §3.4 step 15): channel 0 = j / (N_w - 1), channel 1 = k / (N_l - 1)
  // on the [L, W] map.
  coord_maps_ = vk::Tensor::create(ctx, {N, 2, nl, nw}, "coord_maps");
  {
    std::vector<float> maps(static_cast<size_t>(N * 2 * nl * nw));
    for (int64_t n = 0; n < N; ++n)
      for (int k = 0; k < nl; ++k)
        for (int j = 0; j < nw; ++j) {
          maps[static_cast<size_t>(((n * 2 + 0) * nl + k) * nw + j)] = static_cast<float>(j) / static_cast<float>(nw - 1);
          maps[static_cast<size_t>(((n * 2 + 1) * nl + k) * nw + j)] = static_cast<float>(k) / static_cast<float>(nl - 1);
        }
    coord_maps_.upload(ctx, maps);
  }
  Graph& g = graph_;
  Builder b{{ctx, g, wr, *layers_, macs_}, cfg_};
  const Norm tn = b.trunk_norm();

  const Id maps = g.external(coord_maps_);
  const vk::Shape vshape{N, 2 * w, nh, nw, nl};
  const int vc = 2 * w;
  auto c3 = [&](const std::string& key, ConvParams p, Id in, Id res = -1, Id in2 = -1,
                const Builder::Packed* pk = nullptr) {
    return b.conv(key, p, in, tn, key + ".0.0.weight", key + ".0.1.", res, in2, "", pk);
  };
  const ConvParams p_vimg = cp(3, vc, dim, 1, 1, 0, Activation::kRelu), p_conv1 = cp(3, vc, dim, 7, 1, 3, Activation::kRelu);
  Id voxel = -1, fimg = -1, v = -1, feat = -1, lgrid = -1, rgrid = -1;
  if (!cfg.sampled()) {
    feat = b.hrnet(g.external(crops_));
    if (g.shape(feat) != vk::Shape{2 * N, w, S / 4, S / 4})
      throw Error("VernierNet: HRNet output has shape " + vk::shape_str(g.shape(feat)));
    lgrid = g.external(left_grid_), rgrid = g.external(right_grid_);
  }
  if (cfg.sampled()) {
    // One trilinear sampling of the frame's GV per proposal (the volume is shared, the grids are not).
    const Id gv = g.external(*opt.gv), grid = g.external(gv_grid_);
    voxel = g.value(vshape, "voxel");
    g.step({gv, grid}, {voxel}, [this, &g, gv, grid, voxel, N](vk::Recorder& r) {
      for (int64_t n = 0; n < N; ++n)
        ops::grid_sample_3d(ctx_, r, g.t(gv), g.t(grid).slice0(n, 1), g.t(voxel).slice0(n, 1), false);
    });
    fimg = c3("vimg_feat", p_vimg, voxel);
    v = c3("conv1", p_conv1, voxel);
  } else if (opt.keep_stages || w % 4 != 0) {
    // The voxel tensor itself (parity tests read it; views of a width not a multiple of 4 need it).
    voxel = g.value(vshape, "voxel");
    g.step({feat, lgrid, rgrid}, {voxel}, [this, &g, feat, lgrid, rgrid, voxel, N, w](vk::Recorder& r) {
      const vk::Tensor& f = g.t(feat);
      ops::grid_sample(ctx_, r, f.slice0(0, N), g.t(lgrid), g.t(voxel), false, 0);
      ops::grid_sample(ctx_, r, f.slice0(N, N), g.t(rgrid), g.t(voxel), false, w);
    });
    fimg = c3("vimg_feat", p_vimg, voxel);
    v = c3("conv1", p_conv1, voxel);
  } else {
    // Both views are sampled straight into the re-laid input that vimg_feat and conv1 share: the 2w-channel voxel
    // is never written in NCDHW (saves its 192 MiB at the paper config, and one pass over it).
    Builder::Packed pk;
    pk.layout = ops::PackedLayout::cover(ops::conv_packed_layout(p_vimg, vshape), ops::conv_packed_layout(p_conv1, vshape));
    pk.in_shape = vshape;
    pk.value = g.value(pk.layout.shape(N), "voxel_packed");
    const ops::PackedLayout L = pk.layout;
    const std::array<int64_t, 3> vox{nh, nw, nl};
    g.step({feat, lgrid, rgrid}, {pk.value}, [this, &g, feat, lgrid, rgrid, pk, L, vox, N](vk::Recorder& r) {
      const vk::Tensor& f = g.t(feat);
      ops::grid_sample_packed(ctx_, r, f.slice0(0, N), f.slice0(N, N), g.t(lgrid), g.t(rgrid), vox, g.t(pk.value), L,
                              false);
    });
    fimg = c3("vimg_feat", p_vimg, -1, -1, -1, &pk);
    v = c3("conv1", p_conv1, -1, -1, -1, &pk);
  }
  ConvParams p2 = cp(3, dim, dim, 5, 1, 2, Activation::kRelu);
  p2.residual = Residual::kAfterAct;  // v = relu(bn(conv(v))) + v
  v = c3("conv2", p2, v, v);
  ConvParams p3 = cp(3, dim, dim, 5, 1, 4, Activation::kRelu, 2);
  p3.residual = Residual::kAfterAct;
  v = c3("conv3", p3, v, v);
  v = b.hourglass("hg_conv3d.", 3, dim, 2 * dim, v, v);  // v = hg(v) + v
  const Id trunk = v;
  Id occ = -1, gated = fimg;  // V-S: no foreground head, conv4 reads vimg_feat ungated
  if (!cfg.sampled()) {
    const Id f1 = b.conv("fg_cls_head.0", cp(3, dim, dim, 3, 1, 1, Activation::kRelu), v, tn,
                         "fg_cls_head.0.0.weight", "fg_cls_head.0.1.");
    occ = b.conv("fg_cls_head.2", cp(3, dim, 1, 3, 1, 1, Activation::kSigmoid), f1, Norm::kNone,
                 "fg_cls_head.2.weight", "");
    gated = g.value(g.shape(fimg), "gated_image_features");
    g.step({fimg, occ}, {gated}, [this, &g, fimg, occ, gated](vk::Recorder& r) {
      ops::mul_channel_broadcast(ctx_, r, g.t(fimg), g.t(occ), g.t(gated));
    });
  }
  const Id u = c3("conv4", cp(3, 2 * dim, dim, 3, 1, 1, Activation::kRelu), v, -1, gated);  // cat(v, gated)
  const Id pooled = g.value(ops::avg_pool_axis_shape(g.shape(u), 2, 4), "pooled");
  g.step({u}, {pooled}, [this, &g, u, pooled](vk::Recorder& r) { ops::avg_pool_axis(ctx_, r, g.t(u), g.t(pooled), 2, 4); });
  // BEV: [N, dim, Nh/4, Nw, Nl] read as [N, dim*Nh/4, Nw, Nl] (channel c*(Nh/4) + h'): the same memory.
  const Id bev = g.alias(pooled, {N, cfg.bev_channels(), nw, nl}, "bev");
  const Id x5 = b.conv("conv5", cp(2, cfg.bev_channels(), 64, 3, 1, 1, Activation::kRelu), bev, tn,
                       "conv5.0.0.weight", "conv5.0.1.");
  const Id hm = b.hourglass("hm1.", 2, 64, 128, x5, -1);
  const Id hmt = g.value(ops::transpose_last2_shape(g.shape(hm)), "hm1_transposed");
  g.step({hm}, {hmt}, [this, &g, hm, hmt](vk::Recorder& r) { ops::transpose_last2(ctx_, r, g.t(hm), g.t(hmt)); });
  const Id ncf = b.conv("hm2", cp(2, 64, cfg.num_parts, 3, 1, 1, Activation::kNone), hmt, Norm::kNone, "hm2.weight", "");
  // Coordinate head on cat(ncf, xmap, zmap).
  const int cw = 2 * cfg.num_parts;
  Id x = ncf;
  Id x2 = maps;
  int cin = cfg.num_parts + 2;
  for (int blk = 0; blk <= cfg.coord_blocks(); ++blk) {
    const std::string pre = "coord_head." + std::to_string(blk) + ".";
    const Id ds = b.conv(pre + "downsample", cp(2, cin, cw, 1, 2, 0, Activation::kNone), x, Norm::kBatch,
                         pre + "downsample.0.weight", pre + "downsample.1.", -1, x2);
    const Id h = b.conv(pre + "conv1", cp(2, cin, cw, 3, 2, 1, Activation::kRelu), x, Norm::kBatch,
                        pre + "conv1.weight", pre + "bn1.", -1, x2);
    x = b.conv(pre + "conv2", cp(2, cw, cw, 3, 1, 1, Activation::kRelu), h, Norm::kBatch, pre + "conv2.weight",
               pre + "bn2.", ds);
    x2 = -1;
    cin = cw;
  }
  const std::string fin = "coord_head." + std::to_string(cfg.coord_blocks() + 1);
  ConvParams pf = cp(2, cw, cw, 1, 1, 0, Activation::kSigmoid);
  pf.kernel = {1, 6, 4};
  const Id head = b.conv(fin, pf, x, Norm::kNone, fin + ".weight", "", -1, -1, fin + ".bias");
  if (g.shape(head) != vk::Shape{N, cw, 1, 1})
    throw Error("VernierNet: coordinate head ends at " + vk::shape_str(g.shape(head)) + ", expected a 1x1 map");
  wr.expect_all_used();

  stages_ = {{"ncf", ncf}, {"coordinates", head}};
  g.pin(ncf);
  g.pin(head);
  if (opt.keep_stages) {
    std::map<std::string, Id> keep{{"feat", feat}, {"voxel", voxel}, {"trunk", trunk}, {"occupancy", occ}};
    for (const auto& [name, id] : keep) {
      if (id < 0) continue;  // V-S has no feat and no occupancy
      stages_[name] = id;    // the V-A voxel is materialised only with keep_stages
      g.pin(id);
    }
  }
  rec_ = std::make_unique<vk::Recorder>(ctx);
  g.build(*rec_);
}

VernierNet::~VernierNet() = default;

void VernierNet::run(std::span<const float> left_crops, std::span<const float> right_crops,
                     std::span<const float> left_grid, std::span<const float> right_grid) {
  if (cfg_.sampled()) throw Error("VernierNet: a V-S network takes M's GV (run_sampled), not crops");
  const int64_t N = batch_;
  crops_.slice0(0, N).upload(ctx_, left_crops);
  crops_.slice0(N, N).upload(ctx_, right_crops);
  left_grid_.upload(ctx_, left_grid);
  right_grid_.upload(ctx_, right_grid);
  rec_->submit_and_wait();
}

void VernierNet::run_sampled(std::span<const float> gv_grid) {
  if (!cfg_.sampled()) throw Error("VernierNet: run_sampled is V-S's input; V-A takes crops and grids (run)");
  gv_grid_.upload(ctx_, gv_grid);
  rec_->submit_and_wait();
}

vk::Shape VernierNet::stage_shape(const std::string& stage) const {
  const int64_t N = batch_;
  if (stage == "coordinates") return {N, cfg_.num_parts, 2};
  if (stage == "feat_left" || stage == "feat_right") {
    auto s = graph_.shape(stages_.at("feat"));
    s[0] = N;
    return s;
  }
  auto it = stages_.find(stage);
  if (it == stages_.end()) throw Error("VernierNet: no stage '" + stage + "' (keep_stages off?)");
  return graph_.shape(it->second);
}

std::vector<float> VernierNet::read(const std::string& stage) const {
  if (stage == "feat_left" || stage == "feat_right") {
    auto it = stages_.find("feat");
    if (it == stages_.end()) throw Error("VernierNet: stage '" + stage + "' needs keep_stages");
    return graph_.t(it->second).slice0(stage == "feat_left" ? 0 : batch_, batch_).download(ctx_);
  }
  auto it = stages_.find(stage);
  if (it == stages_.end()) throw Error("VernierNet: no stage '" + stage + "' (keep_stages off?)");
  return graph_.t(it->second).download(ctx_);
}

}  // namespace snvc::model
