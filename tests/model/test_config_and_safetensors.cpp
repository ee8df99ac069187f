// Model config validation and the safetensors reader's defences against malformed files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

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
