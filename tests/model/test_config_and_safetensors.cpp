// Model config validation and the safetensors reader's defences against malformed files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "snvc/error.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/safetensors.hpp"

using namespace snvc;
using model::Config;
using model::SafeTensors;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::vector<uint8_t> file_bytes(const std::string& header, const std::vector<uint8_t>& data) {
  std::string s;
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  s += header;
  s.append(data.begin(), data.end());
  return std::vector<uint8_t>(s.begin(), s.end());
}

}  // namespace

TEST(ModelConfig, PresetsAreValidAndDeriveTheGeneralisedNumbers) {
  auto paper = Config::preset_named("paper");
  EXPECT_EQ(paper.bev_channels(), 256);  // the official hard-coded conv5 input
  EXPECT_EQ(paper.coord_blocks(), 4);    // int(4 - log2(192/192))
  EXPECT_EQ(paper.feat_size(), 128);
  EXPECT_EQ(paper.voxel_channels(), 64);
  auto tiny = Config::preset_named("tiny");
  EXPECT_EQ(tiny.bev_channels(), 16 * 16 / 4);
  EXPECT_EQ(tiny.coord_blocks(), 2);  // int(4 - log2(192/48))
  Config mid = paper;
  mid.grid = {16, 64, 96};
  mid.validate();
  EXPECT_EQ(mid.coord_blocks(), 3);
  EXPECT_NE(error_of([] { Config::preset_named("huge"); }).find("unknown preset"), std::string::npos);
}

TEST(ModelConfig, RejectsWhatTheArchitectureCannotRun) {
  Config c = Config::preset_named("tiny");
  c.grid = {16, 32, 40};
  EXPECT_NE(error_of([&] { c.validate(); }).find("divisible by 16"), std::string::npos);
  c.grid = {16, 32, 64};
  EXPECT_NE(error_of([&] { c.validate(); }).find("2 : 3"), std::string::npos);
  c.grid = {16, 16, 24};
  EXPECT_NE(error_of([&] { c.validate(); }).find("16"), std::string::npos);
  c = Config::preset_named("tiny");
  c.norm = "gn";
  c.gn_groups = 32;  // dim 16 cannot hold 32 groups
  EXPECT_NE(error_of([&] { c.validate(); }).find("gn_groups"), std::string::npos);
  c.norm = "ln";
  EXPECT_NE(error_of([&] { c.validate(); }).find("norm"), std::string::npos);
}

TEST(ModelConfig, JsonRoundTripAndErrors) {
  Config c = Config::preset_named("tiny");
  Config d = Config::from_json(c.to_json(), "x");
  EXPECT_EQ(d.to_json(), c.to_json());
  EXPECT_NE(error_of([] { Config::from_json("{", "w.safetensors"); }).find("w.safetensors: model config is not valid JSON"),
            std::string::npos);
  auto j = c.to_json();
  j.replace(j.find("\"dim\""), 5, "\"dimm\"");
  EXPECT_NE(error_of([&] { Config::from_json(j, "w"); }).find("lacks \"dim\""), std::string::npos);
  // V-S shares the keys; "model" says which network, and survives the round trip.
  EXPECT_FALSE(c.sampled());
  Config vs = c;
  vs.model = "snvc-vs";
  const Config e = Config::from_json(vs.to_json(), "vs");
  EXPECT_TRUE(e.sampled());
  EXPECT_EQ(e.to_json(), vs.to_json());
  auto m = c.to_json();
  m.replace(m.find("snvc-va"), 7, "snvc-m");
  EXPECT_NE(error_of([&] { Config::from_json(m, "w"); }).find("is for \"snvc-m\", expected \"snvc-va\" or \"snvc-vs\""),
            std::string::npos);
}

