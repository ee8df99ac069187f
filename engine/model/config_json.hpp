// Reading a model config from the JSON string of a weight file (shared by V-A's and M's configs, and by the
// cascade policy file): parse errors, missing, unknown or mistyped keys and wrong arities become snvc::Error naming
// the file and the key. `noun` says what the JSON is in messages ("model config", "cascade policy"). Internal to
// the engine.
#pragma once
#include <array>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "snvc/error.hpp"

namespace snvc::model::detail {

// Bounds far above any real config (the paper's is ~700 bytes, 3 levels deep) that keep a hostile one cheap.
constexpr size_t kMaxConfigBytes = 1 << 20;
constexpr int kMaxConfigDepth = 8;
constexpr size_t kMaxConfigString = 256;

inline nlohmann::json parse_config(const std::string& text, const std::string& where,
                                   const std::string& noun = "model config") {
  if (text.size() > kMaxConfigBytes)
    throw Error(where + ": " + noun + " is " + std::to_string(text.size()) + " bytes (at most " +
                std::to_string(kMaxConfigBytes) + ")");
  try {
    return nlohmann::json::parse(text, [&](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
      if (depth > kMaxConfigDepth)
        throw Error(where + ": " + noun + " is nested deeper than " + std::to_string(kMaxConfigDepth) + " levels");
      return true;
    });
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(where + ": " + noun + " is not valid JSON: " + e.what());
  }
}

template <class T>
struct is_std_array : std::false_type {};
template <class U, size_t N>
struct is_std_array<std::array<U, N>> : std::true_type {};
template <class T>
struct is_std_vector : std::false_type {};
template <class U, class A>
struct is_std_vector<std::vector<U, A>> : std::true_type {};

// Throws a description of how v fails to be a T exactly: nlohmann's get<> would turn 128.5 into 128, take the
// first 3 of 4 array entries and accept 50 MB strings.
template <class T>
void check_value(const nlohmann::json& v) {
  if constexpr (is_std_array<T>::value) {
    constexpr size_t n = std::tuple_size_v<T>;
    if (!v.is_array() || v.size() != n)
      throw Error("needs an array of " + std::to_string(n) + " values, found " +
                  (v.is_array() ? std::to_string(v.size()) + " values" : std::string(v.type_name())));
    for (const auto& e : v) check_value<typename T::value_type>(e);
  } else if constexpr (is_std_vector<T>::value) {
    if (!v.is_array()) throw Error(std::string("needs an array, found ") + v.type_name());
    for (const auto& e : v) check_value<typename T::value_type>(e);
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw Error(std::string("needs true or false, found ") + v.type_name());
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_integer()) throw Error("needs an integer, found " + v.dump().substr(0, 40));
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!v.is_number()) throw Error(std::string("needs a number, found ") + v.type_name());
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw Error(std::string("needs a string, found ") + v.type_name());
    if (v.get_ref<const std::string&>().size() > kMaxConfigString)
      throw Error("is a string of " + std::to_string(v.get_ref<const std::string&>().size()) + " characters (at most " +
                  std::to_string(kMaxConfigString) + ")");
  }
}

// Reads the keys of one config object; finish() rejects the keys that nobody read.
class ConfigReader {
 public:
  ConfigReader(const nlohmann::json& j, std::string where, std::string noun = "model config")
      : j_(j), where_(std::move(where)), noun_(std::move(noun)) {
    if (!j_.is_object()) throw Error(where_ + ": " + noun_ + " is not a JSON object");
  }

  template <class T>
  void get(const char* key, T& dst) {
    read_.insert(key);
    if (!j_.contains(key)) throw Error(where_ + ": " + noun_ + " lacks \"" + std::string(key) + "\"");
    try {
      check_value<std::decay_t<T>>(j_.at(key));
      dst = j_.at(key).get<std::decay_t<T>>();
    } catch (const std::exception& e) {
      throw Error(where_ + ": " + noun_ + " \"" + std::string(key) + "\" " + e.what());
    }
  }

  // A key that may be present and is not interpreted (provenance records): finish() accepts it.
  void ignore(const char* key) { read_.insert(key); }

  bool has(const char* key) const { return j_.contains(key); }

  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!read_.count(it.key()))
        throw Error(where_ + ": " + noun_ + " has an unknown key \"" + it.key().substr(0, 64) + "\"");
  }

 private:
  const nlohmann::json& j_;
  std::string where_, noun_;
  std::set<std::string> read_;
};

}  // namespace snvc::model::detail
