// One synthetic KITTI frame (render, labels, LiDAR) and whole datasets in the KITTI object layout:
//   DIR/training/{image_2,image_3,label_2,calib,velodyne}/NNNNNN.{png,png,txt,txt,bin}
//   (+ depth_2/NNNNNN.png with FrameOptions::depth: the left view's depth, KITTI depth convention)
//   DIR/ImageSets/{train,val,trainval}.txt, DIR/synth_info.txt
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "render.hpp"
#include "scene.hpp"
#include "snvc/kitti/label.hpp"

namespace snvc::synth {

struct FrameOptions {
  int supersample = 2;  // antialiasing: samples per pixel along each axis (1..4)
  bool lidar = true;
  bool right = true;
  bool depth = false;  // write depth_2/ (the left view's rendered depth)
};

// Visibility of one car in the left image, counted at pixel centres (1 sample per pixel).
struct CarVisibility {
  int car = -1;
  long total_px = 0;    // pixels of the car rendered alone on a canvas 3x the image (for truncation)
  long inside_px = 0;   // of those, inside the image
  long visible_px = 0;  // pixels of the car in the full left image (not hidden by anything)
  double truncation = 0, visible_fraction = 0;
  std::array<double, 4> box{};  // projected 3D box, clipped to the image
  bool labelled = false;        // written to the label file (as Car or DontCare)
  bool dont_care = false;
};

struct Frame {
  Scene scene;
  RenderOutput left, right;
  std::vector<kitti::Object> labels;
  std::vector<int> label_car;  // per label: the index into scene.cars of the car it is (a track id in sequences)
  std::vector<CarVisibility> vis;
  std::vector<float> velo;  // x y z r
  bool has_lidar = false;   // velo was cast (it may be empty: nothing in range)
};

// Occlusion level from the visible fraction of the in-image part: 0 (>= 95 %), 1 (>= 60 %), 2 (>= 20 %), 3.
int occlusion_level(double visible_fraction);
// Constants of the DontCare rule: too small (2D box height), too few visible pixels or too hidden.
constexpr double kMinBoxHeight = 15.0;
constexpr long kMinVisiblePx = 40;
constexpr double kMinVisibleFraction = 0.08;

// Bounding box of the projection of a 3D box (clipped at the camera's near plane), then clipped to the image;
// returns false when nothing of it is in front of the camera.
bool project_box(const Eigen::Matrix<double, 3, 4>& P, const std::vector<Eigen::Vector3d>& corners, int W,
                 int H, std::array<double, 4>& box, bool clip_to_image = true);

Frame generate_frame(uint64_t seed, int frame, const FrameOptions& opt = {});
// The same for a given scene (a sequence's frame).
Frame render_frame(Scene scene, const FrameOptions& opt = {});

// Writes one frame under DIR/training/ (directories must exist). png_level: 0..9. With `depth`, also
// depth_2/NNNNNN.png: 16-bit, value = round(rect-camera z in metres * 256), 0 where the render has no single
// surface (sky, object boundaries inside the pixel) -- KITTI's depth-map convention.
void write_frame(const std::string& training_dir, int frame, const Frame& f, int png_level = 6, bool depth = false);
// A frame's images and LiDAR at the given paths (written atomically); an empty path, an image not rendered or LiDAR
// not cast skips that file.
void write_frame_files(const Frame& f, const std::string& left, const std::string& right, const std::string& velo,
                       int png_level);
// The left view's depth in that encoding.
cv::Mat depth_png(const cv::Mat& depth);

// Train / val ids for N frames: a seeded shuffle, round(N * val_fraction) of them in val; both sorted.
void split_ids(int frames, uint64_t seed, double val_fraction, std::vector<int>& train,
               std::vector<int>& val);

struct DatasetOptions {
  std::string out;
  int frames = 0;
  uint64_t seed = 0;
  double val_fraction = 0.5;
  int jobs = 1;
  bool force = false;
  int png_level = 6;
  FrameOptions frame;
  std::string command_line;  // recorded in synth_info.txt
};

// Runs work(i) for every i in [0, total) on `jobs` threads (the calling one included), then after(i) under a lock
// shared by all jobs. The first exception stops the jobs not yet started and is rethrown as snvc::Error, prefixed
// with name(i) and ": ".
void parallel_jobs(int total, int jobs, const std::function<void(int)>& work, const std::function<void(int)>& after,
                   const std::function<std::string(int)>& name);

// Generates the dataset; progress(done, total) is called after each frame (from one thread at a time).
void generate_dataset(const DatasetOptions& opt, const std::function<void(int, int)>& progress);

}  // namespace snvc::synth
