// Hyper-parameters of the Vernier-scale network V-A (docs/spec/va_model.md §1, §3, §6.2), as stored in a weight
// file's safetensors __metadata__ under the key "snvc_config" (a JSON string), and of V-S:
//   {"model": "snvc-va", "preset": "tiny", "crop": 128, "grid": [16, 32, 48],
//    "x_range": [-1.905, 1.905], "y_range": [-1.55, 1.55], "z_range": [-2.865, 2.865],
//    "grid_range": [3.1, 3.81, 5.73], "dim": 16, "hrnet_width": 16, "hrnet_modules": [1, 4, 3],
//    "hrnet_blocks": 4, "norm": "bn", "gn_groups": 32, "num_parts": 9,
//    "img_mean": [0.485, 0.456, 0.406], "img_std": [0.229, 0.224, 0.225]}
// Every key is required in a file; presets fill them in code.
#pragma once
#include <array>
#include <string>

namespace snvc::model {

struct Config {
  // "snvc-va": V-A, the input voxel sampled from HRNet features of the two crops. "snvc-vs": V-S
  // (docs/spec/main_scale.md §14), the same keys and trunk; its input voxel is M's geometric volume GV sampled at the
  // grid points (2 * hrnet_width = GV's channels; crop, hrnet_* and img_* unused), no foreground head.
  std::string model = "snvc-va";
  std::string preset;  // informational ("paper", "tiny", or "custom")
  int crop = 512;                        // square crop side, pixels (both views)
  std::array<int, 3> grid{32, 128, 192}; // N_h, N_w, N_l: voxels along local y (down), x (width), z (length)
  std::array<double, 2> x_range{-1.905, 1.905}, y_range{-1.55, 1.55}, z_range{-2.865, 2.865};  // local RoI, m
  std::array<double, 3> grid_range{3.1, 3.81, 5.73};  // H_r, W_r, L_r of the cuboid projected to place the crops
  int dim = 32;                // 3D trunk width (vimg_feat/conv1..4 outputs); hourglasses run at 2*dim inside
  int hrnet_width = 32;        // HRNet branch widths w, 2w, 4w, 8w; the feature map has w channels at crop/4
  std::array<int, 3> hrnet_modules{1, 4, 3};  // modules in stage 2, 3, 4
  int hrnet_blocks = 4;        // BasicBlocks per branch per module (layer1 always has 4 Bottlenecks, 64 -> 256)
  std::string norm = "bn";     // trunk/hourglass norm: "bn" or "gn" (HRNet and the coordinate head always BN)
  int gn_groups = 32;
  int num_parts = 9;
  std::array<double, 3> img_mean{0.485, 0.456, 0.406}, img_std{0.229, 0.224, 0.225};  // RGB, on 0..1 pixels

  // Derived sizes.
  int feat_size() const { return crop / 4; }          // HRNet output side
  int voxel_channels() const { return 2 * hrnet_width; }  // left ++ right features (V-S: GV's channels)
  bool sampled() const { return model == "snvc-vs"; }     // V-S
  int bev_channels() const { return dim * grid[0] / 4; }  // conv5 input: channel = c * (N_h/4) + h'
  int coord_blocks() const;                                // stride-2 BasicBlocks after block 0
                                                           // (docs/spec/va_model.md §3.4 step 16)

  // Throws snvc::Error saying which constraint a config breaks.
  void validate() const;
  static Config preset_named(const std::string& name);  // "paper" or "tiny"
  static Config from_json(const std::string& json, const std::string& where);
  std::string to_json() const;
};

}  // namespace snvc::model