// The format's own rules (huggingface/safetensors, "Format"), each once accepted: unique names, integer shapes and
// offsets, offsets that tile the data section, byte counts that cannot wrap, a header of '{' ... '}' + spaces.
TEST(SafeTensorsFile, EnforcesTheFormatsRules) {
  const std::vector<uint8_t> eight(8, 0), four(4, 0), none;
  auto bad = [](const std::string& header, const std::vector<uint8_t>& data) {
    return error_of([&] { SafeTensors::parse(file_bytes(header, data), "w.st"); });
  };
  const std::string t4 = R"("t":{"dtype":"F32","shape":[1],"data_offsets":[0,4]})";
  EXPECT_EQ(bad("{" + t4 + "}  ", four), "");  // well-formed, space padding
  EXPECT_NE(bad("{" + t4 + "," + t4 + "}", four).find("w.st: tensor 't' appears twice"), std::string::npos)
      << bad("{" + t4 + "," + t4 + "}", four);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[1.5],"data_offsets":[0,4]}})", four).find("non-negative integer"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[1],"data_offsets":[0.0,4]}})", four).find("data_offsets[0] must"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":["1"],"data_offsets":[0,4]}})", four).find("non-negative integer"),
            std::string::npos);
  // 2^62 F32 values = 2^64 bytes, which wrapped to a 0-byte range and passed
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[4611686018427387904],"data_offsets":[0,0]}})", none)
                .find("tensor 't': shape [4611686018427387904] is too large"),
            std::string::npos)
      << bad(R"({"t":{"dtype":"F32","shape":[4611686018427387904],"data_offsets":[0,0]}})", none);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[65536,65536,65536,65536],"data_offsets":[0,0]}})", none)
                .find("too large"),
            std::string::npos);
  std::string nul = "{" + t4 + "}";
  nul += std::string(3, '\0');
  EXPECT_NE(bad(nul, four).find("NUL byte"), std::string::npos);
  EXPECT_NE(bad("{" + t4 + "}\n", four).find("padding other than spaces"), std::string::npos);
  EXPECT_NE(bad(" {" + t4 + "}", four).find("does not start with '{'"), std::string::npos);
  EXPECT_NE(bad("{" + t4 + "}", eight).find("4 bytes after the last tensor"), std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", eight).find("4 unused bytes before"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":1}})", four).find("keys other than"),
            std::string::npos);
  EXPECT_NE(bad("{\"__metadata__\":{\"a\":" + std::string(100, '[') + std::string(100, ']') + "}}", none)
                .find("nested deeper"),
            std::string::npos);
  // a million-deep nesting is refused at depth 5, without building it
  EXPECT_NE(bad(std::string(1000000, '[') , none).find("does not start"), std::string::npos);
  EXPECT_NE(bad("{\"a\":" + std::string(1000000, '[') + "}", none).find("nested deeper"), std::string::npos);
}

