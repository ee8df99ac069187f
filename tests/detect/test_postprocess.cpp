// detect/postprocess (M's anchor decoding, rotated BEV NMS, the max-boxes cut, KITTI fields) on hand-built head
// outputs whose decoded boxes are computed by hand from docs/spec/main_scale.md §8-§9.
#include <gtest/gtest.h>

#include <cmath>

#include "snvc/detect/postprocess.hpp"

using namespace snvc;

namespace {

struct Heads {
  model::MainConfig cfg;
  int64_t Z, X, A, K;
  std::vector<float> cls, reg;
  explicit Heads(model::MainConfig c) : cfg(std::move(c)) {
    const auto g = cfg.grid_zyx();
    Z = g[0], X = g[2], A = cfg.num_headings, K = cfg.num_classes;
    cls.assign(static_cast<size_t>(A * K * Z * X), -10.0f);  // sigmoid(-10) = 4.5e-5: below any threshold
    reg.assign(static_cast<size_t>(K * (6 + A) * Z * X), 0.0f);
  }
  void set_score(int i, int j, int a, int c, float logit) { cls[static_cast<size_t>(((a * K + c) * Z + i) * X + j)] = logit; }
  void set_reg(int i, int j, int c, int t, float v) { reg[static_cast<size_t>(((c * (6 + A) + t) * Z + i) * X + j)] = v; }
};

model::MainConfig two_classes() {
  model::MainConfig c = model::MainConfig::preset_named("tiny");
  c.num_classes = 2;
  c.class_names = {"Car", "Van"};
  c.anchor_sizes = {{1.56, 1.6, 3.9}, {2.0, 1.8, 5.0}};
  c.anchor_y = {0.825, 0.9};
  c.validate();
  return c;
}

}  // namespace

TEST(DetectDecode, OneAnchorByHand) {
  Heads h(model::MainConfig::preset_named("tiny"));  // grid x [-16, 16], z [2, 34], 0.5 m cells: Z = X = 64
  h.set_score(10, 20, 1, 0, 2.0f);
  h.set_reg(10, 20, 0, 0, 0.1f);                          // dx
  h.set_reg(10, 20, 0, 1, -0.2f);                         // dy
  h.set_reg(10, 20, 0, 2, 0.3f);                          // dz
  h.set_reg(10, 20, 0, 3, static_cast<float>(std::log(1.1)));  // dh
  h.set_reg(10, 20, 0, 5, static_cast<float>(std::log(0.9)));  // dl
  h.set_reg(10, 20, 0, 6 + 1, static_cast<float>(std::atanh(0.5)));  // heading 1's residual: tanh = 0.5
  const auto c = detect::decode_candidates(h.cfg, h.cls.data(), h.reg.data());
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c[0].score, 1 / (1 + std::exp(-2.0)), 1e-7);
  EXPECT_EQ(c[0].index, ((10 * 64 + 20) * 4 + 1) * 1 + 0);
  EXPECT_NEAR(c[0].x, -16 + 0.5 * 20.5 + 0.1, 1e-6);  // column 20's centre + dx
  EXPECT_NEAR(c[0].z, 34 - 0.5 * 10.5 + 0.3, 1e-6);   // row 10's centre (rows run far to near) + dz
  EXPECT_NEAR(c[0].h, 1.56 * 1.1, 1e-6);
  EXPECT_NEAR(c[0].w, 1.6, 1e-6);
  EXPECT_NEAR(c[0].l, 3.9 * 0.9, 1e-6);
  EXPECT_NEAR(c[0].y, 0.825 - 0.2 + 1.56 * 1.1 / 2, 1e-6);  // geometric centre + h/2 = KITTI bottom
  EXPECT_NEAR(c[0].ry, M_PI / 2 + M_PI / 4 * 0.5, 1e-6);
}

