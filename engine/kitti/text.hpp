// Small text helpers shared by the KITTI readers and writers.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "snvc/error.hpp"

namespace snvc::kitti::detail {

// Whitespace-separated tokens of one line (spaces, tabs, a trailing '\r').
std::vector<std::string> split_ws(const std::string& line);

// Strict number parse: the whole token must be a decimal number (no hexadecimal, inf or nan) within the range of a
// double (subnormals are kept), else InputError(file, line, what) saying which.
double parse_number(const std::string& token, const std::string& file, int line, const std::string& what);

// printf into a string of the exact length (no fixed buffer: a value like 1e308 prints 309 digits with %f).
template <class... Args>
std::string printf_string(const char* fmt, Args... args) {
  const int n = std::snprintf(nullptr, 0, fmt, args...);
  if (n < 0) throw Error(std::string("snprintf failed for '") + fmt + "'");
  std::string s(static_cast<size_t>(n), '\0');
  std::snprintf(s.data(), s.size() + 1, fmt, args...);
  return s;
}

// All lines of a file (throws InputError naming the file when it cannot be opened).
std::vector<std::string> read_lines(const std::string& path);
// A file's whole text (the same errors), and a text's lines as read_lines splits them.
std::string read_text(const std::string& path);
std::vector<std::string> split_lines(const std::string& text);

// The problems of one input file, so that a reader reports all of them at once: check() runs a step and records
// its InputError instead of stopping; finish() throws one snvc::Error with every message, one per line (the first
// kMaxListed, then how many more), and a count: "FILE:3: ...\nFILE:7: ...\n(2 problems in FILE)". A single
// problem is thrown as it was.
class Problems {
 public:
  static constexpr size_t kMaxListed = 20;
  explicit Problems(std::string path) : path_(std::move(path)) {}
  template <class F>
  bool check(F&& step) {
    try {
      step();
      return true;
    } catch (const InputError& e) {
      messages_.emplace_back(e.what());
      return false;
    }
  }
  void add(const InputError& e) { messages_.emplace_back(e.what()); }
  bool empty() const { return messages_.empty(); }
  void finish() const;

 private:
  std::string path_;
  std::vector<std::string> messages_;
};

}  // namespace snvc::kitti::detail
