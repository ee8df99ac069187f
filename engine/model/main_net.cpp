#include "snvc/model/main_net.hpp"

#include <cmath>

#include "layer_builder.hpp"
#include "snvc/error.hpp"
#include "snvc/model/weights.hpp"
#include "snvc/ops/bev_pool.hpp"
#include "snvc/ops/depth_softmax.hpp"
#include "snvc/ops/eltwise.hpp"
#include "snvc/ops/grid_sample.hpp"
#include "snvc/ops/grid_sample_3d.hpp"
#include "snvc/ops/plane_sweep.hpp"
#include "snvc/ops/pool.hpp"
#include "snvc/ops/resize.hpp"

namespace snvc::model {

using detail::cp;
using detail::deconv;
using detail::Norm;
using ops::Activation;
using ops::ConvParams;
using ops::Residual;
using Id = Graph::Id;

struct MainNet::Layers : detail::LayerStore {};

const std::map<std::string, LayerCost>& MainNet::layer_costs() const { return layers_->costs; }

MainGeometry main_geometry(const MainConfig& cfg, const Eigen::Matrix<double, 3, 4>& P2, double fub) {
  if (!(fub > 0) || !std::isfinite(fub))
    throw Error("main model geometry: f_u * baseline must be positive, got " + std::to_string(fub));
  MainGeometry g;
  const int kc = cfg.coarse_planes();
  for (int k = 0; k < kc; ++k) g.shifts.push_back(static_cast<float>(fub / (4.0 * cfg.coarse_depth(k))));
  const auto zyx = cfg.grid_zyx();
  const double wm = cfg.input_hw[1] - 1.0, hm = cfg.input_hw[0] - 1.0;
  const size_t P = static_cast<size_t>(zyx[0]) * zyx[1] * zyx[2];
  g.grid3.resize(P * 3);
  g.grid2.resize(P * 2);
  size_t p = 0;
  for (int iz = 0; iz < zyx[0]; ++iz)
    for (int iy = 0; iy < zyx[1]; ++iy)
      for (int ix = 0; ix < zyx[2]; ++ix, ++p) {
        const double X = cfg.voxel_x(ix), Y = cfg.voxel_y(iy), Z = cfg.voxel_z(iz);
        const Eigen::Vector3d q = P2 * Eigen::Vector4d(X, Y, Z, 1.0);
        const double nu = 2 * (q[0] / q[2]) / wm - 1, nv = 2 * (q[1] / q[2]) / hm - 1;
        const double nd = 2 * (Z - cfg.grid_z[1]) / (cfg.grid_z[0] - cfg.grid_z[1]) - 1;
        const bool valid = q[2] > 0 && std::abs(nu) <= 1 && std::abs(nv) <= 1 && std::abs(nd) <= 1;
        const float u = valid ? static_cast<float>(nu) : -2.0f, v = valid ? static_cast<float>(nv) : -2.0f;
        g.grid3[p * 3] = u, g.grid3[p * 3 + 1] = v, g.grid3[p * 3 + 2] = valid ? static_cast<float>(nd) : -2.0f;
        g.grid2[p * 2] = u, g.grid2[p * 2 + 1] = v;
      }
  return g;
}

namespace {

struct Builder : detail::LayerBuilder {
  const MainConfig& cfg;

  Norm norm() const { return cfg.norm == "gn" ? Norm::kGroup : Norm::kBatch; }

  // convbn (+ReLU) with DSGN's keys: conv `key`.0.weight... given as the conv key and the norm prefix.
  Id cbn(const std::string& conv_key, const std::string& norm_prefix, ConvParams p, Id in, Id residual = -1,
         Id in2 = -1) {
    return conv(conv_key, p, in, norm(), conv_key + ".weight", norm_prefix, residual, in2, "", nullptr,
                cfg.norm_groups(p.cout));
  }

  // PSMNet BasicBlock: convbn +R, convbn, + shortcut (1x1 conv + norm when the stride or width changes), no ReLU.
  Id basic_block(const std::string& pre, int ci, int co, int stride, int dil, Id x) {
    const int pad = dil;
    Id shortcut = x;
    if (stride != 1 || ci != co)
      shortcut = cbn(pre + "downsample.0", pre + "downsample.1.", cp(2, ci, co, 1, stride, 0, Activation::kNone), x);
    const Id h = cbn(pre + "conv1.0.0", pre + "conv1.0.1.", cp(2, ci, co, 3, stride, pad, Activation::kRelu, dil), x);
    return cbn(pre + "conv2.0", pre + "conv2.1.", cp(2, co, co, 3, 1, pad, Activation::kNone, dil), h, shortcut);
  }

