// snvc draw --video: an MP4 of a sequence's tracked boxes (ground truth or a tracker's output) to watch.
#include "draw_video.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "command.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/tracking.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"
#include "snvc/viz/track_video.hpp"

namespace snvc::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    R"(usage: snvc draw --video OUT.mp4 --data DIR --sequence SSSS [--tracks FILE] [--range-x M] [--range-z M]
                 [--fps F]

Writes an MP4 video of one sequence in the KITTI tracking layout: per frame the left image with every track's 3D
box projected (P2) and its id, beside the bird's-eye view (camera x to the right, depth z up, 12 px per metre)
with each track's trail over its last 30 frames (in the current camera frame); one colour per track id.

options:
  --video OUT.mp4  the video (MPEG-4 part 2 in MP4, OpenCV's FFmpeg backend); written under a temporary name
                   and renamed when complete
  --data DIR       the tracking layout: DIR/image_02/SSSS/NNNNNN.png, DIR/calib/SSSS.txt (what snvc-synth
                   --sequences writes as OUT/training)
  --sequence SSSS  the sequence (e.g. 0000)
  --tracks FILE    the tracked boxes, KITTI tracking lines (default DIR/label_02/SSSS.txt, the ground truth);
                   e.g. snvc eval --tracking's --det files
  --range-x M      half width of the bird's-eye view, metres (default 25)
  --range-z M      depth of the bird's-eye view, metres (default 60)
  --fps F          frames per second, 1..60 (default 10, KITTI's rate)
  -h, --help       this text

Frames: every image of DIR/image_02/SSSS, in order; each is checked (header) before the first frame is drawn.
Exit codes: 0 success, 2 usage error, 1 any other error (a missing image, a malformed line: the message names the
file and line).)";

int usage(const std::string& m) {
  std::fprintf(stderr, "snvc draw: %s (see snvc draw --video --help)\n", m.c_str());
  return 2;
}

}  // namespace

int run_draw_video(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  std::string video, data, seq, tracks;
  double range_x = 25, range_z = 60, fps = 10;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (i + 1 >= args.size()) return usage("'" + a + "' needs a value or is unknown");
    const std::string& v = args[++i];
    auto number = [&](double lo, double hi, double& dst) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(x >= lo && x <= hi)) return false;
      dst = x;
      return true;
    };
    if (a == "--video")
      video = v;
    else if (a == "--data")
      data = v;
    else if (a == "--sequence")
      seq = v;
    else if (a == "--tracks")
      tracks = v;
    else if (a == "--range-x" || a == "--range-z") {
      if (!number(5, 200, a == "--range-x" ? range_x : range_z)) return usage(a + ": '" + v + "' is not in 5..200");
    } else if (a == "--fps") {
      if (!number(1, 60, fps)) return usage("--fps: '" + v + "' is not in 1..60");
    } else {
      return usage("unknown argument '" + a + "'");
    }
  }
  if (video.empty() || data.empty() || seq.empty()) return usage("--video, --data and --sequence are required");
  if (fs::path(video).extension() != ".mp4") return usage("--video: the file name must end in .mp4");
  const fs::path root(data), images = root / "image_02" / seq;
  if (!fs::is_directory(images)) throw InputError(images.string(), 0, "folder not found (--data is a tracking layout)");
  if (tracks.empty()) tracks = (root / "label_02" / (seq + ".txt")).string();
  // Everything cheap first: the frames' images (headers), the calibration, every track line, the output folder.
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(images))
    if (e.is_regular_file() && e.path().extension() == ".png") frames.push_back(e.path());
  std::sort(frames.begin(), frames.end());
  if (frames.empty()) throw InputError(images.string(), 0, "no NNNNNN.png images");
  for (const auto& f : frames) {
    const std::string stem = f.stem().string();
    if (stem.empty() || stem.size() > 7 || stem.find_first_not_of("0123456789") != std::string::npos)
      throw InputError(f.string(), 0, "not a frame image (NNNNNN.png)");
    util::check_image_pair(f.string(), f.string());
  }
  const auto calib = kitti::read_calib_file((root / "calib" / (seq + ".txt")).string());
  std::map<int, std::vector<kitti::TrackedObject>> by_frame;
  for (auto& r : kitti::read_tracking_file(tracks)) by_frame[r.frame].push_back(std::move(r));
  const fs::path out_dir = fs::path(video).has_parent_path() ? fs::path(video).parent_path() : fs::path(".");
  util::prepare_output_dir(out_dir.string(), fs::path(video).filename().string().size() + 16);

  viz::VideoFile file(video, fps);
  viz::TrackFrameOptions opt;
  opt.range_x = range_x, opt.range_z = range_z;
  std::map<int, std::vector<Eigen::Vector2d>> trails;
  size_t boxes = 0;
  for (size_t t = 0; t < frames.size(); ++t) {
    const int frame = std::stoi(frames[t].stem().string());
    const auto& rows = by_frame[frame];
    for (const auto& r : rows) boxes += r.track_id >= 0 && r.object.type != "DontCare";
    file.add(viz::draw_track_frame(util::read_bgr(frames[t].string()), rows, calib.P[2], trails, opt,
                                   "sequence " + seq + " frame " + frames[t].stem().string()));
  }
  file.finish();
  std::printf("wrote %s: %zu frames at %.0f fps, %zu tracked boxes from %s\n", video.c_str(), frames.size(), fps, boxes,
              tracks.c_str());
  return 0;
}

}  // namespace snvc::cli
