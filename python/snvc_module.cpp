// The Python module snvc._snvc (pybind11): snvc::Refiner, snvc::Detector and snvc::evaluate_json with numpy arrays
// in and out. Boxes cross as dicts of KITTI's fields (python/snvc/__init__.py documents them); images as HxWx3 uint8
// arrays; snvc::Error becomes snvc.Error. Network runs and builds release the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>

#include "snvc/snvc.hpp"

namespace py = pybind11;

namespace {

using snvc::Box;

// An HxWx3 uint8 array as an ImageView (rows may be padded; pixels and channels must be packed: other layouts are
// copied into a C-contiguous array first, kept alive in `keep`).
snvc::ImageView image_view(const py::handle& obj, const std::string& what, const std::string& channels,
                           py::array& keep) {
  if (!py::isinstance<py::array>(obj)) throw snvc::Error(what + ": needs a numpy array (H x W x 3, uint8)");
  py::array a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<uint8_t>()))
    throw snvc::Error(what + ": needs dtype uint8, got " + std::string(py::str(a.dtype())));
  if (a.ndim() != 3 || a.shape(2) != 3)
    throw snvc::Error(what + ": needs shape (H, W, 3), got " + std::string(py::str(py::tuple(py::cast(
                                                                   std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))));
  if (a.strides(2) != 1 || a.strides(1) != 3 || a.strides(0) < 3 * a.shape(1))
    a = py::array_t<uint8_t, py::array::c_style>::ensure(a);
  keep = a;
  snvc::ImageView v;
  v.data = static_cast<const uint8_t*>(a.data());
  v.height = static_cast<int>(a.shape(0)), v.width = static_cast<int>(a.shape(1));
  v.stride = static_cast<size_t>(a.strides(0));
  if (channels == "rgb")
    v.order = snvc::ImageView::Order::kRGB;
  else if (channels == "bgr")
    v.order = snvc::ImageView::Order::kBGR;
  else
    throw snvc::Error("channels must be 'rgb' or 'bgr', got '" + channels + "'");
  return v;
}

template <int R, int C>
Eigen::Matrix<double, R, C> matrix(const py::handle& obj, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.size() != R * C)
    throw snvc::Error("calib['" + what + "']: needs " + std::to_string(R * C) + " numbers (" + std::to_string(R) + "x" +
                      std::to_string(C) + ")");
  Eigen::Matrix<double, R, C> m;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      m(r, c) = a.data()[r * C + c];
      if (!std::isfinite(m(r, c))) throw snvc::Error("calib['" + what + "']: not finite");
    }
  return m;
}

// A calibration: a KITTI calib file's path, or a dict with P2 and P3 (3x4; optional P0, P1, R0_rect, Tr_velo_to_cam).
snvc::Calibration calibration(const py::handle& obj) {
  if (py::isinstance<py::str>(obj)) return snvc::kitti::read_calib_file(obj.cast<std::string>());
  if (!py::isinstance<py::dict>(obj))
    throw snvc::Error("calib: needs a KITTI calib file path or a dict with 'P2' and 'P3' (3x4 arrays)");
  const py::dict d = py::reinterpret_borrow<py::dict>(obj);
  snvc::Calibration c;
  for (int k = 0; k < 4; ++k) {
    const std::string key = "P" + std::to_string(k);
    if (d.contains(key))
      c.P[k] = matrix<3, 4>(d[key.c_str()], key);
    else if (k >= 2)
      throw snvc::Error("calib: no '" + key + "' (the " + (k == 2 ? "left" : "right") + " colour camera's 3x4 projection)");
    else
      c.P[k] = c.P[2];
  }
  if (d.contains("R0_rect")) c.R0_rect = matrix<3, 3>(d["R0_rect"], "R0_rect");
  if (d.contains("Tr_velo_to_cam")) c.Tr_velo_to_cam = matrix<3, 4>(d["Tr_velo_to_cam"], "Tr_velo_to_cam"), c.has_velo = true;
  return c;
}

py::dict calib_dict(const snvc::Calibration& c) {
  py::dict d;
  auto arr = [](const auto& m) {
    py::array_t<double> a({m.rows(), m.cols()});
    for (int r = 0; r < m.rows(); ++r)
      for (int k = 0; k < m.cols(); ++k) a.mutable_at(r, k) = m(r, k);
    return a;
  };
  for (int k = 0; k < 4; ++k) d[("P" + std::to_string(k)).c_str()] = arr(c.P[k]);
  d["R0_rect"] = arr(c.R0_rect);
  if (c.has_velo) d["Tr_velo_to_cam"] = arr(c.Tr_velo_to_cam);
  return d;
}