  // DSGN hourglass (docs/spec/main_scale.md §5), 2D or 3D: returns norm(deconv(post)) (+ outer residual when given).
  Id hourglass(const std::string& pre, int dims, int c, Id x, Id outer_residual) {
    const int c2 = 2 * c;
    const Id a = cbn(pre + "conv1.0.0", pre + "conv1.0.1.", cp(dims, c, c2, 3, 2, 1, Activation::kRelu), x);
    const Id pre_ = cbn(pre + "conv2.0", pre + "conv2.1.", cp(dims, c2, c2, 3, 1, 1, Activation::kRelu), a);
    Id b = cbn(pre + "conv3.0.0", pre + "conv3.0.1.", cp(dims, c2, c2, 3, 2, 1, Activation::kRelu), pre_);
    b = cbn(pre + "conv4.0.0", pre + "conv4.0.1.", cp(dims, c2, c2, 3, 1, 1, Activation::kRelu), b);
    ConvParams p5 = deconv(dims, c2, c2);
    p5.act = Activation::kRelu;  // post = relu(norm(deconv(b)) + pre)
    const Id post = cbn(pre + "conv5.0", pre + "conv5.1.", p5, b, pre_);
    return cbn(pre + "conv6.0", pre + "conv6.1.", deconv(dims, c2, c), post, outer_residual);
  }
};

}  // namespace

MainNet::MainNet(vk::Context& ctx, const MainConfig& cfg, const SafeTensors& weights, int batch,
                 const MainNetOptions& opt)
    : ctx_(ctx), cfg_(cfg), batch_(batch), graph_(ctx), layers_(std::make_unique<Layers>()) {
  WeightReader wr(weights);
  build(wr, opt);
}

MainNet::MainNet(vk::Context& ctx, const MainConfig& cfg, uint32_t weight_seed, int batch, const MainNetOptions& opt)
    : ctx_(ctx), cfg_(cfg), batch_(batch), graph_(ctx), layers_(std::make_unique<Layers>()) {
  WeightReader wr(weight_seed);
  build(wr, opt);
}

MainNet::~MainNet() = default;

void MainNet::build(WeightReader& wr, const MainNetOptions& opt) {
  const MainConfig& cfg = cfg_;
  cfg.validate();
  if (batch_ < 1) throw Error("MainNet: batch must be >= 1");
  const int64_t N = batch_, H = cfg.input_hw[0], W = cfg.input_hw[1], fh = cfg.feat_h(), fw = cfg.feat_w();
  const int kc = cfg.coarse_planes(), dp = cfg.depth_planes;
  const auto zyx = cfg.grid_zyx();
  const int64_t Z = zyx[0], Y = zyx[1], X = zyx[2], P = Z * Y * X;
  images_ = vk::Tensor::create(ctx_, {2 * N, 3, H, W}, "images");
  shifts_ = vk::Tensor::create(ctx_, {N, kc}, "plane_shifts");
  grid3_ = vk::Tensor::create(ctx_, {N, P, 3}, "world_grid3");
  grid2_ = vk::Tensor::create(ctx_, {N, P, 2}, "world_grid2");
  {
    std::vector<float> labels(static_cast<size_t>(dp));
    for (int j = 0; j < dp; ++j) labels[static_cast<size_t>(j)] = static_cast<float>(cfg.depth_label(j));
    depth_labels_ = vk::Tensor::create(ctx_, {dp}, "depth_labels");
    depth_labels_.upload(ctx_, labels);
  }
  Graph& g = graph_;
  Builder b{{ctx_, g, wr, *layers_, macs_}, cfg};
  const std::string fe = "feature_extraction.";

  // ---- 2D backbone on the 2N images ----
  const Id images = g.external(images_);
  Id x = b.cbn(fe + "firstconv.0.0", fe + "firstconv.0.1.", cp(2, 3, cfg.stem, 3, 2, 1, Activation::kRelu), images);
  x = b.cbn(fe + "firstconv.2.0", fe + "firstconv.2.1.", cp(2, cfg.stem, cfg.stem, 3, 1, 1, Activation::kRelu), x);
  x = b.cbn(fe + "firstconv.4.0", fe + "firstconv.4.1.", cp(2, cfg.stem, cfg.stem, 3, 1, 1, Activation::kRelu), x);
  std::array<Id, 4> layer_out{};
  int ci = cfg.stem;
  for (int l = 0; l < 4; ++l) {
    const int co = cfg.stage_widths[static_cast<size_t>(l)];
    const int stride = l == 1 ? 2 : 1, dil = l == 3 ? 2 : 1;
    for (int blk = 0; blk < cfg.stage_blocks[static_cast<size_t>(l)]; ++blk) {
      const std::string pre = fe + "layer" + std::to_string(l + 1) + "." + std::to_string(blk) + ".";
      x = b.basic_block(pre, blk == 0 ? ci : co, co, blk == 0 ? stride : 1, dil, x);
    }
    ci = co;
    layer_out[static_cast<size_t>(l)] = x;
  }
  if (g.shape(x) != vk::Shape{2 * N, cfg.stage_widths[3], fh, fw})
    throw Error("MainNet: backbone output has shape " + vk::shape_str(g.shape(x)));
  // SPP: concat [layer2, layer3, layer4, branch4, branch3, branch2, branch1].
  const int cat_c = cfg.spp_concat();
  const Id concat = g.value({2 * N, cat_c, fh, fw}, "spp_concat");
  std::vector<std::pair<Id, int64_t>> parts;
  int64_t c0 = 0;
  for (int l = 1; l < 4; ++l) {
    parts.push_back({layer_out[static_cast<size_t>(l)], c0});
    c0 += cfg.stage_widths[static_cast<size_t>(l)];
  }
  for (int br = 4; br >= 1; --br) {
    const int k = cfg.spp_kernels[static_cast<size_t>(br - 1)];
    const std::string key = fe + "branch" + std::to_string(br) + ".1.";
    const Id pooled = g.value(ops::avg_pool2d_shape(g.shape(x), k), key + "pool");
    g.step({x}, {pooled}, [this, &g, x, pooled, k](vk::Recorder& r) { ops::avg_pool2d(ctx_, r, g.t(x), g.t(pooled), k); });
    const Id conv = b.cbn(key + "0", key + "1.", cp(2, cfg.stage_widths[3], cfg.spp_width, 1, 1, 0, Activation::kRelu),
                          pooled);
    const Id up = g.value({2 * N, cfg.spp_width, fh, fw}, key + "resized");
    g.step({conv}, {up}, [this, &g, conv, up](vk::Recorder& r) { ops::resize_linear(ctx_, r, g.t(conv), g.t(up), true); });
    parts.push_back({up, c0});
    c0 += cfg.spp_width;
  }
  for (const auto& [id, off] : parts)
    g.step({id}, {concat}, [this, &g, id = id, off = off, concat](vk::Recorder& r) {
      ops::copy_into_channels(ctx_, r, g.t(id), g.t(concat), off);
    });
  Id fst = b.cbn(fe + "lastconv.0.0", fe + "lastconv.0.1.", cp(2, cat_c, cfg.stereo_hidden, 3, 1, 1, Activation::kRelu),
                 concat);
  fst = b.conv(fe + "lastconv.2", cp(2, cfg.stereo_hidden, cfg.stereo_width, 1, 1, 0, Activation::kNone), fst,
               Norm::kNone, fe + "lastconv.2.weight", "");
  const Id concat_left = g.slice0(concat, 0, N, "spp_concat_left");
  Id fsem = b.cbn(fe + "rpnconv.0.0", fe + "rpnconv.0.1.", cp(2, cat_c, cfg.sem_hidden, 3, 1, 1, Activation::kRelu),
                  concat_left);
  fsem = b.cbn(fe + "rpnconv.2.0", fe + "rpnconv.2.1.",
               cp(2, cfg.sem_hidden, cfg.sem_width, 3, 1, 1, Activation::kRelu), fsem);
  const Id fst_left = g.slice0(fst, 0, N, "feat_stereo_left"), fst_right = g.slice0(fst, N, N, "feat_stereo_right");

  // ---- plane sweep, stereo aggregation, cost ----
  const Id shifts = g.external(shifts_);
  const Id psv0 = g.value({N, 2 * cfg.stereo_width, kc, fh, fw}, "psv0");
  g.step({fst_left, fst_right, shifts}, {psv0}, [this, &g, fst_left, fst_right, shifts, psv0](vk::Recorder& r) {
    ops::plane_sweep(ctx_, r, g.t(fst_left), g.t(fst_right), g.t(shifts), g.t(psv0));
  });
  const int rd = cfg.res_dim;
  Id d0 = b.cbn("dres0.0.0", "dres0.0.1.", cp(3, 2 * cfg.stereo_width, rd, 3, 1, 1, Activation::kRelu), psv0);
  d0 = b.cbn("dres0.2.0", "dres0.2.1.", cp(3, rd, rd, 3, 1, 1, Activation::kRelu), d0);
  Id a = b.cbn("dres1.0.0", "dres1.0.1.", cp(3, rd, rd, 3, 1, 1, Activation::kRelu), d0);
  a = b.cbn("dres1.2.0", "dres1.2.1.", cp(3, rd, rd, 3, 1, 1, Activation::kNone), a, d0);
  const Id psv = b.hourglass("dres2.", 3, rd, a, a);
  Id cl = b.cbn("classif1.0.0", "classif1.0.1.", cp(3, rd, rd, 3, 1, 1, Activation::kRelu), psv);
  const Id cost = b.conv("classif1.2", cp(3, rd, 1, 3, 1, 1, Activation::kNone), cl, Norm::kNone, "classif1.2.weight", "");

  // ---- depth head: U = trilinear upsample of the cost, P = softmax over depth ----
  const Id up = g.value({N, 1, dp, H, W}, "cost_upsampled");
  g.step({cost}, {up}, [this, &g, cost, up](vk::Recorder& r) { ops::resize_linear(ctx_, r, g.t(cost), g.t(up), true); });
  const Id prob = g.value({N, dp, H, W}, "depth_prob");
  const Id depth = opt.depth_map || opt.keep_stages ? g.value({N, H, W}, "depth") : -1;
  const Id labels = g.external(depth_labels_);
  {
    std::vector<Id> writes{prob};
    if (depth >= 0) writes.push_back(depth);
    g.step({up, labels}, writes, [this, &g, up, prob, depth, labels](vk::Recorder& r) {
      const vk::Tensor* dt = depth >= 0 ? &g.t(depth) : nullptr;
      ops::depth_softmax(ctx_, r, g.t(up), &g.t(prob), dt, &g.t(labels));
    });
  }

  // ---- world volume: GV_raw = [S_psv, S_cost | S_img * p] ----
  const Id grid3 = g.external(grid3_), grid2 = g.external(grid2_);
  const Id gv_a = g.value({N, rd + 1, Z, Y, X}, "gv_stereo");
  g.step({psv, cost, grid3}, {gv_a}, [this, &g, psv, cost, grid3, gv_a, rd](vk::Recorder& r) {
    ops::grid_sample_3d(ctx_, r, g.t(psv), g.t(grid3), g.t(gv_a), cfg_.align_corners, 0);
    ops::grid_sample_3d(ctx_, r, g.t(cost), g.t(grid3), g.t(gv_a), cfg_.align_corners, rd);
  });
  const Id pvox = g.value({N, 1, Z, Y, X}, "voxel_depth_prob");
  const Id prob5 = g.alias(prob, {N, 1, dp, H, W}, "depth_prob_5d");
  g.step({prob5, grid3}, {pvox}, [this, &g, prob5, grid3, pvox](vk::Recorder& r) {
    ops::grid_sample_3d(ctx_, r, g.t(prob5), g.t(grid3), g.t(pvox), cfg_.align_corners, 0);
  });
  const Id simg = g.value({N, cfg.sem_width, Z, Y, X}, "gv_image");
  g.step({fsem, grid2}, {simg}, [this, &g, fsem, grid2, simg](vk::Recorder& r) {
    ops::grid_sample(ctx_, r, g.t(fsem), g.t(grid2), g.t(simg), cfg_.align_corners, 0);
  });
  const Id simg_gated = g.value(g.shape(simg), "gv_image_gated");
  g.step({simg, pvox}, {simg_gated}, [this, &g, simg, pvox, simg_gated](vk::Recorder& r) {
    ops::mul_channel_broadcast(ctx_, r, g.t(simg), g.t(pvox), g.t(simg_gated));
  });
  const int c3d = cfg.conv3d_dim;
  const Id gv0 = b.cbn("rpn3d_conv.0.0", "rpn3d_conv.0.1.", cp(3, cfg.gv_channels(), c3d, 3, 1, 1, Activation::kRelu),
                       gv_a, -1, simg_gated);
  const Id gv = b.hourglass("hg_rpn3d_conv.", 3, c3d, gv0, gv0);

  // ---- BEV ----
  const Id bev0 = g.value(ops::bev_pool_shape(g.shape(gv), 4), "bev_pooled");
  g.step({gv}, {bev0}, [this, &g, gv, bev0](vk::Recorder& r) { ops::bev_pool(ctx_, r, g.t(gv), g.t(bev0), 4); });
  const int bd = cfg.bev_dim;
  const Id b1 = b.cbn("rpn3d_conv2.0.0", "rpn3d_conv2.0.1.", cp(2, cfg.bev_channels(), bd, 3, 1, 1, Activation::kRelu),
                      bev0);
  const Id bev = b.hourglass("rpn3d_conv3.", 2, bd, b1, -1);
  Id cls = b.cbn("rpn3d_cls_convs.0.0", "rpn3d_cls_convs.0.1.", cp(2, bd, bd, 3, 1, 1, Activation::kRelu), bev);
  cls = b.cbn("rpn3d_cls_convs2.0.0", "rpn3d_cls_convs2.0.1.", cp(2, bd, bd, 3, 1, 1, Activation::kRelu), cls);
  Id box = b.cbn("rpn3d_bbox_convs.0.0", "rpn3d_bbox_convs.0.1.", cp(2, bd, bd, 3, 1, 1, Activation::kRelu), bev);
  box = b.cbn("rpn3d_bbox_convs2.0.0", "rpn3d_bbox_convs2.0.1.", cp(2, bd, bd, 3, 1, 1, Activation::kRelu), box);
  const int A = cfg.num_headings, K = cfg.num_classes;
  const Id out_cls = b.conv("bbox_cls", cp(2, bd, A * K, 3, 1, 1, Activation::kNone), cls, Norm::kNone, "bbox_cls.weight",
                            "", -1, -1, "bbox_cls.bias");
  const Id out_reg = b.conv("bbox_reg", cp(2, bd, K * (6 + A), 3, 1, 1, Activation::kNone), box, Norm::kNone,
                            "bbox_reg.weight", "", -1, -1, "bbox_reg.bias");
  // Centerness is trained but not used at inference (docs/spec/main_scale.md §9): checked, not run.
  wr.skip("bbox_centerness.weight", {A, bd, 3, 3});
  wr.skip("bbox_centerness.bias", {A});
  wr.expect_all_used();

  stages_ = {{"bbox_cls", out_cls}, {"bbox_reg", out_reg}};
  if (depth >= 0) stages_["depth"] = depth;
  if (opt.keep_gv) stages_["gv"] = gv;
  if (opt.keep_stages) {
    stages_["feat_stereo_left"] = fst_left;
    stages_["feat_stereo_right"] = fst_right;
    stages_["feat_sem"] = fsem;
    stages_["psv0"] = psv0;
    stages_["cost"] = cost;
    stages_["depth_prob"] = prob;
    stages_["gv_stereo"] = gv_a;
    stages_["gv_image_gated"] = simg_gated;
    stages_["gv"] = gv;
    stages_["bev"] = bev;
  }
  for (const auto& [name, id] : stages_) g.pin(id);
  rec_ = std::make_unique<vk::Recorder>(ctx_);
  g.build(*rec_);
}

void MainNet::run(std::span<const float> left, std::span<const float> right, const std::vector<MainGeometry>& geometry) {
  const int64_t N = batch_;
  if (static_cast<int64_t>(geometry.size()) != N)
    throw Error("MainNet::run: " + std::to_string(geometry.size()) + " geometries for a batch of " + std::to_string(N));
  images_.slice0(0, N).upload(ctx_, left);
  images_.slice0(N, N).upload(ctx_, right);
  std::vector<float> shifts, g3, g2;
  for (const auto& geo : geometry) {
    shifts.insert(shifts.end(), geo.shifts.begin(), geo.shifts.end());
    g3.insert(g3.end(), geo.grid3.begin(), geo.grid3.end());
    g2.insert(g2.end(), geo.grid2.begin(), geo.grid2.end());
  }
  shifts_.upload(ctx_, shifts);
  grid3_.upload(ctx_, g3);
  grid2_.upload(ctx_, g2);
  rec_->submit_and_wait();
}

std::vector<std::string> MainNet::stages() const {
  std::vector<std::string> s;
  for (const auto& [name, id] : stages_) s.push_back(name);
  return s;
}

vk::Shape MainNet::stage_shape(const std::string& stage) const {
  auto it = stages_.find(stage);
  if (it == stages_.end()) throw Error("MainNet: no stage '" + stage + "' (keep_stages / depth_map off?)");
  return graph_.shape(it->second);
}

const vk::Tensor& MainNet::tensor(const std::string& stage) const {
  auto it = stages_.find(stage);
  if (it == stages_.end()) throw Error("MainNet: no stage '" + stage + "' (keep_stages / keep_gv off?)");
  return graph_.t(it->second);
}

std::vector<float> MainNet::read(const std::string& stage) const {
  auto it = stages_.find(stage);
  if (it == stages_.end()) throw Error("MainNet: no stage '" + stage + "' (keep_stages / depth_map off?)");
  return graph_.t(it->second).download(ctx_);
}

}  // namespace snvc::model
