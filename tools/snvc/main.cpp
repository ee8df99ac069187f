// snvc: the command-line program. Dispatches to the registered subcommands; turns every error into one
// message on stderr and a non-zero exit code.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "shipped_files.hpp"
#include "snvc/version.hpp"

namespace snvc::cli {

std::vector<Command>& commands() {
  static std::vector<Command> all;
  return all;
}

bool wants_help(const std::vector<std::string>& args) {
  return std::any_of(args.begin(), args.end(), [](const std::string& a) { return a == "-h" || a == "--help"; });
}

int usage_error(const std::string& command, const std::string& message) {
  std::fprintf(stderr, "snvc %s: %s (snvc %s --help)\n", command.c_str(), message.c_str(), command.c_str());
  return 2;
}

bool parse_double(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
}

bool default_weights(std::string& path, const char* var, const std::string& shipped, const std::string& command,
                     const std::string& option) {
  if (!path.empty()) return true;
  const char* env = std::getenv(var);
  path = env && *env ? env : shipped_weights(shipped);
  if (std::filesystem::exists(path)) return true;
  usage_error(command, "no " + option + " given and the default weight file " + path +
                           (env && *env ? std::string(" (from ") + var + ")" : std::string()) + " does not exist");
  return false;
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : s) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (ch != ' ') {
      cur.push_back(ch);
    }
  }
  out.push_back(cur);
  return out;
}

}  // namespace snvc::cli

namespace {

void print_usage() {
  auto cmds = snvc::cli::commands();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::printf("snvc %s: Stereo Neural Vernier Caliper inference on Vulkan\n\n", snvc::kVersion);
  std::printf("usage: snvc <command> [options]   (snvc <command> --help for its options)\n\ncommands:\n");
  for (const auto& c : cmds) std::printf("  %-10s %s\n", c.name.c_str(), c.summary.c_str());
  std::printf("\nenvironment:\n  SNVC_DEVICE  Vulkan device to use: an index from `snvc devices` or a substring of its name\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help") {
    print_usage();
    return argc < 2 ? 2 : 0;
  }
  if (std::string(argv[1]) == "--version") {
    std::printf("snvc %s\n", snvc::kVersion);
    return 0;
  }
  const std::string name = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  for (const auto& c : snvc::cli::commands()) {
    if (c.name != name) continue;
    try {
      return c.run(args);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "snvc %s: error: %s\n", name.c_str(), e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "snvc: unknown command '%s' (snvc --help lists them)\n", name.c_str());
  return 2;
}
