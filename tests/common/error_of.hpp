// The message of the snvc::Error that f throws, or "" when it throws none (tests check what an error says).
#pragma once
#include <functional>
#include <string>

#include "snvc/error.hpp"

namespace test {

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const snvc::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace test
