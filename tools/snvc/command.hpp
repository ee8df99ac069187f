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

// "a, b,c" -> {"a", "b", "c"} (spaces dropped; empty items kept, for the caller to reject).
std::vector<std::string> split_commas(const std::string& s);

}  // namespace snvc::cli
