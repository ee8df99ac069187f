// Small text helpers shared by the KITTI readers and writers.
#pragma once
#include <string>
#include <vector>

namespace snvc::kitti::detail {

// Whitespace-separated tokens of one line (spaces, tabs, a trailing '\r').
std::vector<std::string> split_ws(const std::string& line);

// Strict number parse: the whole token must be a decimal number (no hexadecimal, inf or nan) within the range of a
// double (subnormals are kept), else InputError(file, line, what) saying which.
double parse_number(const std::string& token, const std::string& file, int line, const std::string& what);

// All lines of a file (throws InputError naming the file when it cannot be opened).
std::vector<std::string> read_lines(const std::string& path);
// A file's whole text (the same errors), and a text's lines as read_lines splits them.
std::string read_text(const std::string& path);
std::vector<std::string> split_lines(const std::string& text);

}  // namespace snvc::kitti::detail
