#include "snvc/util/file_io.hpp"

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "snvc/error.hpp"

namespace snvc::util {

void write_atomically(const std::string& path, const std::string& data) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path, 0, "cannot create file");
    out << data;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(path, 0, "write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, "cannot rename temporary file into place: " + ec.message());
  }
}

void prepare_output_dir(const std::string& dir, size_t longest_name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw InputError(dir, 0, "exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir, 0, "cannot create the output folder: " + ec.message());
  const size_t tmp_suffix = std::string(".tmp.").size() + std::to_string(::getpid()).size();
  errno = 0;
  const long name_max = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  const size_t limit = name_max > 0 ? static_cast<size_t>(name_max) : 255;
  if (longest_name + tmp_suffix > limit)
    throw InputError(dir, 0, "an output file name would have " + std::to_string(longest_name) + " characters (" +
                                 std::to_string(longest_name + tmp_suffix) + " while written), more than the " +
                                 std::to_string(limit) + " this file system allows");
  const std::string probe = (fs::path(dir) / (".snvc-write-test." + std::to_string(::getpid()))).string();
  {
    std::ofstream out(probe, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(dir, 0, "cannot write into the output folder (permissions? read-only file system?)");
  }
  std::remove(probe.c_str());
}

}  // namespace snvc::util
