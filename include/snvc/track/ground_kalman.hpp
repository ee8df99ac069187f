// A constant-velocity Kalman filter for a car's footprint centre in the ground plane: state (x, z, vx, vz) in the
// camera frame (metres, metres per second; x right, z forward). Ego motion is not removed: a parked car moves at
// minus the ego car's speed, which is why the velocity prior is wide.
#pragma once
#include <Eigen/Core>

namespace snvc::track {

// The process and measurement noise model.
struct MotionNoise {
  double accel_sigma = 3.0;        // white-noise acceleration, m/s^2 (speed changes of both cars, ego included)
  double birth_speed_sigma = 12.0;  // velocity prior of a new track, m/s per axis
};

class GroundKalman {
 public:
  GroundKalman() = default;
  // A new track at `pos` measured with covariance `R`, its velocity a priori `velocity` (each axis with
  // noise.birth_speed_sigma).
  GroundKalman(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R, const MotionNoise& noise,
               const Eigen::Vector2d& velocity = Eigen::Vector2d::Zero());

  void predict(double dt);                                    // s <- F s, P <- F P F^T + Q
  void update(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R);  // the standard update (Joseph form)
  // Squared Mahalanobis distance of a measurement from the predicted position: nu^T (H P H^T + R)^-1 nu.
  double mahalanobis2(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R) const;

  Eigen::Vector2d position() const { return s_.head<2>(); }
  Eigen::Vector2d velocity() const { return s_.tail<2>(); }
  Eigen::Matrix2d position_covariance() const { return P_.topLeftCorner<2, 2>(); }
  const Eigen::Matrix4d& covariance() const { return P_; }

 private:
  Eigen::Vector4d s_ = Eigen::Vector4d::Zero();
  Eigen::Matrix4d P_ = Eigen::Matrix4d::Identity();
  MotionNoise noise_;
};

// A stereo position measurement's covariance: sigma_across across the viewing ray and sigma_along along it (stereo
// depth error), the ray from the camera centre through (x, z); rotated into camera x, z.
Eigen::Matrix2d ray_covariance(const Eigen::Vector2d& pos, double sigma_across, double sigma_along);

}  // namespace snvc::track
