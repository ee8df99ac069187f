#include "kitti/text.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "snvc/error.hpp"

namespace snvc::kitti::detail {

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n') {
      if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
    } else {
      cur.push_back(ch);
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

namespace {

// Decimal syntax only: [+-] digits [. digits] [(e|E) [+-] digits], at least one digit before the exponent.
// strtod alone also takes hexadecimal floats ("0x1p-1"), "inf", "nan" and "infinity".
bool is_decimal(const std::string& t) {
  size_t i = 0;
  const size_t n = t.size();
  auto digits = [&] {
    const size_t b = i;
    while (i < n && t[i] >= '0' && t[i] <= '9') ++i;
    return i - b;
  };
  if (i < n && (t[i] == '+' || t[i] == '-')) ++i;
  size_t mantissa = digits();
  if (i < n && t[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < n && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < n && (t[i] == '+' || t[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  return i == n;
}

}  // namespace

double parse_number(const std::string& token, const std::string& file, int line, const std::string& what) {
  if (!is_decimal(token)) throw InputError(file, line, what + ": '" + token + "' is not a decimal number");
  errno = 0;
  const double v = std::strtod(token.c_str(), nullptr);
  // ERANGE also flags underflow (1e-320 is a subnormal, 1e-400 rounds to 0): such values are taken as they are.
  if (errno == ERANGE && std::isinf(v))
    throw InputError(file, line, what + ": '" + token + "' is out of range (beyond +-1.8e308)");
  return v;
}

std::vector<std::string> read_lines(const std::string& path) { return split_lines(read_text(path)); }

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, 0, "read error");
  return ss.str();
}

std::vector<std::string> split_lines(const std::string& text) {
  // as std::getline: '\n' ends a line, a last line without one still counts, nothing after a final '\n'
  std::vector<std::string> lines;
  size_t b = 0;
  while (b < text.size()) {
    const size_t e = text.find('\n', b);
    if (e == std::string::npos) {
      lines.push_back(text.substr(b));
      break;
    }
    lines.push_back(text.substr(b, e - b));
    b = e + 1;
  }
  return lines;
}

void Problems::finish() const {
  if (messages_.empty()) return;
  if (messages_.size() == 1) throw Error(messages_[0]);
  std::string text;
  for (size_t i = 0; i < messages_.size() && i < kMaxListed; ++i) text += messages_[i] + "\n";
  if (messages_.size() > kMaxListed) text += "... and " + std::to_string(messages_.size() - kMaxListed) + " more\n";
  throw Error(text + "(" + std::to_string(messages_.size()) + " problems in " + path_ + ")");
}

}  // namespace snvc::kitti::detail
