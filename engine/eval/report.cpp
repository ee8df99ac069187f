#include "snvc/eval/report.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "kitti/text.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/error.hpp"

namespace fs = std::filesystem;

namespace snvc::eval {

namespace {

// The four rows of the table: (metric, is AOS).
struct Row {
  Metric metric;
  bool aos;
  const char* label;  // table row
  const char* key;    // JSON key
  const char* plot;   // devkit plot file suffix
  const char* plot_title;
};
constexpr Row kRows[] = {
    {Metric::kImage, false, "2D bbox", "2d", "detection", "2D bounding box"},
    {Metric::kImage, true, "AOS", "aos", "orientation", "orientation similarity (AOS)"},
    {Metric::kBev, false, "BEV", "bev", "detection_ground", "bird's-eye view"},
    {Metric::kBox3d, false, "3D", "3d", "detection_3d", "3D box"},
};

bool row_evaluated(const ClassResult& c, const Row& row) {
  return row.aos ? c.aos_evaluated : c.evaluated[static_cast<int>(row.metric)];
}

const Curve& row_curve(const ClassResult& c, const Row& row, int d) {
  const auto& cr = c.curves[static_cast<int>(row.metric)][d];
  return row.aos ? cr.aos : cr.precision;
}

std::string reason_not_evaluated(const ClassResult& c, const Row& row, bool aos_valid) {
  const std::string& n = c.spec.name;
  if (row.aos && c.evaluated[0] && !aos_valid) return "AOS: some detection has alpha = -10 (no orientation)";
  switch (row.metric) {
    case Metric::kImage:
      return std::string(row.label) + ": no " + n + " detection with a 2D box (left >= 0)";
    case Metric::kBev:
      return "BEV: no " + n + " detection with x, z != -1000 and w, l > 0";
    case Metric::kBox3d:
      return "3D: no " + n + " detection with x, y, z != -1000 and h, w, l > 0";
  }
  return "";
}

int valid_gt(const ClassResult& c, int d) {
  for (int m = 0; m < kNumMetrics; ++m)
    if (c.evaluated[m]) return c.curves[m][d].n_gt;
  return -1;
}

std::string lower(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

}  // namespace

std::string format_table(const EvalResult& r) {
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "KITTI object evaluation (official devkit rules): %d frames\n", r.frames);
  out += buf;
  for (const auto& c : r.classes) {
    out += "\n";
    const bool any = c.evaluated[0] || c.evaluated[1] || c.evaluated[2];
    if (!any) {
      out += c.spec.name + ": not evaluated (no " + c.spec.name + " detections)\n";
      continue;
    }
    std::snprintf(buf, sizeof buf,
                  "%s (match: overlap > %.2f; valid ground truth: easy %d, moderate %d, hard %d)\n",
                  c.spec.name.c_str(), c.spec.min_overlap, valid_gt(c, 0), valid_gt(c, 1), valid_gt(c, 2));
    out += buf;
    std::snprintf(buf, sizeof buf, "  %-8s | %-26s | %s\n", "", "        AP R11 (%)", "        AP R40 (%)");
    out += buf;
    std::snprintf(buf, sizeof buf, "  %-8s | %8s %8s %8s | %8s %8s %8s\n", "metric", "easy", "moderate",
                  "hard", "easy", "moderate", "hard");
    out += buf;
    std::vector<std::string> notes;
    for (const auto& row : kRows) {
      std::snprintf(buf, sizeof buf, "  %-8s |", row.label);
      out += buf;
      const bool ev = row_evaluated(c, row);
      for (int conv = 0; conv < 2; ++conv) {
        for (int d = 0; d < kNumDifficulties; ++d) {
          if (ev) {
            const Curve& cv = row_curve(c, row, d);
            std::snprintf(buf, sizeof buf, " %8.2f", conv == 0 ? ap_r11(cv) : ap_r40(cv));
          } else {
            std::snprintf(buf, sizeof buf, " %8s", "-");
          }
          out += buf;
        }
        out += conv == 0 ? " |" : "\n";
      }
      if (!ev) notes.push_back(reason_not_evaluated(c, row, r.aos_valid));
    }
    for (const auto& n : notes) out += "  - not evaluated: " + n + "\n";
  }
  return out;
}

std::string format_json(const EvalResult& r, const std::string& gt_dir, const std::string& det_dir,
                        const std::string& split_file) {
  using nlohmann::json;
  json j;
  j["tool"] = "snvc eval";
  j["rules"] = "KITTI object devkit (evaluate_object.cpp, evaluate_object_3d_offline.cpp)";
  j["gt_dir"] = gt_dir;
  j["det_dir"] = det_dir;
  j["split"] = split_file.empty() ? json(nullptr) : json(split_file);
  j["frames"] = r.frames;
  j["aos_valid"] = r.aos_valid;
  j["recall_samples"] = kSamplePoints;
  json classes = json::object();
  for (const auto& c : r.classes) {
    json jc;
    jc["min_overlap"] = c.spec.min_overlap;
    json ngt = json::object();
    for (int d = 0; d < kNumDifficulties; ++d) {
      const int n = valid_gt(c, d);
      ngt[difficulty_name(d)] = n < 0 ? json(nullptr) : json(n);
    }
    jc["valid_ground_truth"] = ngt;
    json metrics = json::object();
    for (const auto& row : kRows) {
      json jm;
      const bool ev = row_evaluated(c, row);
      jm["evaluated"] = ev;
      if (!ev) {
        jm["reason"] = reason_not_evaluated(c, row, r.aos_valid);
      } else {
        json r11 = json::object(), r40 = json::object(), curves = json::object(), rec = json::object(),
             thr = json::object();
        for (int d = 0; d < kNumDifficulties; ++d) {
          const Curve& cv = row_curve(c, row, d);
          const auto& cr = c.curves[static_cast<int>(row.metric)][d];
          r11[difficulty_name(d)] = ap_r11(cv);
          r40[difficulty_name(d)] = ap_r40(cv);
          json arr = json::array();
          for (double v : cv) arr.push_back(std::isfinite(v) ? json(v) : json(nullptr));
          curves[difficulty_name(d)] = arr;
          json ra = json::array();
          for (int t = 0; t < cr.n_thresholds; ++t)
            ra.push_back(std::isfinite(cr.recall[t]) ? json(cr.recall[t]) : json(nullptr));
          rec[difficulty_name(d)] = ra;
          thr[difficulty_name(d)] = cr.thresholds;
        }
        jm["ap_r11"] = r11;
        jm["ap_r40"] = r40;
        jm[row.aos ? "orientation_similarity" : "precision"] = curves;
        jm["recall_at_thresholds"] = rec;
        jm["score_thresholds"] = thr;
      }
      metrics[row.key] = jm;
    }
    jc["metrics"] = metrics;
    classes[c.spec.name] = jc;
  }
  j["classes"] = classes;
  return j.dump(2) + "\n";
}

void write_json(const EvalResult& r, const std::string& path, const std::string& gt_dir,
                const std::string& det_dir, const std::string& split_file) {
  util::write_atomically(path, format_json(r, gt_dir, det_dir, split_file));
}

std::vector<std::string> write_plots(const EvalResult& r, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError(dir, 0, "cannot create plot folder");
  std::vector<std::string> written;
  const cv::Scalar kColours[kNumDifficulties] = {{60, 160, 40}, {200, 120, 30}, {40, 40, 210}};  // BGR
  for (const auto& c : r.classes) {
    for (const auto& row : kRows) {
      if (!row_evaluated(c, row)) continue;
      const std::string base = (fs::path(dir) / (lower(c.spec.name) + "_" + row.plot)).string();
      // Plot data in the devkit's layout.
      std::string text;
      char buf[160];
      for (int i = 0; i < kSamplePoints; ++i) {
        std::snprintf(buf, sizeof buf, "%f %f %f %f\n", i / (kSamplePoints - 1.0), row_curve(c, row, 0)[i],
                      row_curve(c, row, 1)[i], row_curve(c, row, 2)[i]);
        text += buf;
      }
      util::write_atomically(base + ".txt", text);
      written.push_back(base + ".txt");

      // The picture: axes [0,1] x [0,1], grid every 0.1, one polyline per difficulty over recall i/40.
      const int W = 700, H = 520, L = 70, R = 20, T = 40, B = 100;
      cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
      auto px = [&](double x, double y) {
        return cv::Point(static_cast<int>(std::lround(L + x * (W - L - R))),
                         static_cast<int>(std::lround(H - B - y * (H - T - B))));
      };
      for (int k = 0; k <= 10; ++k) {
        const double v = k / 10.0;
        cv::line(img, px(v, 0), px(v, 1), cv::Scalar(225, 225, 225), 1);
        cv::line(img, px(0, v), px(1, v), cv::Scalar(225, 225, 225), 1);
        std::snprintf(buf, sizeof buf, "%.1f", v);
        cv::putText(img, buf, px(v, 0) + cv::Point(-12, 20), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
        cv::putText(img, buf, px(0, v) + cv::Point(-32, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
      cv::rectangle(img, px(0, 1), px(1, 0), cv::Scalar(0, 0, 0), 1);
      cv::putText(img, "Recall", cv::Point(W / 2 - 25, H - B + 42), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      cv::putText(img, row.aos ? "Orientation similarity" : "Precision", cv::Point(5, T - 15),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      const std::string title = c.spec.name + ": " + row.plot_title;
      cv::putText(img, title, cv::Point(W / 2 - 4 * static_cast<int>(title.size()), 22),
                  cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      for (int d = 0; d < kNumDifficulties; ++d) {
        const Curve& cv_ = row_curve(c, row, d);
        std::vector<cv::Point> pts;
        for (int i = 0; i < kSamplePoints; ++i)
          pts.push_back(
              px(i / (kSamplePoints - 1.0), std::isfinite(cv_[i]) ? std::clamp(cv_[i], 0.0, 1.0) : 0.0));
        cv::polylines(img, pts, false, kColours[d], 2, cv::LINE_AA);
        std::snprintf(buf, sizeof buf, "%s R11 %.2f R40 %.2f", difficulty_name(d), ap_r11(cv_), ap_r40(cv_));
        const cv::Point at(15 + 225 * d + (d == 2 ? 30 : 0), H - 18);  // legend row under the plot
        cv::line(img, at + cv::Point(0, -4), at + cv::Point(20, -4), kColours[d], 2, cv::LINE_AA);
        cv::putText(img, buf, at + cv::Point(24, 0), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                    cv::LINE_AA);
      }
      if (!cv::imwrite(base + ".png", img)) throw InputError(base + ".png", 0, "cannot write PNG");
      written.push_back(base + ".png");
    }
  }
  return written;
}

}  // namespace snvc::eval
