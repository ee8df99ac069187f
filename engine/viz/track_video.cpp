#include "snvc/viz/track_video.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"
#include "snvc/viz/box_pictures.hpp"

namespace snvc::viz {

cv::Scalar track_colour(int id) {
  static const int pal[][3] = {{230, 25, 75},  {60, 180, 75},   {255, 225, 25}, {0, 130, 200},  {245, 130, 48},
                               {145, 30, 180}, {70, 240, 240},  {240, 50, 230}, {210, 245, 60}, {250, 190, 212},
                               {0, 128, 128},  {220, 190, 255}, {170, 110, 40}, {255, 250, 200}, {128, 0, 0},
                               {170, 255, 195}};  // RGB
  const auto& c = pal[static_cast<unsigned>(id) % 16];
  return cv::Scalar(c[2], c[1], c[0]);
}

cv::Mat draw_track_frame(const cv::Mat& left, const std::vector<kitti::TrackedObject>& rows,
                         const Eigen::Matrix<double, 3, 4>& P2, std::map<int, std::vector<Eigen::Vector2d>>& trails,
                         const TrackFrameOptions& opt, const std::string& caption) {
  std::vector<BoxSet> sets;
  std::map<int, bool> seen;
  for (const auto& r : rows) {
    if (r.track_id < 0 || r.object.type == "DontCare") continue;
    sets.push_back({"", track_colour(r.track_id), {r.object}});
    auto& t = trails[r.track_id];
    t.emplace_back(r.object.x, r.object.z);
    if (static_cast<int>(t.size()) > opt.trail) t.erase(t.begin());
    seen[r.track_id] = true;
  }
  for (auto it = trails.begin(); it != trails.end();)  // a track not in this frame loses its trail
    it = seen.count(it->first) ? std::next(it) : trails.erase(it);
  cv::Mat img = left.clone();
  draw_left(img, sets, P2);
  for (const auto& r : rows) {
    if (r.track_id < 0 || r.object.type == "DontCare") continue;
    const auto& b = r.object.box2d;
    cv::putText(img, std::to_string(r.track_id), cv::Point(static_cast<int>(b[0]), static_cast<int>(b[1]) - 3),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, track_colour(r.track_id), 1, cv::LINE_AA);
  }
  cv::putText(img, caption, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  cv::Mat bev = draw_bev(sets, {}, opt.range_x, opt.range_z, caption);
  for (const auto& [id, t] : trails) {
    std::vector<cv::Point> pts;
    for (const auto& p : t) pts.emplace_back(bev_pixel(p.x(), p.y(), opt.range_x, opt.range_z));
    cv::polylines(bev, pts, false, track_colour(id), 1, cv::LINE_AA);
    cv::putText(bev, std::to_string(id), pts.back() + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                track_colour(id), 1, cv::LINE_AA);
  }
  // Side by side, the image centred vertically; even sizes for the encoder.
  const int W = (img.cols + bev.cols + 1) / 2 * 2, H = (std::max(img.rows, bev.rows) + 1) / 2 * 2;
  cv::Mat out(H, W, CV_8UC3, cv::Scalar(30, 30, 30));
  img.copyTo(out(cv::Rect(0, (H - img.rows) / 2, img.cols, img.rows)));
  bev.copyTo(out(cv::Rect(img.cols, 0, bev.cols, bev.rows)));
  return out;
}

VideoFile::VideoFile(std::string path, double fps) : path_(std::move(path)), fps_(fps) {
  if (std::filesystem::path(path_).extension() != ".mp4") throw InputError(path_, 0, "a video is written as .mp4");
  tmp_ = path_ + ".tmp." + std::to_string(::getpid()) + ".mp4";
}

VideoFile::~VideoFile() {
  if (done_) return;
  writer_.release();
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void VideoFile::add(const cv::Mat& frame) {
  if (frames_ == 0) {
    size_ = frame.size();
    if (!writer_.open(tmp_, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, size_))
      throw Error(tmp_ + ": cannot open an MP4 writer (OpenCV without FFmpeg?)");
  } else if (frame.size() != size_) {
    throw Error(path_ + ": frame " + std::to_string(frames_) + " is " + std::to_string(frame.cols) + "x" +
                std::to_string(frame.rows) + ", the first was " + std::to_string(size_.width) + "x" +
                std::to_string(size_.height));
  }
  writer_.write(frame);
  ++frames_;
}

void VideoFile::finish() {
  if (frames_ == 0) throw Error(path_ + ": no frames to write");
  writer_.release();
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw Error("cannot rename " + tmp_ + " to " + path_ + ": " + ec.message());
  done_ = true;
}

}  // namespace snvc::viz
