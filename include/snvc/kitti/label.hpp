// KITTI object label lines (label_2/*.txt, detector proposals, our outputs).
// Fields: type truncated occluded alpha  left top right bottom  h w l  x y z  ry  [score]
// Camera frame: x right, y down, z forward (metres); (x, y, z) is the bottom centre of the box; pixels for the 2D box.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace snvc::kitti {

struct Object {
  std::string type;           // Car, Van, Pedestrian, ..., DontCare
  double truncated = 0.0;     // 0..1 (DontCare: -1)
  int occluded = 0;           // 0 fully visible, 1 partly, 2 largely occluded, 3 unknown (DontCare: -1)
  double alpha = 0.0;         // observation angle, radians, [-pi, pi]
  std::array<double, 4> box2d{};  // left, top, right, bottom (pixels, left image)
  double h = 0, w = 0, l = 0;     // metres
  double x = 0, y = 0, z = 0;     // bottom centre, camera frame, metres
  double ry = 0.0;                // rotation around camera y, radians, [-pi, pi]
  std::optional<double> score;    // detections and proposals only
};

// Parses one line (15 fields, or 16 with score). `file` and `line` name the place in errors.
Object parse_label_line(const std::string& text, const std::string& file, int line);

// Reads a whole label file; blank lines (also trailing ones), CRLF and extra whitespace are accepted.
std::vector<Object> read_label_file(const std::string& path);

// Formats one line as KITTI writes it (2 decimals, score with 4 when present).
std::string format_label_line(const Object& o);

// Writes all objects to `path` atomically (a temporary file renamed into place): never a half-written file.
void write_label_file(const std::string& path, const std::vector<Object>& objects);

}  // namespace snvc::kitti
