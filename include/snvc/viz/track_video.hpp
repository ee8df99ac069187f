// A video of tracked boxes a person can watch (snvc draw --video): each frame the left image with every track's 3D
// box projected and its id, beside the bird's-eye view (box_pictures.hpp's, 12 px per metre) with each track's
// trail of its last centres; one colour per track id. The trails are in the current camera frame (relative to the
// ego car: a parked car's trail points back along the road while the ego car drives).
#pragma once
#include <Eigen/Core>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "snvc/kitti/tracking.hpp"

namespace snvc::viz {

struct TrackFrameOptions {
  double range_x = 25, range_z = 60;  // the bird's-eye view, metres
  int trail = 30;                     // frames of trail kept per track
};

// The colour of a track id (BGR; a fixed palette, the same id always the same colour).
cv::Scalar track_colour(int id);

// Draws one video frame: `left` (BGR, the frame's left image) with `rows` (this frame's tracked boxes; DontCare and
// negative ids are skipped) beside the bird's-eye view; `trails` holds each id's past centres (x, z), updated here.
cv::Mat draw_track_frame(const cv::Mat& left, const std::vector<kitti::TrackedObject>& rows,
                         const Eigen::Matrix<double, 3, 4>& P2, std::map<int, std::vector<Eigen::Vector2d>>& trails,
                         const TrackFrameOptions& opt, const std::string& caption);

// An MP4 (MPEG-4 part 2, OpenCV's FFmpeg backend) written under a temporary name and renamed by finish(); destroyed
// unfinished, it removes the temporary file. Every frame must have the size of the first.
class VideoFile {
 public:
  VideoFile(std::string path, double fps);
  ~VideoFile();
  VideoFile(const VideoFile&) = delete;
  VideoFile& operator=(const VideoFile&) = delete;
  void add(const cv::Mat& frame);
  void finish();
  int frames() const { return frames_; }

 private:
  std::string path_, tmp_;
  double fps_;
  cv::VideoWriter writer_;
  cv::Size size_;
  int frames_ = 0;
  bool done_ = false;
};

}  // namespace snvc::viz
