#include "snvc/detect/cascade_policy.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "model/config_json.hpp"
#include "snvc/error.hpp"
#include "kitti/text.hpp"
#include "snvc/geometry/angles.hpp"

namespace snvc::detect {

RefineBudget RefineBudget::parse(const std::string& text) {
  RefineBudget b;
  if (text == "all") return b;
  const size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  char* end = nullptr;
  const std::string num = colon == std::string::npos ? "" : text.substr(colon + 1);
  b.value = std::strtod(num.c_str(), &end);
  const bool number = !num.empty() && end == num.c_str() + num.size() && std::isfinite(b.value) && b.value >= 0;
  if (kind == "beyond" && number)
    b.kind = Kind::kBeyond;
  else if (kind == "top" && number && b.value >= 1 && b.value == std::floor(b.value))
    b.kind = Kind::kTop;
  else if (kind == "time" && number && b.value > 0)
    b.kind = Kind::kTime;
  else
    throw Error("refine budget '" + text + "' is not all, beyond:METRES, top:K or time:MILLISECONDS");
  return b;
}

std::string RefineBudget::spec() const {
  char buf[64];
  switch (kind) {
    case Kind::kAll: return "all";
    case Kind::kBeyond: std::snprintf(buf, sizeof buf, "beyond:%.17g", value); return buf;
    case Kind::kTop: std::snprintf(buf, sizeof buf, "top:%.17g", value); return buf;
    case Kind::kTime: std::snprintf(buf, sizeof buf, "time:%.17g", value); return buf;
  }
  return "?";
}

std::string RefineBudget::str() const {
  char buf[64];
  switch (kind) {
    case Kind::kAll: return "all";
    case Kind::kBeyond: std::snprintf(buf, sizeof buf, "beyond %g m", value); return buf;
    case Kind::kTop: std::snprintf(buf, sizeof buf, "top %g", value); return buf;
    case Kind::kTime: std::snprintf(buf, sizeof buf, "%g ms per frame", value); return buf;
  }
  return "?";
}


CascadePolicy CascadePolicy::take_v(const RefineBudget& budget) {
  CascadePolicy p;
  p.budget = budget;
  return p;
}

CascadePolicy CascadePolicy::read(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path, 0, std::filesystem::exists(path, ec) ? "cascade policy is not a regular file"
                                                                : "cascade policy not found");
  if (std::filesystem::file_size(path, ec) > model::detail::kMaxConfigBytes)
    throw InputError(path, 0, "cascade policy is larger than 1 MiB");
  const std::string text = kitti::detail::read_text(path);
  const auto j = model::detail::parse_config(text, path, "cascade policy");
  model::detail::ConfigReader r(j, path, "cascade policy");
  std::string format, budget;
  int version = 0;
  CascadePolicy p;
  r.get("format", format);
  if (format != "snvc-cascade-policy")
    throw Error(path + ": cascade policy \"format\" is \"" + format + "\", not \"snvc-cascade-policy\"");
  r.get("version", version);
  if (version != 1) throw Error(path + ": cascade policy version " + std::to_string(version) + " (this snvc reads 1)");
  r.get("budget", budget);
  try {
    p.budget = RefineBudget::parse(budget);
  } catch (const Error& e) {
    throw Error(path + ": cascade policy \"budget\": " + e.what());
  }
  r.get("score_below", p.score_below);
  r.get("depth_beyond", p.depth_beyond);
  r.get("blend_certain", p.blend_certain);
  r.get("blend_uncertain", p.blend_uncertain);
  r.get("rescore_tau", p.rescore_tau);
  if (r.has("hidden_score")) r.get("hidden_score", p.hidden_score);
  if (r.has("m_weights")) r.get("m_weights", p.m_weights);
  if (r.has("v_weights")) r.get("v_weights", p.v_weights);
  for (const char* k : {"calibration", "m_sha256", "v_sha256"}) r.ignore(k);
  r.finish();
  auto bad = [&](const char* key, const char* why) {
    throw Error(path + ": cascade policy \"" + std::string(key) + "\" " + why);
  };
  if (!std::isfinite(p.score_below)) bad("score_below", "is not finite");
  if (!std::isfinite(p.depth_beyond)) bad("depth_beyond", "is not finite");
  if (!(p.blend_certain >= 0 && p.blend_certain <= 1)) bad("blend_certain", "is not in [0, 1]");
  if (!(p.blend_uncertain >= 0 && p.blend_uncertain <= 1)) bad("blend_uncertain", "is not in [0, 1]");
  if (!(p.rescore_tau >= 0 && std::isfinite(p.rescore_tau))) bad("rescore_tau", "is not a finite number >= 0");
  if (!(p.hidden_score >= 0 && p.hidden_score <= 1)) bad("hidden_score", "is not in [0, 1]");
  return p;
}

namespace {
bool uncertain(const CascadePolicy& p, const kitti::Object& m) {
  return m.score.value_or(1.0) < p.score_below || m.z > p.depth_beyond;
}
}  // namespace

bool CascadePolicy::needs_v(const kitti::Object& m) const {
  return (uncertain(*this, m) ? blend_uncertain : blend_certain) > 0 || (rescore_tau > 0 && m.score) ||
         (hidden_score < 1 && m.score);
}

kitti::Object CascadePolicy::apply(const kitti::Object& m, const kitti::Object& v) const {
  kitti::Object o = m;
  const double w = uncertain(*this, m) ? blend_uncertain : blend_certain;
  o.x = m.x + w * (v.x - m.x);
  o.z = m.z + w * (v.z - m.z);
  o.ry = geometry::wrap_pi(m.ry + w * geometry::wrap_pi(v.ry - m.ry));
  o.alpha = geometry::alpha_of(o.x, o.z, o.ry);
  if (rescore_tau > 0 && m.score) {
    const double d = std::hypot(v.x - m.x, v.z - m.z) / rescore_tau;
    o.score = *m.score * std::exp(-d * d);
  }
  return o;
}

std::string CascadePolicy::str() const {
  char buf[320];
  std::snprintf(buf, sizeof buf, "budget %s, uncertain below score %g or beyond %g m, blend %g / %g, rescore tau %g m",
                budget.str().c_str(), score_below, depth_beyond, blend_certain, blend_uncertain, rescore_tau);
  std::string s = buf;
  if (hidden_score != 1) {
    std::snprintf(buf, sizeof buf, ", hidden boxes' score x %g", hidden_score);
    s += buf;
  }
  return s;
}

}  // namespace snvc::detect
