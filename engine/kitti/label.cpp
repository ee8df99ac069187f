#include "snvc/kitti/label.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::kitti {

using detail::parse_number;

Object parse_label_line(const std::string& text, const std::string& file, int line) {
  const auto t = detail::split_ws(text);
  if (t.size() != 15 && t.size() != 16)
    throw InputError(file, line, "a KITTI label line has 15 fields (16 with score), found " + std::to_string(t.size()));
  Object o;
  o.type = t[0];
  // The type is the one free-text field: printable ASCII only (a NUL byte inside it was accepted and cut the
  // type short when the line was written again).
  for (const char ch : o.type)
    if (ch < 0x21 || ch > 0x7e)
      throw InputError(file, line, "the object type has a non-printable character (byte " +
                                       std::to_string(static_cast<unsigned char>(ch)) + ")");
  o.truncated = parse_number(t[1], file, line, "truncated");
  const double occ = parse_number(t[2], file, line, "occluded");
  if (occ != std::floor(occ)) throw InputError(file, line, "occluded: '" + t[2] + "' is not an integer");
  // KITTI's levels 0..3 and -1 (DontCare); found by fuzzing: -1.1e72 overflowed the int conversion (undefined).
  if (occ < -1 || occ > 3) throw InputError(file, line, "occluded: '" + t[2] + "' is not -1, 0, 1, 2 or 3");
  o.occluded = static_cast<int>(occ);
  o.alpha = parse_number(t[3], file, line, "alpha");
  static const char* kBox[4] = {"bbox left", "bbox top", "bbox right", "bbox bottom"};
  for (int i = 0; i < 4; ++i) o.box2d[i] = parse_number(t[4 + i], file, line, kBox[i]);
  o.h = parse_number(t[8], file, line, "height");
  o.w = parse_number(t[9], file, line, "width");
  o.l = parse_number(t[10], file, line, "length");
  o.x = parse_number(t[11], file, line, "x");
  o.y = parse_number(t[12], file, line, "y");
  o.z = parse_number(t[13], file, line, "z");
  o.ry = parse_number(t[14], file, line, "rotation_y");
  if (t.size() == 16) o.score = parse_number(t[15], file, line, "score");
  return o;
}

std::vector<Object> read_label_file(const std::string& path) {
  const auto lines = detail::read_lines(path);
  std::vector<Object> out;
  detail::Problems problems(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (detail::split_ws(lines[i]).empty()) continue;
    problems.check([&] { out.push_back(parse_label_line(lines[i], path, static_cast<int>(i + 1))); });
  }
  problems.finish();
  return out;
}

std::string format_label_line(const Object& o) {
  std::string s = detail::printf_string("%s %.2f %d %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f",
                                        o.type.c_str(), o.truncated, o.occluded, o.alpha, o.box2d[0], o.box2d[1],
                                        o.box2d[2], o.box2d[3], o.h, o.w, o.l, o.x, o.y, o.z, o.ry);
  if (o.score) s += detail::printf_string(" %.4f", *o.score);
  return s;
}

void write_label_file(const std::string& path, const std::vector<Object>& objects) {
  std::string text;
  for (const auto& o : objects) text += format_label_line(o) + "\n";
  util::write_atomically(path, text);
}

}  // namespace snvc::kitti
