// File helpers shared across the engine.
#pragma once
#include <string>

namespace snvc::util {

// Writes `data` to path via a temporary file in the same folder and a rename: readers never see a half-written file.
void write_atomically(const std::string& path, const std::string& data);

}  // namespace snvc::util
