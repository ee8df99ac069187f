#include "snvc/kitti/calib.hpp"

#include <cstdio>
#include <map>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::kitti {

namespace {

template <int R, int C>
void fill(Eigen::Matrix<double, R, C>& m, const std::vector<std::string>& t, const std::string& key,
          const std::string& file, int line) {
  if (t.size() != static_cast<size_t>(R * C + 1))
    throw InputError(file, line, key + " needs " + std::to_string(R * C) + " numbers, found " +
                                     std::to_string(t.size() - 1));
  for (int i = 0; i < R * C; ++i)
    m(i / C, i % C) = detail::parse_number(t[1 + i], file, line, key + "[" + std::to_string(i) + "]");
}

}  // namespace

Calib read_calib_file(const std::string& path) { return parse_calib_text(detail::read_text(path), path); }

Calib parse_calib_text(const std::string& text, const std::string& path) {
  const auto lines = detail::split_lines(text);
  Calib c;
  bool seen[4] = {false, false, false, false};
  bool seen_r0 = false;
  std::map<std::string, int> first_line;  // per matrix (aliases share one), the line that gave it
  detail::Problems problems(path);
  for (size_t i = 0; i < lines.size(); ++i) problems.check([&] {
    const int ln = static_cast<int>(i + 1);
    const auto t = detail::split_ws(lines[i]);
    if (t.empty()) return;
    std::string key = t[0];
    if (key.empty() || key.back() != ':') throw InputError(path, ln, "expected 'KEY: numbers', found '" + key + "'");
    key.pop_back();
    const std::string matrix = key == "R_rect"        ? "R0_rect"
                               : key == "Tr_velo_cam" ? "Tr_velo_to_cam"
                               : key == "Tr_imu_velo" ? "Tr_imu_to_velo"
                                                      : key;
    if (auto [it, fresh] = first_line.emplace(matrix, ln); !fresh)
      throw InputError(path, ln, key + " given twice (also on line " + std::to_string(it->second) + ")");
    if (key.size() == 2 && key[0] == 'P' && key[1] >= '0' && key[1] <= '3') {
      fill(c.P[key[1] - '0'], t, key, path, ln);
      seen[key[1] - '0'] = true;
    } else if (key == "R0_rect" || key == "R_rect") {
      fill(c.R0_rect, t, key, path, ln);
      seen_r0 = true;
    } else if (key == "Tr_velo_to_cam" || key == "Tr_velo_cam") {
      fill(c.Tr_velo_to_cam, t, key, path, ln);
      c.has_velo = true;
    } else if (key == "Tr_imu_to_velo" || key == "Tr_imu_velo") {
      fill(c.Tr_imu_to_velo, t, key, path, ln);
      c.has_imu = true;
    } else {
      throw InputError(path, ln, "unknown calibration key '" + key + "'");
    }
  });
  for (int k = 0; k < 4; ++k)
    if (!seen[k] && !first_line.count("P" + std::to_string(k)))  // a malformed P2 line is its own problem
      problems.add(InputError(path, 0, "missing P" + std::to_string(k)));
  if (!seen_r0 && !first_line.count("R0_rect")) problems.add(InputError(path, 0, "missing R0_rect"));
  problems.finish();
  if (c.P[2](0, 0) <= 0) throw InputError(path, 0, "P2 has a non-positive focal length");
  return c;
}

void write_calib_file(const std::string& path, const Calib& c) {
  std::string text;
  char buf[64];
  auto put = [&](const std::string& key, const auto& m) {
    text += key + ":";
    for (int r = 0; r < m.rows(); ++r)
      for (int col = 0; col < m.cols(); ++col) {
        std::snprintf(buf, sizeof buf, " %.12e", m(r, col));
        text += buf;
      }
    text += "\n";
  };
  for (int k = 0; k < 4; ++k) put("P" + std::to_string(k), c.P[k]);
  put("R0_rect", c.R0_rect);
  put("Tr_velo_to_cam", c.Tr_velo_to_cam);
  put("Tr_imu_to_velo", c.Tr_imu_to_velo);
  util::write_atomically(path, text);
}

}  // namespace snvc::kitti
