// Hyper-parameters of the main-scale network M (docs/spec/main_scale.md §1, §12), as stored in a weight file's
// safetensors __metadata__ under "snvc_config" (a JSON string; the same keys as tools/snvc_ref/main_config.py):
//   {"model": "snvc-m", "preset": "tiny", "input_hw": [128, 416], "image_scale": 0.333..., "crop_rows": 0,
//    "stem": 16, "stage_widths": [16, 32, 64, 64], "stage_blocks": [1, 2, 2, 1], "spp_kernels": [32, 16, 8, 4],
//    "spp_width": 16, "stereo_hidden": 64, "stereo_width": 16, "sem_hidden": 32, "sem_width": 16,
//    "depth_planes": 64, "depth_interval": 0.5, "depth_min_intervals": 4, "disp_downsample": 4,
//    "grid_x": [-16, 16], "grid_y": [-1, 3], "grid_z": [2, 34], "voxel": [0.5, 0.5, 0.5],
//    "res_dim": 32, "conv3d_dim": 32, "bev_dim": 64, "num_classes": 1, "class_names": ["Car"],
//    "anchor_sizes": [[1.56, 1.6, 3.9]], "anchor_y": [0.825], "num_headings": 4, "norm": "gn", "gn_groups": 32,
//    "align_corners": true, "score_threshold": 0.05, "pre_nms_top": 300, "nms_threshold": 0.6, "max_boxes": 30,
//    "img_mean": [0.485, 0.456, 0.406], "img_std": [0.229, 0.224, 0.225]}
// Every key is required in a file; presets D (DSGN's car model), S (SNVC's 60 m range) and tiny (R-tiny) fill
// them in code. Frames: KITTI rect camera (x right, y down, z forward, metres).
#pragma once
#include <array>
#include <string>
#include <vector>

namespace snvc::model {

struct MainConfig {
  std::string preset;
  std::array<int, 2> input_hw{384, 1248};  // padded network input (rows, cols)
  double image_scale = 1.0;                // the image is resized by this factor before padding
  int crop_rows = 0;                       // keep the bottom crop_rows rows of the scaled image (0 = all)
  int stem = 64;
  std::array<int, 4> stage_widths{32, 64, 128, 192}, stage_blocks{3, 6, 12, 4};
  std::array<int, 4> spp_kernels{64, 32, 16, 8};  // branch1..branch4 (branch1 the largest)
  int spp_width = 32;
  int stereo_hidden = 256, stereo_width = 32;  // lastconv: 3x3 -> hidden +R, 1x1 -> width (F_st)
  int sem_hidden = 64, sem_width = 32;         // rpnconv: 3x3 -> hidden +R, 3x3 -> width +R (F_sem)
  int depth_planes = 192;                      // full-resolution depth planes (labels)
  double depth_interval = 0.2;                 // metres between labels
  int depth_min_intervals = 10;
  int disp_downsample = 4;                     // coarse planes = depth_planes / disp_downsample
  std::array<double, 2> grid_x{-30.4, 30.4}, grid_y{-1.0, 3.0}, grid_z{2.0, 40.4};
  std::array<double, 3> voxel{0.2, 0.2, 0.2};  // (x, y, z) sizes, metres
  int res_dim = 64, conv3d_dim = 64, bev_dim = 128;
  int num_classes = 3;
  std::vector<std::string> class_names{"Pedestrian", "Car", "Cyclist"};
  std::vector<std::array<double, 3>> anchor_sizes{{1.73, 0.6, 0.8}, {1.56, 1.6, 3.9}, {1.73, 0.6, 1.76}};  // h, w, l
  std::vector<double> anchor_y{0.74, 0.825, 0.74};  // anchor geometric-centre y per class
  int num_headings = 4;
  std::string norm = "gn";  // "gn" (GroupNorm, gcd(C, gn_groups) groups) or "bn" (BatchNorm, folded)
  int gn_groups = 32;
  bool align_corners = true;  // of the world-grid samplers (docs/spec/main_scale.md §6)
  double score_threshold = 0.05;
  int pre_nms_top = 300;
  double nms_threshold = 0.6;
  int max_boxes = 30;
  std::array<double, 3> img_mean{0.485, 0.456, 0.406}, img_std{0.229, 0.224, 0.225};

  // Derived sizes.
  int feat_h() const { return input_hw[0] / 4; }
  int feat_w() const { return input_hw[1] / 4; }
  int coarse_planes() const { return depth_planes / disp_downsample; }
  double coarse_depth(int k) const;  // depth of coarse plane k (k = 0 far)
  double depth_label(int j) const;   // depth label of fine plane j (j = 0 far)
  std::array<int, 3> grid_zyx() const;  // world grid (Z, Y, X) voxels
  double voxel_x(int ix) const { return grid_x[0] + voxel[0] * (ix + 0.5); }
  double voxel_y(int iy) const { return grid_y[1] - voxel[1] * (iy + 0.5); }  // index 0 lowest (largest y)
  double voxel_z(int iz) const { return grid_z[1] - voxel[2] * (iz + 0.5); }  // index 0 far
  int spp_concat() const { return stage_widths[1] + stage_widths[2] + stage_widths[3] + 4 * spp_width; }
  int gv_channels() const { return res_dim + 1 + sem_width; }
  int bev_channels() const { return conv3d_dim * grid_zyx()[1] / 4; }
  int norm_groups(int channels) const;  // gcd(channels, gn_groups)

  void validate() const;  // throws snvc::Error naming the broken constraint
  static MainConfig preset_named(const std::string& name);  // "D", "S" or "tiny"
  static MainConfig from_json(const std::string& json, const std::string& where);
  std::string to_json() const;
};

// The model a weight file's config describes: "snvc-va" or "snvc-m" (throws if neither or not JSON).
std::string model_kind(const std::string& config_json, const std::string& where);

}  // namespace snvc::model
