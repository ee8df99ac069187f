// Multi-object tracking metrics for Car on KITTI tracking files (label_02/SSSS.txt layout, snvc/kitti/tracking.hpp),
// computed as TrackEval (github.com/JonathonLuiten/TrackEval, its Kitti2DBox dataset and HOTA / CLEAR / Identity
// metrics) computes them, so that the numbers are the benchmark's:
//  - preprocessing (KITTI's protocol, per frame): ground truth of class Car and Van, tracker rows of class Car, ids
//    >= 0; DontCare ground truth are ignore regions. Tracker boxes matched (Hungarian, similarity >= 0.5) to a Van or
//    to a Car with occlusion > 2 or truncation > 0 are removed, so are unmatched tracker boxes at most 25 px high or
//    more than half inside an ignore region; then only Cars with occlusion <= 2 and truncation 0 stay as ground truth.
//  - HOTA, DetA, AssA, DetRe, DetPr, AssRe, AssPr, LocA: means over alpha = 0.05, 0.10, ..., 0.95 (Luiten et al.
//    2021); CLEAR (MOTA, MOTP, MODA, recall, precision, ID switches, MT/PT/ML, fragmentations) and Identity (IDF1,
//    IDR, IDP) at similarity 0.5. Sequences combine as TrackEval combines them (sums, HOTA_TP-weighted association).
// The similarity is the 2D box IoU (the KITTI benchmark) or, as a 3D variant, the 3D box IoU (box_overlap.hpp).
#pragma once
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "snvc/kitti/tracking.hpp"

namespace snvc::eval {

enum class TrackSimilarity { kBox2d, kBox3d };

struct TrackingSequence {
  std::string name;  // for error messages
  int frames = 0;    // rows must have frame < frames
  std::vector<kitti::TrackedObject> gt, tracker;
};

constexpr int kHotaAlphas = 19;

struct TrackingResult {
  double hota = 0, deta = 0, assa = 0, detre = 0, detpr = 0, assre = 0, asspr = 0, loca = 0;  // alpha means
  std::array<double, kHotaAlphas> hota_alpha{};                                               // per alpha
  double mota = 0, motp = 0, moda = 0, clr_recall = 0, clr_precision = 0;
  long clr_tp = 0, clr_fn = 0, clr_fp = 0, idsw = 0, mt = 0, pt = 0, ml = 0, frag = 0;
  double idf1 = 0, idr = 0, idp = 0;
  long idtp = 0, idfn = 0, idfp = 0;
  long gt_dets = 0, tracker_dets = 0, gt_tracks = 0, tracker_tracks = 0;  // after preprocessing
};

// Every sequence of the seqmap (kitti::read_seqmap): ground truth gt_dir/SSSS.txt (label_02), tracker output tracker_dir/SSSS.txt (both
// must exist; an empty file is a sequence without rows). `only`: the sequences to keep (empty: all).
std::vector<TrackingSequence> load_tracking(const std::string& gt_dir, const std::string& tracker_dir,
                                            const std::string& seqmap, const std::vector<std::string>& only = {});

// Throws snvc::Error naming the sequence for a row outside its frames or an id twice in one frame.
TrackingResult evaluate_tracking(const std::vector<TrackingSequence>& sequences,
                                 TrackSimilarity similarity = TrackSimilarity::kBox2d);

}  // namespace snvc::eval
