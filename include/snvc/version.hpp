#pragma once
namespace snvc {
inline constexpr const char* kVersion = "0.1.0";
}
