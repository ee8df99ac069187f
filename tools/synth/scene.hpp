// Scene description of one synthetic frame: triangles (rectified camera frame of KITTI's cam0: x right,
// y down, z forward, metres), the objects they belong to, the cars with their exact label geometry, the
// road layout, lighting and shadow casters. Built by sample_scene(); rendered by render.hpp; ray cast by
// lidar.hpp.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "snvc/kitti/calib.hpp"

namespace snvc::synth {

// Surface kinds; each has its own shading function (render.cpp) and LiDAR reflectance.
enum class Mat : uint8_t {
  Ground,
  CarBody,
  CarCabin,
  CarWheel,
  Facade,
  Roof,
  Bark,
  Foliage,
  Metal,
  Plastic,
  Sign,
  Backdrop
};

struct Tri {
  Eigen::Vector3f p[3];  // vertices, camera frame
  Eigen::Vector3f a[3];  // material coordinates (meaning per material: see scene.cpp)
  Eigen::Vector3f n;     // outward unit normal, camera frame
  Mat mat = Mat::Ground;
  int32_t obj = -1;  // index into Scene::objs
};

enum class Kind : uint8_t { Ground, Car, Building, Tree, Distractor, Backdrop };

struct Obj {
  Kind kind = Kind::Ground;
  int car = -1;                              // index into Scene::cars for Kind::Car
  Eigen::Vector3f col{0.5f, 0.5f, 0.5f};     // main albedo
  Eigen::Vector3f col2{0.2f, 0.2f, 0.2f};    // secondary albedo (trim, roof, stripes)
  float p[8] = {0, 0, 0, 0, 0, 0, 0, 0};     // per-kind shading parameters (see scene.cpp)
  uint32_t hash = 0;                         // per-object random stream for shading detail
  int tri_begin = 0, tri_end = 0;            // its triangles in Scene::tris
  Eigen::Vector3f lo{0, 0, 0}, hi{0, 0, 0};  // axis-aligned bounds, camera frame
};

// One car: label geometry (already rounded to KITTI's 2 decimals, so the file is exact) and its shape.
struct Car {
  double h = 0, w = 0, l = 0, x = 0, y = 0, z = 0, ry = 0;
  int shape = 0;                  // 0 sedan, 1 hatchback, 2 wagon, 3 SUV, 4 van-like
  double body_h = 0;              // top of the body (trunk line) above ground
  double hood_h = 0;              // hood height at the front (<= body_h); the cabin bottom sits just below it
  double clearance = 0;           // body bottom above ground
  double wheel_r = 0;             // wheel radius
  double axle_f = 0, axle_r = 0;  // local x of the front / rear axle
  double cab_rb = 0, cab_fb = 0;  // local x of cabin bottom rear / front (on the body)
  double cab_rt = 0, cab_ft = 0;  // local x of cabin top rear / front (roof)
  double cab_hw_b = 0, cab_hw_t = 0;  // cabin half width at bottom / top
  int obj = -1;
};

struct Road {
  double x0 = 0;   // lateral offset of the road centre line at z = 0 (camera frame x)
  double yaw = 0;  // road direction: (sin yaw, cos yaw) in (x, z)
  int lanes = 2;   // driving lanes
  double lane_w = 3.5;
  double half_drive = 3.5;    // half width of the driving lanes
  double park_w[2] = {0, 0};  // parking strip width right (0) / left (1) of the lanes
  double sidewalk_w = 2.5;
  bool two_way = true;
  bool cross = false;               // a crossing road
  double cross_v = 0, cross_w = 0;  // its centre (along the road) and width
  bool zebra = false;
  Eigen::Vector3f asphalt{0.2f, 0.2f, 0.2f}, walk{0.4f, 0.4f, 0.4f}, verge{0.2f, 0.3f, 0.1f};
  bool verge_grass = true;
  // Road coordinates of a camera-frame ground point: u lateral (right positive), v along.
  void to_road(double x, double z, double& u, double& v) const;
  double half_total(int side) const {
    return half_drive + park_w[side];
  }  // kerb offset, side 0 right, 1 left
};

struct Light {
  Eigen::Vector3f sun_dir{0, -1, 0};  // unit vector towards the sun (camera frame; up is -y)
  Eigen::Vector3f sun{1, 1, 1};       // sun radiance
  Eigen::Vector3f ambient{0.4f, 0.4f, 0.45f};
  Eigen::Vector3f sky_zenith{0.3f, 0.45f, 0.8f}, sky_horizon{0.75f, 0.8f, 0.85f};
  float clouds = 0.3f;  // cloud cover 0..1
  float haze = 1500.f;  // distance (m) at which haze reaches 63 %
  float exposure = 1.f;
  float gamma = 2.2f;
};

// Oriented box (yaw about y) or sphere that casts a shadow on the ground.
struct Caster {
  bool sphere = false;
  Eigen::Vector3d c{0, 0, 0};     // centre
  Eigen::Vector3d half{0, 0, 0};  // half extents (box, local x/y/z) or radius in half.x()
  double ry = 0;
  double lo_x = 0, hi_x = 0, lo_z = 0, hi_z = 0;  // ground region its shadow can reach
  int car = -1;                                   // the car (index into Scene::cars) it belongs to, if any
};

struct Scene {
  kitti::Calib calib;
  int width = 1242, height = 375;
  double ground_y = 1.65;  // ground plane y = ground_y (camera height above the road)
  Road road;
  Light light;
  std::vector<Tri> tris;
  std::vector<Obj> objs;
  std::vector<Car> cars;
  std::vector<Caster> casters;
  std::vector<int> distractors;  // object indices of distractors (for statistics and tests)
};

// KITTI's calibration of the 2011_09_26 drives (P0..P3, R0_rect, Tr_velo_to_cam, Tr_imu_to_velo).
kitti::Calib kitti_calibration();

// Samples the scene of frame `frame` of the dataset with seed `seed` (independent of the number of frames).
Scene sample_scene(uint64_t seed, int frame);

// A sequence's world (snvc-synth --sequences): the scene of its first frame, sampled like a single frame's but
// with the road, its buildings, trees, distractors and cars reaching `reach` metres further ahead (and moving
// cars behind the camera too), and how each car and the ego car move along the road.
struct CarMotion {
  int dir = 0;           // +1 along the road direction, -1 against it (oncoming lanes), 0 parked
  double u = 0, v0 = 0;  // road coordinates of the label centre in frame 0: lateral offset, distance along
  double speed = 0;      // desired speed, m/s (0 for parked cars)
};
struct World {
  Scene scene;                     // frame 0
  std::vector<CarMotion> motion;   // one per Scene::cars entry
  double ego_u = 0;                // the camera's lateral road coordinate (its lane)
  double ego_speed = 0;            // the ego car's desired speed, m/s (0: it stands, e.g. at a light)
  double lane_w = 3.5;             // for the lane-following rule
};
World sample_world(uint64_t seed, int sequence, double reach);

// The 8 corners of a label box in the camera frame (KITTI order: bottom 4 then top 4).
std::vector<Eigen::Vector3d> box_corners(double h, double w, double l, double x, double y, double z,
                                         double ry);

}  // namespace snvc::synth
