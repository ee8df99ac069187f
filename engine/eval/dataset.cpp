// Loading the frames of an evaluation: ground truth and detection label folders, optional split file.
#include <algorithm>
#include <filesystem>
#include <set>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/eval/kitti_eval.hpp"

namespace fs = std::filesystem;

namespace snvc::eval {

namespace {

// The ids (file stems) of the `*.txt` files directly in `dir`.
std::set<std::string> label_ids(const std::string& dir, const char* what) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir, 0, std::string(what) + " folder does not exist");
  std::set<std::string> ids;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".txt") continue;
    if (!e.is_regular_file(ec)) continue;
    ids.insert(e.path().stem().string());
  }
  if (ec) throw InputError(dir, 0, "cannot list folder: " + ec.message());
  return ids;
}

// Reads a label file with the KITTI parser, requiring (or forbidding) the score field on every line.
std::vector<kitti::Object> read_labels(const std::string& path, bool detections) {
  const auto lines = kitti::detail::read_lines(path);
  std::vector<kitti::Object> out;
  out.reserve(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    if (kitti::detail::split_ws(lines[i]).empty()) continue;
    const int line = static_cast<int>(i + 1);
    kitti::Object o = kitti::parse_label_line(lines[i], path, line);
    if (detections && !o.score)
      throw InputError(path, line, "a detection needs a score: 16 fields, found 15");
    if (!detections && o.score)
      throw InputError(path, line,
                       "ground truth has 15 fields, found 16 (a score): is this a detection file?");
    out.push_back(std::move(o));
  }
  return out;
}

std::string join(const std::string& dir, const std::string& id) {
  return (fs::path(dir) / (id + ".txt")).string();
}

}  // namespace

std::vector<Frame> load_frames(const std::string& gt_dir, const std::string& det_dir,
                               const std::string& split_file) {
  const std::set<std::string> gt_ids = label_ids(gt_dir, "ground truth");
  const std::set<std::string> det_ids = label_ids(det_dir, "detection");
  for (const auto& id : det_ids)
    if (!gt_ids.count(id))
      throw InputError(join(det_dir, id), 0,
                       "detection file without a ground truth file (" + join(gt_dir, id) + ")");

  std::vector<std::string> ids;
  if (split_file.empty()) {
    ids.assign(gt_ids.begin(), gt_ids.end());
    if (ids.empty()) throw InputError(gt_dir, 0, "no ground truth files (*.txt)");
  } else {
    const auto lines = kitti::detail::read_lines(split_file);
    std::set<std::string> seen;
    for (size_t i = 0; i < lines.size(); ++i) {
      const auto tok = kitti::detail::split_ws(lines[i]);
      if (tok.empty()) continue;
      const int line = static_cast<int>(i + 1);
      if (tok.size() != 1) throw InputError(split_file, line, "expected one frame id per line");
      if (!gt_ids.count(tok[0]))
        throw InputError(split_file, line,
                         "frame '" + tok[0] + "' has no ground truth file " + join(gt_dir, tok[0]));
      if (!seen.insert(tok[0]).second)
        throw InputError(split_file, line, "frame '" + tok[0] + "' listed twice");
      ids.push_back(tok[0]);
    }
    if (ids.empty()) throw InputError(split_file, 0, "the split lists no frames");
    std::sort(ids.begin(), ids.end());
  }

  std::vector<Frame> frames(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    frames[i].id = ids[i];
    frames[i].gt = read_labels(join(gt_dir, ids[i]), false);
    if (det_ids.count(ids[i])) frames[i].det = read_labels(join(det_dir, ids[i]), true);
  }
  return frames;
}

}  // namespace snvc::eval
