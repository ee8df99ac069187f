#include "snvc/model/config.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "config_json.hpp"
#include "snvc/error.hpp"

namespace snvc::model {

namespace {

void require(bool ok, const std::string& msg) {
  if (!ok) throw Error("model config: " + msg);
}

}  // namespace

int Config::coord_blocks() const {
  // The coordinate head halves the (L, W) map 1 + num_ds times down to 6 x 4: N_l = 6 * 2^(1 + num_ds).
  int n = grid[2], halvings = 0;
  while (n > 6 && n % 2 == 0) n /= 2, ++halvings;
  return halvings - 1;
}

void Config::validate() const {
  const int nh = grid[0], nw = grid[1], nl = grid[2];
  require(crop > 0 && crop % 32 == 0, "crop must be a positive multiple of 32 (HRNet's deepest branch is crop/32), got " +
                                          std::to_string(crop));
  for (int i = 0; i < 3; ++i)
    require(grid[i] > 0 && grid[i] % 16 == 0,
            "every grid dimension must be divisible by 16 (the 3D hourglass halves it 4 times), got grid [" +
                std::to_string(nh) + ", " + std::to_string(nw) + ", " + std::to_string(nl) + "]");
  require(nw > 16, "N_w must exceed 16 (smaller grids switch to a different hourglass module), got " + std::to_string(nw));
  require(2 * nl == 3 * nw, "N_w : N_l must be 2 : 3 so that the coordinate head ends on a 6x4 map, got " +
                                std::to_string(nw) + " : " + std::to_string(nl));
  int n = nl, halvings = 0;
  while (n > 6 && n % 2 == 0) n /= 2, ++halvings;
  require(n == 6 && halvings >= 1, "N_l must be 6 * 2^k (k >= 1), e.g. 48, 96, 192; got " + std::to_string(nl));
  require(dim > 0 && hrnet_width > 0 && hrnet_blocks > 0, "dim, hrnet_width and hrnet_blocks must be positive");
  for (int m : hrnet_modules) require(m > 0, "hrnet_modules entries must be positive");
  require(norm == "bn" || norm == "gn", "norm must be \"bn\" or \"gn\", got \"" + norm + "\"");
  if (norm == "gn") {
    require(gn_groups > 0 && dim % gn_groups == 0 && (2 * dim) % gn_groups == 0,
            "GroupNorm needs dim and 2*dim divisible by gn_groups (" + std::to_string(gn_groups) + "), dim is " +
                std::to_string(dim));
    require(64 % gn_groups == 0 && 128 % gn_groups == 0, "GroupNorm needs 64 and 128 (BEV widths) divisible by gn_groups");
  }
  require(num_parts >= 1 && num_parts <= 9, "num_parts must be 1..9 (the 9 parts are the centre and the 8 BEV corners; refining with all parts needs 9)");
  for (int i = 0; i < 2; ++i) {
    require(x_range[0] < x_range[1] && y_range[0] < y_range[1] && z_range[0] < z_range[1],
            "x/y/z ranges must be increasing intervals");
  }
  for (double g : grid_range) require(g > 0 && std::isfinite(g), "grid_range entries must be positive");
  for (double s : img_std) require(s > 0, "img_std entries must be positive");
}

Config Config::preset_named(const std::string& name) {
  Config c;
  if (name == "paper") {
    c.preset = "paper";
  } else if (name == "tiny") {
    c.preset = "tiny";
    c.crop = 128;
    c.grid = {16, 32, 48};
    c.dim = 16;
    c.hrnet_width = 16;
  } else {
    throw Error("unknown preset '" + name + "' (available: paper, tiny)");
  }
  c.validate();
  return c;
}

Config Config::from_json(const std::string& text, const std::string& where) {
  const nlohmann::json j = detail::parse_config(text, where);
  detail::ConfigReader reader(j, where);
  auto get = [&](const char* key, auto& dst) { reader.get(key, dst); };
  Config c;
  get("model", c.model);
  if (c.model != "snvc-va" && c.model != "snvc-vs")
    throw Error(where + ": model config is for \"" + c.model + "\", expected \"snvc-va\" or \"snvc-vs\"");
  get("preset", c.preset);
  get("crop", c.crop);
  get("grid", c.grid);
  get("x_range", c.x_range);
  get("y_range", c.y_range);
  get("z_range", c.z_range);
  get("grid_range", c.grid_range);
  get("dim", c.dim);
  get("hrnet_width", c.hrnet_width);
  get("hrnet_modules", c.hrnet_modules);
  get("hrnet_blocks", c.hrnet_blocks);
  get("norm", c.norm);
  get("gn_groups", c.gn_groups);
  get("num_parts", c.num_parts);
  get("img_mean", c.img_mean);
  get("img_std", c.img_std);
  reader.finish();
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  return c;
}

std::string Config::to_json() const {
  nlohmann::json j{{"model", model}, {"preset", preset}, {"crop", crop}, {"grid", grid},
                   {"x_range", x_range}, {"y_range", y_range}, {"z_range", z_range}, {"grid_range", grid_range},
                   {"dim", dim}, {"hrnet_width", hrnet_width}, {"hrnet_modules", hrnet_modules},
                   {"hrnet_blocks", hrnet_blocks}, {"norm", norm}, {"gn_groups", gn_groups},
                   {"num_parts", num_parts}, {"img_mean", img_mean}, {"img_std", img_std}};
  return j.dump();
}

}  // namespace snvc::model
