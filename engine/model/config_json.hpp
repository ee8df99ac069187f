// Reading a model config from the JSON string of a weight file (shared by V-A's and M's configs): parse errors and
// missing or mistyped keys become snvc::Error naming the file and the key. Internal to engine/model.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>

#include "snvc/error.hpp"

namespace snvc::model::detail {

inline nlohmann::json parse_config(const std::string& text, const std::string& where) {
  try {
    return nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw Error(where + ": model config is not valid JSON: " + e.what());
  }
}

template <class T>
void get_key(const nlohmann::json& j, const char* key, T& dst, const std::string& where) {
  if (!j.contains(key)) throw Error(where + ": model config lacks \"" + std::string(key) + "\"");
  try {
    dst = j.at(key).get<std::decay_t<T>>();
  } catch (const std::exception& e) {
    throw Error(where + ": model config \"" + std::string(key) + "\" has the wrong type: " + e.what());
  }
}

}  // namespace snvc::model::detail
