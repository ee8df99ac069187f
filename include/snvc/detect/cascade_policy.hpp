// The cascade's policy: how much of V's move each of M's boxes takes and how V's disagreement with M lowers its
// score (tools/cascade_policy.py calibrates it on held-out frames and documents the same arithmetic; docs/cascade.md).
//   - a refined box is *uncertain* when M's score < score_below or its depth z > depth_beyond, else *certain*;
//   - x = x_M + w (x_V - x_M), z likewise, ry = wrap_pi(ry_M + w wrap_pi(ry_V - ry_M)), w = blend_certain or
//     blend_uncertain (0 keeps M's box, 1 takes V's); alpha recomputed;
//   - score = score_M * exp(-(d / rescore_tau)^2), d = BEV distance between M's and V's centres in metres
//     (rescore_tau = 0: the score is kept);
//   - with stereo alignment as V: score = score_M * hidden_score for a box that the frame's other detections hide
//     from both cameras (refine::AlignedBox::hidden; optional key, default 1: the score is kept).
// A policy file is JSON: {"format": "snvc-cascade-policy", "version": 1, "budget": "top:6", "score_below": ...,
// "depth_beyond": ..., "blend_certain": ..., "blend_uncertain": ..., "rescore_tau": ...} plus optional provenance
// ("calibration", "m_sha256", "v_sha256", "m_weights", "v_weights") that the engine does not interpret.
#pragma once
#include <string>

#include "snvc/kitti/label.hpp"

namespace snvc::detect {

// Which of a frame's detections V refines (the cascade, `--refine va|vs`), by the paper's "which objects benefit"
// analysis: all; those beyond a depth (z > value metres); the top-K by score; or, in score order, batches while the
// frame's refinement time stays under a budget (value milliseconds; the first batch always runs, later ones only
// if the time so far plus the last batch's fits).
struct RefineBudget {
  enum class Kind { kAll, kBeyond, kTop, kTime } kind = Kind::kAll;
  double value = 0;
  // "all", "beyond:30", "top:5", "time:2000"; snvc::Error naming the text otherwise.
  static RefineBudget parse(const std::string& text);
  std::string str() const;   // in words: "top 6", "beyond 30 m"
  std::string spec() const;  // the text parse() reads back
};


struct CascadePolicy {
  RefineBudget budget;
  double score_below = 0, depth_beyond = 1e9;
  double blend_certain = 1, blend_uncertain = 1;
  double rescore_tau = 0;
  double hidden_score = 1;
  std::string m_weights, v_weights;  // file names the policy was calibrated for (provenance; may be empty)

  // V's box as it is: every refined box takes V's x, z, ry; scores unchanged (the cascade without a policy).
  static CascadePolicy take_v(const RefineBudget& budget);
  // Reads and checks a policy file; snvc::Error naming the file and the key otherwise.
  static CascadePolicy read(const std::string& path);

  // Whether V's result can change box m at all (false for a box whose blend is 0 with rescoring off: the cascade
  // then leaves it out of V's run, which gives the same output for less time).
  bool needs_v(const kitti::Object& m) const;
  // `m` is M's box, `v` the same box as V refined it; returns the box the cascade outputs.
  kitti::Object apply(const kitti::Object& m, const kitti::Object& v) const;
  std::string str() const;
};

}  // namespace snvc::detect