py::dict box_dict(const Box& b) {
  py::dict d;
  d["type"] = b.type;
  d["truncated"] = b.truncated;
  d["occluded"] = b.occluded;
  d["alpha"] = b.alpha;
  d["bbox"] = py::make_tuple(b.box2d[0], b.box2d[1], b.box2d[2], b.box2d[3]);
  d["dimensions"] = py::make_tuple(b.h, b.w, b.l);
  d["location"] = py::make_tuple(b.x, b.y, b.z);
  d["rotation_y"] = b.ry;
  if (b.score) d["score"] = *b.score;
  return d;
}

template <size_t N>
std::array<double, N> numbers(const py::dict& d, const char* key, size_t index) {
  const py::sequence s = d[key].cast<py::sequence>();
  if (s.size() != N)
    throw snvc::Error("box " + std::to_string(index) + ": '" + key + "' needs " + std::to_string(N) + " numbers");
  std::array<double, N> out{};
  for (size_t i = 0; i < N; ++i) out[i] = s[i].cast<double>();
  return out;
}

// A box dict: 'dimensions' (h, w, l), 'location' (x, y, z) and 'rotation_y' are required; 'type' (default Car),
// 'truncated', 'occluded', 'alpha', 'bbox', 'score' optional.
Box box_of(const py::handle& obj, size_t index) {
  if (!py::isinstance<py::dict>(obj)) throw snvc::Error("box " + std::to_string(index) + ": needs a dict of KITTI fields");
  const py::dict d = py::reinterpret_borrow<py::dict>(obj);
  for (const char* k : {"dimensions", "location", "rotation_y"})
    if (!d.contains(k)) throw snvc::Error("box " + std::to_string(index) + ": no '" + k + "'");
  Box b;
  b.type = d.contains("type") ? d["type"].cast<std::string>() : "Car";
  if (d.contains("truncated")) b.truncated = d["truncated"].cast<double>();
  if (d.contains("occluded")) b.occluded = d["occluded"].cast<int>();
  if (d.contains("alpha")) b.alpha = d["alpha"].cast<double>();
  if (d.contains("bbox")) b.box2d = numbers<4>(d, "bbox", index);
  const auto dim = numbers<3>(d, "dimensions", index), loc = numbers<3>(d, "location", index);
  b.h = dim[0], b.w = dim[1], b.l = dim[2], b.x = loc[0], b.y = loc[1], b.z = loc[2];
  b.ry = d["rotation_y"].cast<double>();
  if (d.contains("score") && !d["score"].is_none()) b.score = d["score"].cast<double>();
  return b;
}

std::vector<Box> boxes_of(const py::iterable& items) {
  std::vector<Box> out;
  for (const auto& it : items) out.push_back(box_of(it, out.size()));
  return out;
}

py::list box_list(const std::vector<Box>& boxes) {
  py::list l;
  for (const auto& b : boxes) l.append(box_dict(b));
  return l;
}

// One call at a time per object (snvc/snvc.hpp): Python threads that share one are serialised here, with the GIL
// released, so that other Python threads and other objects run meanwhile.
struct PyRefiner {
  snvc::Refiner r;
  std::mutex mu;
  PyRefiner(const std::string& w, const snvc::RefinerOptions& o) : r(w, o) {}
};
struct PyDetector {
  snvc::Detector d;
  std::mutex mu;
  PyDetector(const std::string& w, const snvc::DetectorOptions& o) : d(w, o) {}
};

}  // namespace

