// snvc draw: pictures of 3D boxes a person can open: a bird's-eye view per frame and the left image with the boxes
// projected, ground truth / proposals / refined boxes in different colours.
#include <opencv2/imgcodecs.hpp>


#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "command.hpp"
#include "draw_video.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/kitti/velodyne.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"
#include "snvc/viz/box_pictures.hpp"

namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    R"(usage: snvc draw --data DIR --out DIR [--gt DIR] [--proposals DIR] [--refined DIR] [--split FILE]
                 [--left all|none|ID[,ID...]] [--range-x M] [--range-z M]

Draws, per frame, <id>_bev.png: a bird's-eye view (camera x to the right, depth z up, 1 m = 12 px, grid every
10 m, LiDAR points in grey when DIR/velodyne has the scan) with the ground truth in green, the proposals in
yellow and the refined boxes in red (a short line marks each box's front); and <id>_left.png: the left image
with the same boxes projected (P2). Boxes of type DontCare are not drawn.

options:
  --data DIR       KITTI split folder with image_2/ and calib/ (velodyne/ optional)
  --out DIR        output folder (created when missing)
  --gt DIR         ground-truth labels (default DIR/label_2 when it exists)
  --proposals DIR  proposal files (<id>.txt, KITTI label lines)
  --refined DIR    refined files, e.g. the --out of snvc refine
  --split FILE     frame ids to draw (one per line); default: every id that has a file in --refined,
                   else --proposals, else --gt
  --left WHICH     frames that also get <id>_left.png: all (default), none, or a comma-separated id list
  --range-x M      half width of the bird's-eye view, metres (default 25)
  --range-z M      depth of the bird's-eye view, metres (default 60)
  -h, --help       this text

snvc draw --video OUT.mp4 --data DIR --sequence SSSS ... writes a video of a sequence's tracks instead (see
snvc draw --video --help).

Every picture is written under a temporary name and renamed. Exit codes: 0 success, 2 usage error, 1 any other
error (a missing image, a malformed label line: the message names the file and line).)";

int usage_error(const std::string& m) { return snvc::cli::usage_error("draw", m); }

struct BoxSet {
  std::string dir;
  cv::Scalar colour;  // BGR
  std::string name;
};

std::vector<snvc::kitti::Object> read_boxes(const std::string& dir, const std::string& id) {
  const fs::path p = fs::path(dir) / (id + ".txt");
  if (!fs::exists(p)) return {};
  std::vector<snvc::kitti::Object> out;
  for (auto& o : snvc::kitti::read_label_file(p.string()))
    if (o.type != "DontCare") out.push_back(std::move(o));
  return out;
}

std::vector<Eigen::Vector3d> lidar_points(const fs::path& path, const snvc::kitti::Calib& calib) {
  if (!calib.has_velo || !fs::exists(path)) return {};
  return snvc::kitti::read_velodyne_rect(path.string(), calib);
}

std::vector<std::string> ids_in(const std::string& dir) {
  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".txt") ids.push_back(e.path().stem().string());
  std::sort(ids.begin(), ids.end());
  return ids;
}

int run_draw(const std::vector<std::string>& args) {
  for (const auto& a : args)
    if (a == "--video") return snvc::cli::run_draw_video(args);
  if (snvc::cli::wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  std::string data, out, gt, proposals, refined, split, left = "all";
  double range_x = 25, range_z = 60;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (i + 1 >= args.size()) return usage_error(a == "--help" ? a : "'" + a + "' needs a value or is unknown");
    const std::string& v = args[++i];
    if (a == "--data")
      data = v;
    else if (a == "--out")
      out = v;
    else if (a == "--gt")
      gt = v;
    else if (a == "--proposals")
      proposals = v;
    else if (a == "--refined")
      refined = v;
    else if (a == "--split")
      split = v;
    else if (a == "--left")
      left = v;
    else if (a == "--range-x" || a == "--range-z") {
      char* end = nullptr;
      const double m = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(m >= 5 && m <= 200)) return usage_error(a + ": '" + v + "' is not in 5..200");
      (a == "--range-x" ? range_x : range_z) = m;
    } else {
      return usage_error("unknown argument '" + a + "'");
    }
  }
  if (data.empty() || out.empty()) return usage_error("--data and --out are required");
  if (gt.empty() && fs::is_directory(fs::path(data) / "label_2")) gt = (fs::path(data) / "label_2").string();
  std::vector<BoxSet> sets;
  if (!gt.empty()) sets.push_back({gt, cv::Scalar(60, 220, 60), "ground truth"});
  if (!proposals.empty()) sets.push_back({proposals, cv::Scalar(0, 220, 255), "proposal"});
  if (!refined.empty()) sets.push_back({refined, cv::Scalar(60, 60, 255), "refined"});
  if (sets.empty()) return usage_error("nothing to draw: give --gt, --proposals or --refined");
  for (const auto& s : sets)
    if (!fs::is_directory(s.dir)) return usage_error("'" + s.dir + "' is not a folder");
  const std::vector<std::string> ids = !split.empty() ? snvc::kitti::read_split_file(split) : ids_in(sets.back().dir);
  std::set<std::string> left_ids;
  if (left != "all" && left != "none")
    for (const auto& s : snvc::cli::split_commas(left))
      left_ids.insert(std::string(s.size() < 6 ? 6 - s.size() : 0, '0') + s);
  size_t longest_id = 0;
  for (const auto& id : ids) longest_id = std::max(longest_id, id.size());
  snvc::util::prepare_output_dir(out, longest_id + 9);  // <id>_left.png
  size_t pictures = 0;
  for (const auto& id : ids) {
    std::vector<snvc::viz::BoxSet> boxes;
    for (const auto& s : sets) boxes.push_back({s.name, s.colour, read_boxes(s.dir, id)});
    const fs::path root(data);
    const auto calib = snvc::kitti::read_calib_file((root / "calib" / (id + ".txt")).string());
    // Every input of the frame is read before its first picture is written: a bad left image leaves no
    // <id>_bev.png behind.
    const bool with_left = left == "all" || left_ids.count(id);
    cv::Mat img;
    if (with_left) img = snvc::util::read_bgr((root / "image_2" / (id + ".png")).string());
    const cv::Mat bev = snvc::viz::draw_bev(boxes, lidar_points(root / "velodyne" / (id + ".bin"), calib), range_x,
                                            range_z, id);
    snvc::viz::write_png((fs::path(out) / (id + "_bev.png")).string(), bev);
    ++pictures;
    if (with_left) {
      snvc::viz::draw_left(img, boxes, calib.P[2]);
      snvc::viz::write_png((fs::path(out) / (id + "_left.png")).string(), img);
      ++pictures;
    }
  }
  std::printf("drew %zu frame%s: %zu pictures in %s\n", ids.size(), ids.size() == 1 ? "" : "s", pictures, out.c_str());
  return 0;
}

const snvc::cli::Register kRegister{snvc::cli::Command{
    "draw", "pictures of 3D boxes: bird's-eye view and left image, ground truth / proposals / refined", run_draw}};

}  // namespace