TEST(DetectDecode, HeadingWrapsAndThresholds) {
  Heads h(model::MainConfig::preset_named("tiny"));
  h.set_score(3, 4, 3, 0, 0.0f);  // heading 3 = 3 pi / 2, residual +pi/4 * tanh(1) -> wraps below -pi/2
  h.set_reg(3, 4, 0, 6 + 3, 1.0f);
  const float at_threshold = static_cast<float>(std::log(0.05 / 0.95));
  h.set_score(5, 5, 0, 0, at_threshold - 1e-4f);  // just below 0.05: not a candidate
  const auto c = detect::decode_candidates(h.cfg, h.cls.data(), h.reg.data());
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c[0].ry, 3 * M_PI / 2 + M_PI / 4 * std::tanh(1.0) - 2 * M_PI, 1e-6);
}

TEST(DetectDecode, PreNmsTopKeepsTheHighestWithStableTies) {
  model::MainConfig cfg = model::MainConfig::preset_named("tiny");
  cfg.pre_nms_top = 3;
  Heads h(cfg);
  h.set_score(0, 0, 0, 0, 1.0f);
  h.set_score(0, 1, 0, 0, 3.0f);
  h.set_score(0, 2, 0, 0, 2.0f);
  h.set_score(0, 3, 0, 0, 2.0f);  // ties with (0, 2): the lower flat index wins the last place
  const auto c = detect::decode_candidates(h.cfg, h.cls.data(), h.reg.data());
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].index, 1 * 4);
  EXPECT_EQ(c[1].index, 2 * 4);
  EXPECT_EQ(c[2].index, 3 * 4);
}

TEST(DetectNms, SuppressesOverlapsOfOneClassOnly) {
  auto box = [](int cls, double score, double x, double z, double ry) {
    detect::Candidate c;
    c.cls = cls, c.score = score, c.h = 1.5, c.w = 1.6, c.l = 3.9, c.x = x, c.y = 1.6, c.z = z, c.ry = ry;
    return c;
  };
  // (a, b): same footprint shifted 0.2 m along the length: IoU = 3.7 / 4.1 = 0.90 > 0.6 -> b suppressed.
  // (a, c): shifted 2 m: IoU = 1.9 / 5.9 = 0.32 -> kept. d: b's place but class 1 -> kept.
  std::vector<detect::Candidate> v{box(0, 0.7, 0.2, 20, 0), box(0, 0.9, 0, 20, 0), box(0, 0.5, 2, 20, 0),
                                   box(1, 0.6, 0.2, 20, 0)};
  const auto kept = detect::rotated_nms(v, 0.6);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[0], 1u);  // the highest score first
  EXPECT_EQ(kept[1], 3u);
  EXPECT_EQ(kept[2], 2u);
  // Rotating the suppressed box by 90 degrees about its centre: overlap 1.6 x 1.6 of union 2 * 6.24 - 2.56 =
  // 9.92 -> IoU 0.258 < 0.6: both kept.
  std::vector<detect::Candidate> r{box(0, 0.9, 0, 20, 0), box(0, 0.8, 0, 20, M_PI / 2)};
  EXPECT_EQ(detect::rotated_nms(r, 0.6).size(), 2u);
  EXPECT_EQ(detect::rotated_nms(r, 0.25).size(), 1u);
}

TEST(DetectPostprocess, MaxBoxesCutKeepsTies) {
  model::MainConfig cfg = two_classes();
  cfg.max_boxes = 3;
  Heads h(cfg);
  // Five well separated boxes (columns 10 m apart); logits 4, 3, 2, 2, 1 -> the 3rd-highest score is tied.
  const float logits[5] = {4, 3, 2, 2, 1};
  for (int n = 0; n < 5; ++n) h.set_score(30, 4 + 12 * n, 0, n % 2, logits[n]);
  Eigen::Matrix<double, 3, 4> P2;
  P2 << 700, 0, 600, 0, 0, 700, 180, 0, 0, 0, 1, 0;
  const auto out = detect::postprocess(h.cfg, h.cls.data(), h.reg.data(), P2, 1242, 375);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].type, "Car");
  EXPECT_EQ(out[1].type, "Van");
  EXPECT_NEAR(*out[0].score, 1 / (1 + std::exp(-4.0)), 1e-7);
  for (const auto& o : out) EXPECT_GE(*o.score, 1 / (1 + std::exp(-2.0)) - 1e-9);
}

