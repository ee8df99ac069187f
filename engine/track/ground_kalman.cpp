#include "snvc/track/ground_kalman.hpp"

#include <Eigen/LU>
#include <cmath>

namespace snvc::track {

GroundKalman::GroundKalman(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R, const MotionNoise& noise,
                           const Eigen::Vector2d& velocity)
    : noise_(noise) {
  s_ << pos, velocity;
  P_.setZero();
  P_.topLeftCorner<2, 2>() = R;
  P_.bottomRightCorner<2, 2>() = Eigen::Matrix2d::Identity() * noise.birth_speed_sigma * noise.birth_speed_sigma;
}

void GroundKalman::predict(double dt) {
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = F(1, 3) = dt;
  // Piecewise-constant white acceleration: per axis q [[dt^4/4, dt^3/2], [dt^3/2, dt^2]].
  const double q = noise_.accel_sigma * noise_.accel_sigma;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  for (int a = 0; a < 2; ++a) {
    Q(a, a) = q * dt * dt * dt * dt / 4;
    Q(a, a + 2) = Q(a + 2, a) = q * dt * dt * dt / 2;
    Q(a + 2, a + 2) = q * dt * dt;
  }
  s_ = F * s_;
  P_ = F * P_ * F.transpose() + Q;
}

double GroundKalman::mahalanobis2(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R) const {
  const Eigen::Vector2d nu = pos - s_.head<2>();
  const Eigen::Matrix2d S = P_.topLeftCorner<2, 2>() + R;
  return nu.dot(S.inverse() * nu);
}

void GroundKalman::update(const Eigen::Vector2d& pos, const Eigen::Matrix2d& R) {
  Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
  H(0, 0) = H(1, 1) = 1;
  const Eigen::Matrix2d S = H * P_ * H.transpose() + R;
  const Eigen::Matrix<double, 4, 2> K = P_ * H.transpose() * S.inverse();
  s_ += K * (pos - H * s_);
  const Eigen::Matrix4d IKH = Eigen::Matrix4d::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
}

Eigen::Matrix2d ray_covariance(const Eigen::Vector2d& pos, double sigma_across, double sigma_along) {
  const double n = pos.norm();
  // The ray's direction in (x, z); straight ahead for a point at the camera.
  const Eigen::Vector2d along = n > 1e-9 ? Eigen::Vector2d(pos / n) : Eigen::Vector2d(0, 1);
  const Eigen::Vector2d across(along.y(), -along.x());
  return sigma_along * sigma_along * along * along.transpose() + sigma_across * sigma_across * across * across.transpose();
}

}  // namespace snvc::track
