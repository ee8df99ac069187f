// Subcommand registry of the `snvc` program: each cmd_*.cpp registers itself with a static Command.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace snvc::cli {

struct Command {
  std::string name;
  std::string summary;  // one line for `snvc --help`
  // Receives the arguments after the subcommand name; returns the process exit code.
  std::function<int(const std::vector<std::string>& args)> run;
};

std::vector<Command>& commands();

struct Register {
  explicit Register(Command c) { commands().push_back(std::move(c)); }
};

// True when args contains -h or --help.
bool wants_help(const std::vector<std::string>& args);

// Prints "snvc COMMAND: MESSAGE (snvc COMMAND --help)" on standard error; returns 2, the usage-error exit code.
int usage_error(const std::string& command, const std::string& message);

// True when s is a whole finite number (strtod's syntax), then in v.
bool parse_double(const std::string& s, double& v);

// A weight file for `option`: `path` when given, else the environment variable `var`, else the shipped file
// `shipped` (shipped_files.hpp). False, with a usage error naming the default and where it came from, when that
// default does not exist.
bool default_weights(std::string& path, const char* var, const std::string& shipped, const std::string& command,
                     const std::string& option);

// "a, b,c" -> {"a", "b", "c"} (spaces dropped; empty items kept, for the caller to reject).
std::vector<std::string> split_commas(const std::string& s);

}  // namespace snvc::cli
