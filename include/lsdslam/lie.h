#pragma once
// SE(3) and Sim(3) on Eigen (Sophus is not packaged in Debian). Tangent ordering:
// SE(3) xi = [v(3) translation, w(3) rotation]; Sim(3) xi = [v(3), w(3), sigma] with
// scale s = exp(sigma). Group action: x -> s R x + t. Updates are left-multiplied:
// T <- Exp(delta) * T.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <ostream>

namespace serdp::lsdslam {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector7d = Eigen::Matrix<double, 7, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix7d = Eigen::Matrix<double, 7, 7>;

inline Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

// Rotation exponential / logarithm (axis-angle), robust near zero and near pi.
inline Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-10) return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  const double half = 0.5 * theta;
  const Eigen::Vector3d axis = w / theta;
  return Eigen::Quaterniond(std::cos(half), std::sin(half) * axis.x(), std::sin(half) * axis.y(),
                            std::sin(half) * axis.z());
}

inline Eigen::Vector3d LogSO3(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Eigen::Vector3d vec = q.vec();
  const double n = vec.norm();
  if (n < 1e-10) return 2.0 * vec / q.w();
  const double theta = 2.0 * std::atan2(n, q.w());
  return theta * vec / n;
}

// Left Jacobian of SO(3) (the "V" matrix of SE(3)).
inline Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = Hat(w);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

class SE3 {
 public:
  SE3() : q_(Eigen::Quaterniond::Identity()), t_(Eigen::Vector3d::Zero()) {}
  SE3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : q_(q.normalized()), t_(t) {}
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : q_(Eigen::Quaterniond(R).normalized()), t_(t) {}
  explicit SE3(const Eigen::Isometry3d& iso) : SE3(Eigen::Matrix3d(iso.rotation()), iso.translation()) {}

  static SE3 Exp(const Vector6d& xi) {
    const Eigen::Vector3d w = xi.tail<3>();
    return SE3(ExpSO3(w), LeftJacobianSO3(w) * xi.head<3>());
  }
  Vector6d Log() const {
    const Eigen::Vector3d w = LogSO3(q_);
    Vector6d xi;
    xi.head<3>() = LeftJacobianSO3(w).inverse() * t_;
    xi.tail<3>() = w;
    return xi;
  }

  SE3 operator*(const SE3& o) const { return SE3(q_ * o.q_, q_ * o.t_ + t_); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q_ * p + t_; }
  SE3 Inverse() const {
    const Eigen::Quaterniond qi = q_.conjugate();
    return SE3(qi, -(qi * t_));
  }
  // Ad such that T * Exp(xi) * T^-1 = Exp(Ad * xi).
  Matrix6d Adjoint() const {
    Matrix6d ad = Matrix6d::Zero();
    const Eigen::Matrix3d R = rotationMatrix();
    ad.topLeftCorner<3, 3>() = R;
    ad.topRightCorner<3, 3>() = Hat(t_) * R;
    ad.bottomRightCorner<3, 3>() = R;
    return ad;
  }
  Eigen::Matrix4d Matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = rotationMatrix();
    m.topRightCorner<3, 1>() = t_;
    return m;
  }
  Eigen::Isometry3d Isometry() const {
    Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
    iso.linear() = rotationMatrix();
    iso.translation() = t_;
    return iso;
  }

  const Eigen::Quaterniond& quaternion() const { return q_; }
  Eigen::Matrix3d rotationMatrix() const { return q_.toRotationMatrix(); }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Vector3d& translation() { return t_; }
  void setQuaternion(const Eigen::Quaterniond& q) { q_ = q.normalized(); }

 private:
  Eigen::Quaterniond q_;
  Eigen::Vector3d t_;
};

// Geodesic interpolation: a at alpha = 0, b at alpha = 1.
inline SE3 Interpolate(const SE3& a, const SE3& b, double alpha) {
  return a * SE3::Exp(alpha * (a.Inverse() * b).Log());
}

