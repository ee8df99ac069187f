#include "snvc/model/main_config.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>

#include "config_json.hpp"
#include "snvc/error.hpp"

namespace snvc::model {

namespace {

void require(bool ok, const std::string& msg) {
  if (!ok) throw Error("main model config: " + msg);
}

// Voxels along an axis: the range must be a whole number of voxels (to 1e-6 of a voxel).
int voxels(const std::array<double, 2>& r, double v, const char* axis) {
  const double n = (r[1] - r[0]) / v;
  require(std::isfinite(n) && n >= 1 && std::abs(n - std::round(n)) < 1e-6,
          std::string("grid_") + axis + " [" + std::to_string(r[0]) + ", " + std::to_string(r[1]) +
              "] is not a whole number of " + std::to_string(v) + " m voxels");
  return static_cast<int>(std::lround(n));
}

}  // namespace

double MainConfig::coarse_depth(int k) const {
  return depth_interval * (disp_downsample * (coarse_planes() - 1 - k + 0.5) + depth_min_intervals);
}

double MainConfig::depth_label(int j) const { return depth_interval * (depth_planes - 1 - j + depth_min_intervals); }

std::array<int, 3> MainConfig::grid_zyx() const {
  return {voxels(grid_z, voxel[2], "z"), voxels(grid_y, voxel[1], "y"), voxels(grid_x, voxel[0], "x")};
}

int MainConfig::norm_groups(int channels) const { return std::gcd(channels, gn_groups); }

void MainConfig::validate() const {
  require(input_hw[0] > 0 && input_hw[1] > 0 && input_hw[0] % 16 == 0 && input_hw[1] % 16 == 0,
          "input_hw must be positive multiples of 16 (stride-4 features, then two stride-2 hourglass levels), got [" +
              std::to_string(input_hw[0]) + ", " + std::to_string(input_hw[1]) + "]");
  require(image_scale > 0 && image_scale <= 1 && std::isfinite(image_scale), "image_scale must be in (0, 1]");
  require(crop_rows >= 0 && crop_rows <= input_hw[0], "crop_rows must be 0..input_hw[0]");
  require(stem > 0 && spp_width > 0 && stereo_hidden > 0 && stereo_width > 0 && sem_hidden > 0 && sem_width > 0,
          "stem, spp_width, stereo_hidden/width and sem_hidden/width must be positive");
  for (int i = 0; i < 4; ++i) {
    require(stage_widths[i] > 0 && stage_blocks[i] > 0, "stage_widths and stage_blocks entries must be positive");
    require(spp_kernels[i] > 0 && spp_kernels[i] <= feat_h() && spp_kernels[i] <= feat_w(),
            "spp_kernels[" + std::to_string(i) + "] = " + std::to_string(spp_kernels[i]) +
                " does not fit the stride-4 feature map " + std::to_string(feat_h()) + " x " + std::to_string(feat_w()));
  }
  require(disp_downsample > 0 && depth_planes % disp_downsample == 0,
          "depth_planes must be a multiple of disp_downsample");
  require(coarse_planes() % 4 == 0, "the coarse plane count (depth_planes / disp_downsample = " +
                                        std::to_string(coarse_planes()) + ") must be divisible by 4 (stereo hourglass)");
  require(depth_interval > 0 && depth_min_intervals >= 0, "depth_interval must be positive, depth_min_intervals >= 0");
  require(coarse_depth(coarse_planes() - 1) > 0, "the nearest coarse plane must have a positive depth");
  for (double v : voxel) require(v > 0 && std::isfinite(v), "voxel sizes must be positive");
  require(grid_x[0] < grid_x[1] && grid_y[0] < grid_y[1] && grid_z[0] < grid_z[1] && grid_z[0] > 0,
          "grid ranges must be increasing intervals, grid_z in front of the camera");
  const auto g = grid_zyx();
  for (int i = 0; i < 3; ++i)
    require(g[i] % 4 == 0, "world grid (Z, Y, X) = (" + std::to_string(g[0]) + ", " + std::to_string(g[1]) + ", " +
                               std::to_string(g[2]) + ") must be divisible by 4 (3D hourglass, height pooling by 4)");
  require(res_dim > 0 && conv3d_dim > 0 && bev_dim > 0, "res_dim, conv3d_dim and bev_dim must be positive");
  require(num_classes > 0 && static_cast<int>(class_names.size()) == num_classes &&
              static_cast<int>(anchor_sizes.size()) == num_classes && static_cast<int>(anchor_y.size()) == num_classes,
          "class_names, anchor_sizes and anchor_y must have num_classes entries");
  for (const auto& s : anchor_sizes) require(s[0] > 0 && s[1] > 0 && s[2] > 0, "anchor sizes must be positive");
  require(num_headings > 0, "num_headings must be positive");
  require(norm == "gn" || norm == "bn", "norm must be \"gn\" or \"bn\", got \"" + norm + "\"");
  require(gn_groups > 0, "gn_groups must be positive");
  require(score_threshold >= 0 && score_threshold < 1, "score_threshold must be in [0, 1)");
  require(pre_nms_top > 0 && max_boxes > 0, "pre_nms_top and max_boxes must be positive");
  require(nms_threshold > 0 && nms_threshold <= 1, "nms_threshold must be in (0, 1]");
  for (double s : img_std) require(s > 0, "img_std entries must be positive");
}

MainConfig MainConfig::preset_named(const std::string& name) {
  MainConfig c;  // the defaults are D
  if (name == "D") {
    c.preset = "D";
  } else if (name == "S") {
    c.preset = "S";
    c.input_hw = {320, 1280};
    c.crop_rows = 320;
    c.depth_planes = 288;
    c.grid_z = {2.0, 59.6};
    c.num_classes = 1;
    c.class_names = {"Car"};
    c.anchor_sizes = {{1.56, 1.6, 3.9}};
    c.anchor_y = {0.825};
  } else if (name == "tiny") {
    c.preset = "tiny";
    c.input_hw = {128, 416};
    c.image_scale = 1.0 / 3.0;
    c.stem = 16;
    c.stage_widths = {16, 32, 64, 64};
    c.stage_blocks = {1, 2, 2, 1};
    c.spp_kernels = {32, 16, 8, 4};
    c.spp_width = 16;
    c.stereo_hidden = 64, c.stereo_width = 16;
    c.sem_hidden = 32, c.sem_width = 16;
    c.depth_planes = 64, c.depth_interval = 0.5, c.depth_min_intervals = 4;
    c.grid_x = {-16.0, 16.0}, c.grid_y = {-1.0, 3.0}, c.grid_z = {2.0, 34.0};
    c.voxel = {0.5, 0.5, 0.5};
    c.res_dim = 32, c.conv3d_dim = 32, c.bev_dim = 64;
    c.num_classes = 1;
    c.class_names = {"Car"};
    c.anchor_sizes = {{1.56, 1.6, 3.9}};
    c.anchor_y = {0.825};
  } else {
    throw Error("unknown main-model preset '" + name + "' (available: D, S, tiny)");
  }
  c.validate();
  return c;
}

MainConfig MainConfig::from_json(const std::string& text, const std::string& where) {
  const nlohmann::json j = detail::parse_config(text, where);
  detail::ConfigReader reader(j, where);
  auto get = [&](const char* key, auto& dst) { reader.get(key, dst); };
  MainConfig c;
  std::string model;
  get("model", model);
  if (model != "snvc-m") throw Error(where + ": model config is for \"" + model + "\", expected \"snvc-m\"");
  get("preset", c.preset);
  get("input_hw", c.input_hw);
  get("image_scale", c.image_scale);
  get("crop_rows", c.crop_rows);
  get("stem", c.stem);
  get("stage_widths", c.stage_widths);
  get("stage_blocks", c.stage_blocks);
  get("spp_kernels", c.spp_kernels);
  get("spp_width", c.spp_width);
  get("stereo_hidden", c.stereo_hidden);
  get("stereo_width", c.stereo_width);
  get("sem_hidden", c.sem_hidden);
  get("sem_width", c.sem_width);
  get("depth_planes", c.depth_planes);
  get("depth_interval", c.depth_interval);
  get("depth_min_intervals", c.depth_min_intervals);
  get("disp_downsample", c.disp_downsample);
  get("grid_x", c.grid_x);
  get("grid_y", c.grid_y);
  get("grid_z", c.grid_z);
  get("voxel", c.voxel);
  get("res_dim", c.res_dim);
  get("conv3d_dim", c.conv3d_dim);
  get("bev_dim", c.bev_dim);
  get("num_classes", c.num_classes);
  get("class_names", c.class_names);
  get("anchor_sizes", c.anchor_sizes);
  get("anchor_y", c.anchor_y);
  get("num_headings", c.num_headings);
  get("norm", c.norm);
  get("gn_groups", c.gn_groups);
  get("align_corners", c.align_corners);
  get("score_threshold", c.score_threshold);
  get("pre_nms_top", c.pre_nms_top);
  get("nms_threshold", c.nms_threshold);
  get("max_boxes", c.max_boxes);
  get("img_mean", c.img_mean);
  get("img_std", c.img_std);
  reader.finish();
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  return c;
}

std::string MainConfig::to_json() const {
  nlohmann::json j{{"model", "snvc-m"},
                   {"preset", preset},
                   {"input_hw", input_hw},
                   {"image_scale", image_scale},
                   {"crop_rows", crop_rows},
                   {"stem", stem},
                   {"stage_widths", stage_widths},
                   {"stage_blocks", stage_blocks},
                   {"spp_kernels", spp_kernels},
                   {"spp_width", spp_width},
                   {"stereo_hidden", stereo_hidden},
                   {"stereo_width", stereo_width},
                   {"sem_hidden", sem_hidden},
                   {"sem_width", sem_width},
                   {"depth_planes", depth_planes},
                   {"depth_interval", depth_interval},
                   {"depth_min_intervals", depth_min_intervals},
                   {"disp_downsample", disp_downsample},
                   {"grid_x", grid_x},
                   {"grid_y", grid_y},
                   {"grid_z", grid_z},
                   {"voxel", voxel},
                   {"res_dim", res_dim},
                   {"conv3d_dim", conv3d_dim},
                   {"bev_dim", bev_dim},
                   {"num_classes", num_classes},
                   {"class_names", class_names},
                   {"anchor_sizes", anchor_sizes},
                   {"anchor_y", anchor_y},
                   {"num_headings", num_headings},
                   {"norm", norm},
                   {"gn_groups", gn_groups},
                   {"align_corners", align_corners},
                   {"score_threshold", score_threshold},
                   {"pre_nms_top", pre_nms_top},
                   {"nms_threshold", nms_threshold},
                   {"max_boxes", max_boxes},
                   {"img_mean", img_mean},
                   {"img_std", img_std}};
  return j.dump();
}

std::string model_kind(const std::string& config_json, const std::string& where) {
  const nlohmann::json j = detail::parse_config(config_json, where);
  if (!j.is_object() || !j.contains("model") || !j.at("model").is_string())
    throw Error(where + ": model config lacks a \"model\" string");
  const std::string m = j.at("model").get<std::string>();
  if (m != "snvc-va" && m != "snvc-vs" && m != "snvc-m")
    throw Error(where + ": unknown model \"" + m + "\" (expected \"snvc-va\", \"snvc-vs\" or \"snvc-m\")");
  return m;
}

}  // namespace snvc::model
