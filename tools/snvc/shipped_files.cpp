#include "shipped_files.hpp"

#include <cstdlib>
#include <filesystem>

namespace snvc::cli {

namespace fs = std::filesystem;

namespace {

// P/share/snvc when this program is installed under P (bin/snvc beside share/snvc), else empty.
fs::path installed_share() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path share = exe.parent_path().parent_path() / "share" / "snvc";
  return fs::is_directory(share, ec) ? share : fs::path();
}

}  // namespace

std::string shipped_weights(const std::string& name) {
  const char* dir = std::getenv("SNVC_WEIGHTS_DIR");
  if (dir && *dir) return (fs::path(dir) / name).string();
  const fs::path share = installed_share();
  if (!share.empty()) return (share / "weights" / name).string();
  return (fs::path(SNVC_SOURCE_DIR) / "weights" / name).string();
}

std::string shipped_sample_data() {
  const fs::path share = installed_share();
  if (!share.empty()) return (share / "sample" / "training").string();
  return (fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample" / "training").string();
}

}  // namespace snvc::cli
