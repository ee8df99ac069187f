#include "snvc/kitti/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::kitti {

namespace {

int parse_int(const std::string& token, const std::string& file, int line, const std::string& what, int lo, int hi) {
  const double v = detail::parse_number(token, file, line, what);
  if (v != std::floor(v) || v < lo || v > hi)
    throw InputError(file, line, what + ": '" + token + "' is not an integer in " + std::to_string(lo) + ".." +
                                     std::to_string(hi));
  return static_cast<int>(v);
}

}  // namespace

int truncation_level(double fraction) { return fraction < 0.01 ? 0 : fraction < 0.5 ? 1 : 2; }

TrackedObject parse_tracking_line(const std::string& text, const std::string& file, int line) {
  const auto t = detail::split_ws(text);
  if (t.size() != 17 && t.size() != 18)
    throw InputError(file, line,
                     "a KITTI tracking line has 17 fields (18 with score), found " + std::to_string(t.size()));
  TrackedObject o;
  o.frame = parse_int(t[0], file, line, "frame", 0, 9999999);
  o.track_id = parse_int(t[1], file, line, "track id", -1, 99999999);
  std::string rest;
  for (size_t i = 2; i < t.size(); ++i) rest += (i > 2 ? " " : "") + t[i];
  o.object = parse_label_line(rest, file, line);
  parse_int(t[3], file, line, "truncated", -1, 2);  // a level here, not a fraction
  return o;
}

std::vector<TrackedObject> read_tracking_file(const std::string& path) {
  const auto lines = detail::read_lines(path);
  std::vector<TrackedObject> out;
  detail::Problems problems(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (detail::split_ws(lines[i]).empty()) continue;
    problems.check([&] { out.push_back(parse_tracking_line(lines[i], path, static_cast<int>(i + 1))); });
  }
  problems.finish();
  return out;
}

std::string format_tracking_line(const TrackedObject& r) {
  const Object& o = r.object;
  std::string s = detail::printf_string(
      "%d %d %s %d %d %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f", r.frame, r.track_id, o.type.c_str(),
      static_cast<int>(std::lround(o.truncated)), o.occluded, o.alpha, o.box2d[0], o.box2d[1], o.box2d[2], o.box2d[3],
      o.h, o.w, o.l, o.x, o.y, o.z, o.ry);
  if (o.score) s += detail::printf_string(" %.4f", *o.score);
  return s;
}

void write_tracking_file(const std::string& path, const std::vector<TrackedObject>& rows) {
  std::string text;
  for (const auto& r : rows) text += format_tracking_line(r) + "\n";
  util::write_atomically(path, text);
}

std::vector<std::pair<std::string, int>> parse_seqmap(const std::string& text, const std::string& path) {
  const auto lines = detail::split_lines(text);
  std::vector<std::pair<std::string, int>> out;
  detail::Problems problems(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto t = detail::split_ws(lines[i]);
    if (t.empty()) continue;
    const int ln = static_cast<int>(i + 1);
    problems.check([&] {
      if (t.size() != 4)
        throw InputError(path, ln,
                         "a seqmap line is 'SEQUENCE empty FIRST FRAMES', found " + std::to_string(t.size()) + " fields");
      const int frames = parse_int(t[3], path, ln, "frame count", 1, 9999999);
      for (const auto& [name, n] : out)
        if (name == t[0]) throw InputError(path, ln, "sequence " + t[0] + " listed twice");
      out.emplace_back(t[0], frames);
    });
  }
  problems.finish();
  if (out.empty()) throw InputError(path, 0, "no sequences in the seqmap");
  return out;
}

std::vector<std::pair<std::string, int>> read_seqmap(const std::string& path) {
  return parse_seqmap(detail::read_text(path), path);
}

}  // namespace snvc::kitti
