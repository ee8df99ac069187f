// Helpers shared by the tests of snvc-synth (tests/synth/*.cpp).
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "scene.hpp"

namespace synth_test {

namespace fs = std::filesystem;
using snvc::synth::Car;
using snvc::synth::box_corners;

inline fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("snvc_synth_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline int run(const std::string& cmd) {
  const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline std::string run_output(const std::string& cmd, int& rc) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[512];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = p ? pclose(p) : -1;
  rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

// Separating-axis overlap of two label boxes in bird's-eye view.
inline bool bev_overlap(const Car& a, const Car& b) {
  auto corners = [](const Car& c) {
    auto k = box_corners(c.h, c.w, c.l, c.x, c.y, c.z, c.ry);
    return std::vector<Eigen::Vector2d>{
        {k[0].x(), k[0].z()}, {k[1].x(), k[1].z()}, {k[2].x(), k[2].z()}, {k[3].x(), k[3].z()}};
  };
  const auto A = corners(a), B = corners(b);
  for (const auto* P : {&A, &B})
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector2d e = (*P)[static_cast<size_t>((i + 1) % 4)] - (*P)[static_cast<size_t>(i)];
      const Eigen::Vector2d n(-e.y(), e.x());
      double a0 = 1e30, a1 = -1e30, b0 = 1e30, b1 = -1e30;
      for (auto& p : A) a0 = std::min(a0, n.dot(p)), a1 = std::max(a1, n.dot(p));
      for (auto& p : B) b0 = std::min(b0, n.dot(p)), b1 = std::max(b1, n.dot(p));
      if (a1 < b0 || b1 < a0) return false;
    }
  return true;
}

}  // namespace synth_test
