// Z-buffer rasterizer and shading of a Scene. Pixel centres are at integer coordinates (KITTI / OpenCV).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "scene.hpp"

namespace snvc::synth {

struct Camera {
  Eigen::Matrix<double, 3, 4> P;  // projection onto this canvas
  int width = 0, height = 0;
  Eigen::Matrix3d Minv;    // inverse of P's left 3x3
  Eigen::Vector3d centre;  // camera centre, camera-0 frame
};

// Camera for projection matrix P of a W x H image, rendered at `ss` x supersampling, on a canvas that extends
// the image by `margin_x` / `margin_y` image pixels on every side (for truncation counts).
Camera make_camera(const Eigen::Matrix<double, 3, 4>& P, int W, int H, int ss = 1, int margin_x = 0,
                   int margin_y = 0);

// Per-pixel nearest triangle (index into the triangle list, -1 = nothing) and its 1/w.
struct VisBuffer {
  int width = 0, height = 0;
  std::vector<int32_t> tri;
  std::vector<float> inv_w;
};

// Rasterizes tris[i] for i in [begin, end) (all when end < 0) with back-face culling and near-plane clipping.
void rasterize(const std::vector<Tri>& tris, const Camera& cam, VisBuffer& vb, int begin = 0, int end = -1);

// Calls fn(x, y) for every pixel of the canvas covered by tris[begin, end) (front faces, no depth test; a
// pixel covered by several triangles is reported several times).
template <class Fn>
void for_each_covered(const std::vector<Tri>& tris, const Camera& cam, int begin, int end, Fn&& fn);

// Where the ray through pixel (x, y) meets the plane of `t`.
Eigen::Vector3d ray_hit(const Camera& cam, const Tri& t, double x, double y);

// Shaded image of the scene. `ss` is the supersampling factor per axis (antialiasing).
struct RenderOutput {
  cv::Mat image;   // CV_8UC3, BGR, W x H
  cv::Mat depth;   // CV_32F, W x H: camera-0 z of the surface (harmonic mean over the pixel's samples),
                   // 0 where any sample is sky or the samples belong to different objects
  cv::Mat object;  // CV_32S, (W*ss) x (H*ss): object index per sample (-1 sky)
};
RenderOutput render(const Scene& scene, const Eigen::Matrix<double, 3, 4>& P, int ss);

// Surface properties used by both the shader and the LiDAR (reflectance).
struct Surface {
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};
  float spec = 0.f;  // specular strength
  float shininess = 16.f;
  float glass = 0.f;         // 1 = mirror-like glass (reflects the sky)
  float reflectance = 0.2f;  // LiDAR intensity 0..1
};
// `footprint`: size of a pixel on the surface (metres) across the viewing direction, `footprint_max` along it
// (larger on surfaces seen at a grazing angle); both band-limit texture detail.
Surface surface_at(const Scene& s, const Tri& t, const Eigen::Vector3d& X, float footprint,
                   float footprint_max = 0.f);

}  // namespace snvc::synth

#include "render_impl.hpp"
