#include <algorithm>
#include <filesystem>

#include "snvc/error.hpp"
#include "snvc/eval/tracking_eval.hpp"

namespace snvc::eval {

std::vector<TrackingSequence> load_tracking(const std::string& gt_dir, const std::string& tracker_dir,
                                            const std::string& seqmap, const std::vector<std::string>& only) {
  namespace fs = std::filesystem;
  for (const auto& d : {gt_dir, tracker_dir})
    if (!fs::is_directory(d)) throw InputError(d, 0, "folder not found");
  std::vector<TrackingSequence> out;
  const auto seqs = kitti::read_seqmap(seqmap);
  for (const auto& name : only) {
    bool known = false;
    for (const auto& [n, f] : seqs) known |= n == name;
    if (!known) throw InputError(seqmap, 0, "sequence " + name + " is not in the seqmap");
  }
  for (const auto& [name, frames] : seqs) {
    if (!only.empty() && std::find(only.begin(), only.end(), name) == only.end()) continue;
    TrackingSequence s;
    s.name = name;
    s.frames = frames;
    const std::string g = (fs::path(gt_dir) / (name + ".txt")).string(), d = (fs::path(tracker_dir) / (name + ".txt")).string();
    if (!fs::is_regular_file(g)) throw InputError(g, 0, "ground truth of sequence " + name + " not found");
    if (!fs::is_regular_file(d)) throw InputError(d, 0, "tracker output of sequence " + name + " not found");
    s.gt = kitti::read_tracking_file(g);
    s.tracker = kitti::read_tracking_file(d);
    for (const auto* rows : {&s.gt, &s.tracker})
      for (const auto& r : *rows)
        if (r.frame >= frames)
          throw InputError(rows == &s.gt ? g : d, 0,
                           "a row of frame " + std::to_string(r.frame) + ", but the seqmap gives sequence " + name +
                               " " + std::to_string(frames) + " frames");
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace snvc::eval