PYBIND11_MODULE(_snvc, m) {
  m.doc() = "snvc: the Stereo Neural Vernier Caliper on Vulkan (C++ engine bindings)";
  static py::exception<snvc::Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const snvc::Error& e) {
      error(e.what());
    }
  });

  m.def("read_calib", [](const std::string& path) { return calib_dict(snvc::kitti::read_calib_file(path)); },
        py::arg("path"));
  m.def("read_labels", [](const std::string& path) { return box_list(snvc::kitti::read_label_file(path)); },
        py::arg("path"));
  m.def("format_label", [](const py::dict& d) { return snvc::kitti::format_label_line(box_of(d, 0)); }, py::arg("box"));
  m.def("_evaluate_json",
        [](const std::string& gt, const std::string& det, const std::string& split, const std::vector<std::string>& c) {
          py::gil_scoped_release nogil;
          return snvc::evaluate_json(gt, det, split, c);
        },
        py::arg("gt_dir"), py::arg("det_dir"), py::arg("split") = "",
        py::arg("classes") = std::vector<std::string>{"Car", "Pedestrian", "Cyclist"});

  py::class_<PyRefiner>(m, "Refiner")
      .def(py::init([](const std::string& weights, int batch, const std::string& device, bool center_only,
                       const std::string& main_weights) {
             py::gil_scoped_release nogil;
             return std::make_unique<PyRefiner>(weights, snvc::RefinerOptions{.device = device, .batch = batch,
                                                                              .center_only = center_only,
                                                                              .main_weights = main_weights});
           }),
           py::arg("weights"), py::arg("batch") = 4, py::arg("device") = "", py::arg("center_only") = false,
           py::arg("main_weights") = "")
      .def("refine",
           [](PyRefiner& self, const py::handle& left, const py::handle& right, const py::handle& calib,
              const py::iterable& boxes, const std::string& channels) {
             py::array kl, kr;
             const auto lv = image_view(left, "left image", channels, kl);
             const auto rv = image_view(right, "right image", channels, kr);
             const auto c = calibration(calib);
             const auto in = boxes_of(boxes);
             std::vector<snvc::RefinedBox> out;
             {
               py::gil_scoped_release nogil;
               std::lock_guard lock(self.mu);
               out = self.r.refine(lv, rv, c, in);
             }
             py::list l;
             for (const auto& o : out) {
               py::dict d = box_dict(o.box);
               d["status"] = snvc::status_name(o.status);
               d["why"] = o.why;
               d["part_confidence"] = o.part_confidence;
               d["rotation"] = o.rotation;
               l.append(d);
             }
             return l;
           },
           py::arg("left"), py::arg("right"), py::arg("calib"), py::arg("boxes"), py::arg("channels") = "rgb")
      .def_property_readonly("device", [](PyRefiner& self) { return self.r.device(); })
      .def_property_readonly("network_seconds", [](PyRefiner& self) {
        py::gil_scoped_release nogil;
        std::lock_guard lock(self.mu);
        return self.r.network_seconds();
      })
      .def_property_readonly("preset", [](PyRefiner& self) { return self.r.config().preset; });

  py::class_<PyDetector>(m, "Detector")
      .def(py::init([](const std::string& weights, const std::string& device, std::optional<double> score,
                       std::optional<int> max_boxes, const std::string& refine_weights, int refine_batch,
                       const std::string& refine_budget, const std::string& refine_policy, bool depth_map,
                       bool refine_align) {
             snvc::DetectorOptions o;
             o.device = device, o.score = score, o.max_boxes = max_boxes, o.depth_map = depth_map;
             o.refine_weights = refine_weights, o.refine_batch = refine_batch, o.refine_align = refine_align;
             o.refine_budget = refine_budget, o.refine_policy = refine_policy;
             py::gil_scoped_release nogil;
             return std::make_unique<PyDetector>(weights, o);
           }),
           py::arg("weights"), py::arg("device") = "", py::arg("score") = py::none(), py::arg("max_boxes") = py::none(),
           py::arg("refine_weights") = "", py::arg("refine_batch") = 4, py::arg("refine_budget") = "all",
           py::arg("refine_policy") = "", py::arg("depth_map") = false, py::arg("refine_align") = false)
      .def("detect",
           [](PyDetector& self, const py::handle& left, const py::handle& right, const py::handle& calib,
              const std::string& channels) {
             py::array kl, kr;
             const auto lv = image_view(left, "left image", channels, kl);
             const auto rv = image_view(right, "right image", channels, kr);
             const auto c = calibration(calib);
             std::vector<Box> out;
             {
               py::gil_scoped_release nogil;
               std::lock_guard lock(self.mu);
               out = self.d.detect(lv, rv, c);
             }
             return box_list(out);
           },
           py::arg("left"), py::arg("right"), py::arg("calib"), py::arg("channels") = "rgb")
      .def("last_depth_map",
           [](PyDetector& self) {
             cv::Mat d;
             {
               py::gil_scoped_release nogil;
               std::lock_guard lock(self.mu);
               d = self.d.last_depth_map().clone();
             }
             py::array_t<uint16_t> a({d.rows, d.cols});
             for (int y = 0; y < d.rows; ++y) std::memcpy(a.mutable_data(y, 0), d.ptr(y), 2 * static_cast<size_t>(d.cols));
             return a;
           })
      .def_property_readonly("device", [](PyDetector& self) { return self.d.device(); })
      .def_property_readonly("policy", [](PyDetector& self) { return self.d.policy(); })
      .def_property_readonly("preset", [](PyDetector& self) { return self.d.config().preset; })
      .def_property_readonly("stats", [](PyDetector& self) {
        snvc::DetectorStats s;
        {
          py::gil_scoped_release nogil;
          std::lock_guard lock(self.mu);
          s = self.d.stats();
        }
        py::dict d;
        d["frames"] = s.frames, d["boxes"] = s.boxes, d["refined"] = s.refined, d["filtered"] = s.filtered;
        d["not_seen"] = s.not_seen, d["outside_budget"] = s.outside_budget, d["kept_by_policy"] = s.kept_by_policy;
        d["network_seconds"] = s.network_seconds, d["refine_seconds"] = s.refine_seconds;
        return d;
      });
}
