// Running the `snvc` program from a test, as a user would: it lies beside the test binary in the build folder.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace test {

inline std::string snvc_binary() {
  return (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "snvc").string();
}

struct CliRun {
  int code;            // the exit code; -1 when killed by a signal
  std::string output;  // standard output and error together
};

// `snvc ARGS` with its output into `log`; env: variable assignments put before the command ("NAME='value' ").
inline CliRun run_snvc(const std::string& args, const std::filesystem::path& log, const std::string& env = "") {
  const int st = std::system((env + snvc_binary() + " " + args + " >'" + log.string() + "' 2>&1").c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, ss.str()};
}

// An empty folder TMP/snvc_<prefix>_<name>_<pid> (the pid keeps parallel test processes apart).
inline std::filesystem::path fresh_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("snvc_" + prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace test
