#include "snvc/kitti/split.hpp"

#include <filesystem>

#include "kitti/text.hpp"
#include "snvc/error.hpp"

namespace snvc::kitti {

std::vector<std::string> read_split_file(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "split file not found");
  const auto lines = detail::read_lines(path);
  std::vector<std::string> ids;
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto t = detail::split_ws(lines[i]);
    if (t.empty()) continue;
    if (t.size() != 1 || t[0].find('/') != std::string::npos || t[0] == "." || t[0] == "..") {
      std::string shown = lines[i];
      while (!shown.empty() && (shown.back() == '\r' || shown.back() == ' ' || shown.back() == '\t')) shown.pop_back();
      throw InputError(path, static_cast<int>(i + 1), "expected one frame id per line, found '" + shown + "'");
    }
    ids.push_back(t[0]);
  }
  if (ids.empty()) throw InputError(path, 0, "the split file lists no frames");
  return ids;
}

}  // namespace snvc::kitti
