// V-A's network input for one proposal, shared by `snvc refine` (batches across frames) and refine::BoxRefiner
// (the cascade, one frame): the geometry of both views, checked, then each view's normalised crop and grid.
#pragma once
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "snvc/error.hpp"

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/config.hpp"
#include "snvc/util/image_io.hpp"

namespace snvc::refine::detail {

// rgb[v]: 8-bit RGB image of view v (0 left / P2, 1 right / P3). Returns why the box cannot be refined ("behind
// the camera (left view)", ...) and writes nothing, or "" after writing view[v], crops[v] (3 S^2 floats),
// grids[v] (2 P floats) and, when crop_out is given, the 8-bit crops.
inline std::string va_input(const geometry::Box3d& b, const model::Config& cfg, const cv::Mat* const rgb[2],
                            const kitti::Calib& calib, geometry::ViewGeometry view[2], float* const crops[2],
                            float* const grids[2], cv::Mat* crop_out = nullptr) {
  for (int v = 0; v < 2; ++v) {
    view[v] = geometry::view_geometry(b, cfg, calib.P[2 + v]);
    const auto st = geometry::check_view(view[v], rgb[v]->cols, rgb[v]->rows);
    if (st != geometry::ViewStatus::kOk)
      return std::string(geometry::view_status_name(st)) + (v == 0 ? " (left view)" : " (right view)");
  }
  for (int v = 0; v < 2; ++v) {
    const cv::Mat crop = geometry::crop_image(*rgb[v], view[v].affine, cfg.crop);
    geometry::normalise_crop(crop, cfg, crops[v]);
    geometry::grid_coordinates(b, cfg, calib.P[2 + v], view[v].affine, grids[v]);
    if (crop_out) crop_out[v] = crop;
  }
  return "";
}

}  // namespace snvc::refine::detail