namespace detail {
// Coefficients of W = A I + B Omega + C Omega^2 = integral_0^1 exp(sigma t) exp(t Omega) dt.
inline void Sim3Coefficients(double sigma, double theta, double* A, double* B, double* C) {
  const double es = std::exp(sigma);
  const bool small_s = std::abs(sigma) < 1e-6, small_t = theta < 1e-6;
  *A = small_s ? 1.0 + 0.5 * sigma : std::expm1(sigma) / sigma;
  if (small_t) {
    *B = small_s ? 0.5 + sigma / 3.0 : (es * (sigma - 1.0) + 1.0) / (sigma * sigma);
    *C = small_s ? 1.0 / 6.0 + sigma / 8.0 : 0.5 * (es * (sigma * sigma - 2 * sigma + 2) - 2) / (sigma * sigma * sigma);
    return;
  }
  const double t2 = theta * theta;
  if (small_s) {
    *B = (1 - std::cos(theta)) / t2;
    *C = (theta - std::sin(theta)) / (t2 * theta);
    return;
  }
  const double d = sigma * sigma + t2;
  const double int_sin = (es * (sigma * std::sin(theta) - theta * std::cos(theta)) + theta) / d;
  const double int_cos = (es * (sigma * std::cos(theta) + theta * std::sin(theta)) - sigma) / d;
  *B = int_sin / theta;
  *C = (*A - int_cos) / t2;
}
inline Eigen::Matrix3d Sim3W(double sigma, const Eigen::Vector3d& w) {
  double A, B, C;
  Sim3Coefficients(sigma, w.norm(), &A, &B, &C);
  const Eigen::Matrix3d W = Hat(w);
  return A * Eigen::Matrix3d::Identity() + B * W + C * W * W;
}
}  // namespace detail

class Sim3 {
 public:
  Sim3() : q_(Eigen::Quaterniond::Identity()), t_(Eigen::Vector3d::Zero()), s_(1.0) {}
  Sim3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t, double s) : q_(q.normalized()), t_(t), s_(s) {}
  explicit Sim3(const SE3& T, double s = 1.0) : Sim3(T.quaternion(), T.translation(), s) {}

  static Sim3 Exp(const Vector7d& xi) {
    const Eigen::Vector3d w = xi.segment<3>(3);
    const double sigma = xi(6);
    return Sim3(ExpSO3(w), detail::Sim3W(sigma, w) * xi.head<3>(), std::exp(sigma));
  }
  Vector7d Log() const {
    const Eigen::Vector3d w = LogSO3(q_);
    const double sigma = std::log(s_);
    Vector7d xi;
    xi.head<3>() = detail::Sim3W(sigma, w).inverse() * t_;
    xi.segment<3>(3) = w;
    xi(6) = sigma;
    return xi;
  }

  Sim3 operator*(const Sim3& o) const { return Sim3(q_ * o.q_, s_ * (q_ * o.t_) + t_, s_ * o.s_); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return s_ * (q_ * p) + t_; }
  Sim3 Inverse() const {
    const Eigen::Quaterniond qi = q_.conjugate();
    return Sim3(qi, -(qi * t_) / s_, 1.0 / s_);
  }
  // Ad such that T * Exp(xi) * T^-1 = Exp(Ad * xi).
  Matrix7d Adjoint() const {
    Matrix7d ad = Matrix7d::Zero();
    const Eigen::Matrix3d R = rotationMatrix();
    ad.block<3, 3>(0, 0) = s_ * R;
    ad.block<3, 3>(0, 3) = Hat(t_) * R;
    ad.block<3, 1>(0, 6) = -t_;
    ad.block<3, 3>(3, 3) = R;
    ad(6, 6) = 1.0;
    return ad;
  }
  Eigen::Matrix4d Matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = s_ * rotationMatrix();
    m.topRightCorner<3, 1>() = t_;
    return m;
  }
  // The rigid part (scale dropped): camera orientation and position.
  SE3 Rigid() const { return SE3(q_, t_); }

  const Eigen::Quaterniond& quaternion() const { return q_; }
  Eigen::Matrix3d rotationMatrix() const { return q_.toRotationMatrix(); }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Vector3d& translation() { return t_; }
  double scale() const { return s_; }
  void setScale(double s) { s_ = s; }

 private:
  Eigen::Quaterniond q_;
  Eigen::Vector3d t_;
  double s_;
};

inline Sim3 Interpolate(const Sim3& a, const Sim3& b, double alpha) {
  return a * Sim3::Exp(alpha * (a.Inverse() * b).Log());
}

inline std::ostream& operator<<(std::ostream& os, const SE3& T) {
  const auto& q = T.quaternion();
  return os << "SE3(t=[" << T.translation().transpose() << "], q=[" << q.x() << " " << q.y() << " " << q.z() << " "
            << q.w() << "])";
}
inline std::ostream& operator<<(std::ostream& os, const Sim3& T) {
  const auto& q = T.quaternion();
  return os << "Sim3(t=[" << T.translation().transpose() << "], q=[" << q.x() << " " << q.y() << " " << q.z() << " "
            << q.w() << "], s=" << T.scale() << ")";
}

}  // namespace serdp::lsdslam
