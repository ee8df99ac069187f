// The weight reader against the tensor lists the PyTorch reference expects for each config
// (tests/model/fixtures/expected_tensors/*.tsv, written by tools/snvc_ref): the engine must consume exactly those
// names and shapes, and name the first missing, misshapen, surplus or non-finite tensor.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/model/vernier_net.hpp"

using namespace snvc;

namespace {

struct Expected {
  std::string config_json;
  std::map<std::string, model::NamedTensor> tensors;
};

Expected read_tsv(const std::string& name) {
  const std::string path = std::string(SNVC_SOURCE_DIR) + "/tests/model/fixtures/expected_tensors/" + name + ".tsv";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  Expected e;
  std::string line;
  while (std::getline(in, line)) {
    const auto tab = line.find('\t');
    if (tab == std::string::npos) continue;
    const std::string key = line.substr(0, tab), val = line.substr(tab + 1);
    if (key == "# snvc_config") {
      e.config_json = val;
      continue;
    }
    model::NamedTensor t;
    std::stringstream ss(val);
    std::string d;
    int64_t n = 1;
    while (std::getline(ss, d, ',')) t.shape.push_back(std::stoll(d)), n *= t.shape.back();
    // Small finite values; variances positive so BN folding is defined.
    t.values.assign(static_cast<size_t>(n), key.find("running_var") != std::string::npos ? 1.0f : 0.01f);
    e.tensors[key] = std::move(t);
  }
  return e;
}

std::string write_temp(const Expected& e, const std::string& tag) {
  const std::string path = ::testing::TempDir() + "snvc_w_" + std::to_string(::getpid()) + "_" + tag + ".safetensors";
  model::write_safetensors(path, e.tensors, {{"snvc_config", e.config_json}});
  return path;
}

std::string build_error(const Expected& e, const std::string& tag) {
  const std::string path = write_temp(e, tag);
  std::string msg;
  try {
    auto st = model::SafeTensors::read(path);
    auto cfg = model::Config::from_json(st.metadata().at("snvc_config"), path);
    model::VernierNet net(test::context(), cfg, st, 1);
  } catch (const Error& err) {
    msg = err.what();
  }
  std::filesystem::remove(path);
  return msg;
}

}  // namespace

TEST(WeightLoading, ConsumesExactlyTheReferenceTensorLists) {
  for (const char* name : {"tiny_bn", "tiny_gn", "custom_gn", "paper_bn"}) {
    SCOPED_TRACE(name);
    const Expected e = read_tsv(name);
    ASSERT_FALSE(e.config_json.empty());
    EXPECT_EQ(build_error(e, name), "");
  }
  test::expect_no_validation_messages(test::context());
}

TEST(WeightLoading, NamesTheFirstBadTensor) {
  const Expected good = read_tsv("tiny_bn");
  Expected missing = good;
  missing.tensors.erase("hg_conv3d.conv10.0.weight");
  EXPECT_NE(build_error(missing, "missing").find("missing tensor 'hg_conv3d.conv10.0.weight'"), std::string::npos);
  Expected shaped = good;
  shaped.tensors["conv5.0.0.weight"].shape = {64, 63, 3, 3};
  shaped.tensors["conv5.0.0.weight"].values.resize(64 * 63 * 9);
  EXPECT_NE(build_error(shaped, "shape").find("'conv5.0.0.weight' has shape [64, 63, 3, 3], the config expects [64, 64, 3, 3]"),
            std::string::npos);
  Expected extra = good;
  extra.tensors["part_reg_head.0.weight"] = {{2}, {0.f, 0.f}};
  EXPECT_NE(build_error(extra, "extra").find("'part_reg_head.0.weight' is not part of this model"), std::string::npos);
  Expected nan = good;
  nan.tensors["coord_head.1.conv2.weight"].values[5] = std::nanf("");
  EXPECT_NE(build_error(nan, "nan").find("'coord_head.1.conv2.weight' holds a non-finite value"), std::string::npos);
  Expected mismatch = good;
  mismatch.config_json.replace(mismatch.config_json.find("\"dim\": 16"), 9, "\"dim\": 32");
  EXPECT_NE(build_error(mismatch, "config").find("the config expects"), std::string::npos);
}
