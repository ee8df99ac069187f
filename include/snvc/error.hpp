// snvc::Error: the one exception type of the engine. Its message says what failed and where
// (file and line, tensor name, Vulkan call and result code, proposal index).
#pragma once
#include <stdexcept>
#include <string>

namespace snvc {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Errors in user-supplied input files: "<file>:<line>: <message>".
class InputError : public Error {
 public:
  InputError(const std::string& file, int line, const std::string& message)
      : Error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + message) {}
};

}  // namespace snvc