TEST(SafeTensorsFile, ReadRefusesFoldersPipesAndMissingFiles) {
  const std::string dir = ::testing::TempDir() + "st_dir_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  EXPECT_NE(error_of([&] { SafeTensors::read(dir); }).find(dir + ": is a folder, not a weight file"),
            std::string::npos);
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(error_of([&] { SafeTensors::read(fifo); }).find("is not a regular file"), std::string::npos);
  EXPECT_NE(error_of([&] { SafeTensors::read(dir + "/none.safetensors"); }).find("no such file"), std::string::npos);
  std::ofstream(dir + "/short.safetensors") << "abc";
  EXPECT_NE(error_of([&] { SafeTensors::read(dir + "/short.safetensors"); }).find("not a safetensors file (3 bytes)"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

// Each of these was accepted (nlohmann's get<> truncates 128.5, takes the first 3 of 4 entries, ignores unknown keys).
TEST(ModelConfig, JsonIsStrict) {
  const std::string ok = Config::preset_named("tiny").to_json();
  auto with = [&](const std::string& key, const std::string& value) {
    auto j = nlohmann::json::parse(ok);
    j[key] = nlohmann::json::parse(value);
    return error_of([&] { Config::from_json(j.dump(), "w.st"); });
  };
  EXPECT_EQ(error_of([&] { Config::from_json(ok, "w.st"); }), "");
  EXPECT_NE(with("colour", "1").find("w.st: model config has an unknown key \"colour\""), std::string::npos);
  EXPECT_NE(with("grid_range", "[3.1, 3.81, 5.73, 1]").find("\"grid_range\" needs an array of 3 values, found 4"),
            std::string::npos)
      << with("grid_range", "[3.1, 3.81, 5.73, 1]");
  EXPECT_NE(with("crop", "128.5").find("\"crop\" needs an integer"), std::string::npos);
  EXPECT_NE(with("grid", "[16, 32.0, 48]").find("\"grid\" needs an integer"), std::string::npos);
  EXPECT_NE(with("norm", "true").find("\"norm\" needs a string"), std::string::npos);
  EXPECT_NE(with("preset", "\"" + std::string(50000, 'p') + "\"").find("is a string of 50000 characters"),
            std::string::npos);
  EXPECT_NE(with("img_mean", "[0.5, [0.5], 0.5]").find("needs a number"), std::string::npos);
  std::string deep = ok;
  deep.insert(deep.size() - 1, ",\"x\":" + std::string(1000000, '['));
  EXPECT_NE(error_of([&] { Config::from_json(deep, "w.st"); }).find("nested deeper than 8"), std::string::npos);
  EXPECT_NE(error_of([&] { Config::from_json(std::string(2 << 20, ' '), "w.st"); }).find("at most 1048576"),
            std::string::npos);
  EXPECT_NE(error_of([&] { Config::from_json("[1]", "w.st"); }).find("not a JSON object"), std::string::npos);
}

TEST(SafeTensorsFile, WriteReadRoundTrip) {
  const std::string path = ::testing::TempDir() + "st_" + std::to_string(::getpid()) + ".safetensors";
  model::write_safetensors(path, {{"a.weight", {{2, 3}, {1, 2, 3, 4, 5, 6}}}, {"b", {{1}, {-7.5f}}}},
                           {{"snvc_config", "{}"}});
  auto st = SafeTensors::read(path);
  EXPECT_EQ(st.metadata().at("snvc_config"), "{}");
  EXPECT_EQ(st.info("a.weight").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(st.floats("a.weight"), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(st.floats("b"), (std::vector<float>{-7.5f}));
  EXPECT_NE(error_of([&] { st.floats("c"); }).find("missing tensor 'c'"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(SafeTensorsFile, RejectsMalformedFiles) {
  const std::vector<uint8_t> eight(8, 0);
  auto bad = [](const std::string& header, const std::vector<uint8_t>& data) {
    return error_of([&] { SafeTensors::parse(file_bytes(header, data), "w.st"); });
  };
  EXPECT_NE(error_of([] { SafeTensors::parse({1, 2, 3}, "w.st"); }).find("not a safetensors"), std::string::npos);
  // Header length beyond the file.
  auto b = file_bytes("{}", {});
  b[0] = 200;
  EXPECT_NE(error_of([&] { SafeTensors::parse(b, "w.st"); }).find("truncated"), std::string::npos);
  // Oversized header length.
  std::vector<uint8_t> huge(16, 0);
  huge[4] = 1;  // 2^32
  EXPECT_NE(error_of([&] { SafeTensors::parse(huge, "w.st"); }).find("exceeds"), std::string::npos);
  EXPECT_NE(bad("{not json", {}).find("not valid JSON"), std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}})", eight).find("outside"),
            std::string::npos);  // truncated data
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", eight).find("bytes for 3"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"u":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                eight)
                .find("overlap"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"Q7","shape":[1],"data_offsets":[0,1]}})", eight).find("unknown dtype"),
            std::string::npos);
  EXPECT_NE(bad(R"({"t":{"dtype":"F32","shape":[-1],"data_offsets":[0,0]}})", eight).find("negative"),
            std::string::npos);
  // NaN values are rejected when read, naming the tensor.
  float nan = std::nanf("");
  std::vector<uint8_t> nanbytes(4);
  std::memcpy(nanbytes.data(), &nan, 4);
  auto st = SafeTensors::parse(file_bytes(R"({"w.nan":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", nanbytes), "w.st");
  EXPECT_NE(error_of([&] { st.floats("w.nan"); }).find("'w.nan' holds a non-finite"), std::string::npos);
  auto i64 = SafeTensors::parse(file_bytes(R"({"n":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})", eight), "w.st");
  EXPECT_NE(error_of([&] { i64.floats("n"); }).find("expected F32"), std::string::npos);
}
