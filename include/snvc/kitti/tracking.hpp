// KITTI tracking label lines (label_02/SSSS.txt: one file per sequence, every frame's objects; tracker outputs).
// Fields: frame track_id  type truncated occluded alpha  left top right bottom  h w l  x y z  ry  [score]
// As the object format (label.hpp) after the first two, except that truncation is a level: 0 not truncated,
// 1 partly, 2 mostly (DontCare: -1); track_id is -1 for DontCare regions.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "snvc/kitti/label.hpp"

namespace snvc::kitti {

struct TrackedObject {
  int frame = 0;     // frame number within the sequence, >= 0
  int track_id = 0;  // >= 0, or -1 (DontCare)
  Object object;     // object.truncated holds the level 0, 1, 2 (or -1)
};

// The truncation level of a truncated fraction (0..1) as snvc writes it: 0 below 1 %, 1 below 50 %, 2 above.
int truncation_level(double fraction);

// Parses one line (17 fields, or 18 with score). `file` and `line` name the place in errors.
TrackedObject parse_tracking_line(const std::string& text, const std::string& file, int line);
// Reads a whole sequence file; blank lines, CRLF and extra whitespace are accepted; every bad line reported at once.
std::vector<TrackedObject> read_tracking_file(const std::string& path);
// One line as the KITTI tracking devkit writes it: integers for frame, id, truncation and occlusion, 6 decimals for
// the rest, the score with 4 when present.
std::string format_tracking_line(const TrackedObject& o);
// All rows to `path` atomically (a temporary file renamed into place).
void write_tracking_file(const std::string& path, const std::vector<TrackedObject>& rows);

// A seqmap (evaluate_tracking.seqmap.*: "SSSS empty 000000 FRAMES" per line, FRAMES the sequence's frame count, as
// the devkit and TrackEval read it): (sequence, frames) pairs in file order; every malformed line (field count, a
// frame count that is not a positive integer, a sequence listed twice) reported at once, naming `path` and the line.
std::vector<std::pair<std::string, int>> parse_seqmap(const std::string& text, const std::string& path);
std::vector<std::pair<std::string, int>> read_seqmap(const std::string& path);

}  // namespace snvc::kitti