TEST(DetectPostprocess, KittiFieldsByHand) {
  Heads h(model::MainConfig::preset_named("tiny"));
  h.set_score(40, 32, 0, 0, 1.0f);  // heading 0 (ry = 0): length along camera x
  Eigen::Matrix<double, 3, 4> P2;
  P2 << 700, 0, 600, 0, 0, 700, 180, 0, 0, 0, 1, 0;
  const auto out = detect::postprocess(h.cfg, h.cls.data(), h.reg.data(), P2, 1242, 375);
  ASSERT_EQ(out.size(), 1u);
  const auto& o = out[0];
  const double x = -16 + 0.5 * 32.5, z = 34 - 0.5 * 40.5, y = 0.825 + 1.56 / 2;
  EXPECT_NEAR(o.x, x, 1e-9);
  EXPECT_NEAR(o.z, z, 1e-9);
  EXPECT_NEAR(o.y, y, 1e-9);
  EXPECT_NEAR(o.ry, 0, 1e-12);
  EXPECT_NEAR(o.alpha, -std::atan2(x, z), 1e-9);
  EXPECT_EQ(o.truncated, -1);
  // ry = 0: corners at x +- l/2, z +- w/2; the image box spans the nearest face (z - w/2) horizontally from the
  // extremes: u = 700 X / Z + 600 is smallest for the left end at the near depth when X < 0 (far depth when X > 0),
  // likewise the right end and v = 700 Y / Z + 180 for the top (y - h, here just below the camera: y - h > 0, so
  // its smallest v is at the far depth) and the bottom (y, near).
  const double zn = z - 0.8, zf = z + 0.8, xl = x - 1.95, xr = x + 1.95, yt = y - 1.56;
  EXPECT_NEAR(o.box2d[0], 700 * xl / (xl < 0 ? zn : zf) + 600, 1e-6);
  EXPECT_NEAR(o.box2d[2], 700 * xr / (xr > 0 ? zn : zf) + 600, 1e-6);
  EXPECT_NEAR(o.box2d[1], 700 * yt / (yt > 0 ? zf : zn) + 180, 1e-6);
  EXPECT_NEAR(o.box2d[3], 700 * y / zn + 180, 1e-6);
}

#include "snvc/detect/cascade_policy.hpp"
#include "snvc/error.hpp"

TEST(DetectBudget, ParsesThePolicies) {
  using K = detect::RefineBudget::Kind;
  EXPECT_EQ(detect::RefineBudget::parse("all").kind, K::kAll);
  const auto b = detect::RefineBudget::parse("beyond:30");
  EXPECT_EQ(b.kind, K::kBeyond);
  EXPECT_EQ(b.value, 30);
  EXPECT_EQ(detect::RefineBudget::parse("top:5").str(), "top 5");
  EXPECT_EQ(detect::RefineBudget::parse("time:2000").str(), "2000 ms per frame");
  for (const char* text : {"all", "beyond:30", "beyond:12.345678901234567", "top:5", "time:2000"})
    EXPECT_EQ(detect::RefineBudget::parse(detect::RefineBudget::parse(text).spec()).spec(),
              detect::RefineBudget::parse(text).spec());  // spec() reads back
  EXPECT_EQ(detect::RefineBudget::parse("beyond:12.345678901234567").spec(), "beyond:12.345678901234567");
  for (const char* bad : {"", "top", "top:0", "top:1.5", "time:0", "beyond:-1", "beyond:x", "some:3"})
    EXPECT_THROW(detect::RefineBudget::parse(bad), Error) << bad;
}
