#include "lsdslam/pose_graph.h"

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>

#include <algorithm>

#include "core/error.h"

namespace serdp::lsdslam {

namespace {

Matrix7d SqrtInformation(const Matrix7d& info) {
  Eigen::SelfAdjointEigenSolver<Matrix7d> es(0.5 * (info + info.transpose()));
  const Vector7d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

// Residual = sqrt_info * [t, 2 vec(q), log s] of E = Z^-1 * T_i^-1 * T_j (near-identity
// approximation of the Sim(3) logarithm).
struct EdgeCost {
  EdgeCost(const Sim3& z, const Matrix7d& sqrt_info) : z_inv(z.Inverse()), L(sqrt_info) {}

  template <typename T>
  bool operator()(const T* qi, const T* ti, const T* lsi, const T* qj, const T* tj, const T* lsj, T* res) const {
    using Q = Eigen::Quaternion<T>;
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Q> Qi(qi), Qj(qj);
    const Eigen::Map<const V3> Ti(ti), Tj(tj);
    const T si = ceres::exp(lsi[0]), sj = ceres::exp(lsj[0]);
    // T_ij = T_i^-1 T_j
    const Q qij = Qi.conjugate() * Qj;
    const V3 tij = (Qi.conjugate() * (Tj - Ti)) / si;
    const T sij = sj / si;
    // E = Z^-1 T_ij
    const Q qz = z_inv.quaternion().cast<T>();
    const V3 tz = z_inv.translation().cast<T>();
    const T sz = T(z_inv.scale());
    const Q qe = qz * qij;
    const V3 te = sz * (qz * tij) + tz;
    const T se = sz * sij;
    Eigen::Matrix<T, 7, 1> e;
    const T sign = qe.w() < T(0) ? T(-1) : T(1);
    e.template head<3>() = te;
    e.template segment<3>(3) = T(2) * sign * qe.vec();
    e(6) = ceres::log(se);
    Eigen::Map<Eigen::Matrix<T, 7, 1>> r(res);
    r = L.cast<T>() * e;
    return true;
  }
  Sim3 z_inv;
  Matrix7d L;
};

}  // namespace

void PoseGraph::AddVertex(int id, const Sim3& pose, bool fixed) { vertices_[id] = Vertex{pose, fixed}; }

void PoseGraph::SetPose(int id, const Sim3& pose) { vertices_.at(id).pose = pose; }

void PoseGraph::AddEdge(const PoseGraphEdge& e) {
  SERDP_CHECK_ARG(vertices_.count(e.from) && vertices_.count(e.to), "pose graph edge ", e.from, "->", e.to,
                  " references a missing vertex");
  edges_.push_back(e);
}

bool PoseGraph::Connected(int a, int b) const {
  return std::any_of(edges_.begin(), edges_.end(),
                     [&](const PoseGraphEdge& e) { return (e.from == a && e.to == b) || (e.from == b && e.to == a); });
}

std::vector<int> PoseGraph::VertexIds() const {
  std::vector<int> ids;
  for (const auto& [id, v] : vertices_) ids.push_back(id);
  return ids;
}

double PoseGraph::Chi2() const {
  double chi2 = 0;
  for (const auto& e : edges_) {
    const Sim3 E = e.from_from_to.Inverse() * vertices_.at(e.from).pose.Inverse() * vertices_.at(e.to).pose;
    const Vector7d x = E.Log();
    const Matrix7d Ad = e.from_from_to.Adjoint();
    chi2 += x.dot(Ad.transpose() * e.information * Ad * x);
  }
  return chi2;
}

double PoseGraph::Optimize(const PoseGraphOptions& options) {
  if (edges_.empty()) return 0;
  struct Params {
    double q[4], t[3], ls;
  };
  std::map<int, Params> params;
  for (const auto& [id, v] : vertices_) {
    Params p;
    const auto& q = v.pose.quaternion();
    p.q[0] = q.x();
    p.q[1] = q.y();
    p.q[2] = q.z();
    p.q[3] = q.w();
    for (int k = 0; k < 3; ++k) p.t[k] = v.pose.translation()[k];
    p.ls = std::log(v.pose.scale());
    params[id] = p;
  }
  ceres::Problem problem;
  for (const auto& e : edges_) {
    // Information of the error E = Z^-1 T_ij: delta = Ad_Z e.
    const Matrix7d Ad = e.from_from_to.Adjoint();
    Matrix7d info = Ad.transpose() * e.information * Ad;
    if (options.scale_fixed) {
      info.row(6).setZero();
      info.col(6).setZero();
    }
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 7, 4, 3, 1, 4, 3, 1>(
        new EdgeCost(e.from_from_to, SqrtInformation(info)));
    Params &pi = params[e.from], &pj = params[e.to];
    problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_delta), pi.q, pi.t, &pi.ls, pj.q, pj.t, &pj.ls);
  }
  for (auto& [id, p] : params) {
    if (!problem.HasParameterBlock(p.q)) continue;
    problem.SetManifold(p.q, new ceres::EigenQuaternionManifold());
    if (vertices_[id].fixed) {
      problem.SetParameterBlockConstant(p.q);
      problem.SetParameterBlockConstant(p.t);
    }
    if (vertices_[id].fixed || options.scale_fixed) problem.SetParameterBlockConstant(&p.ls);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  double max_change = 0;
  for (auto& [id, p] : params) {
    const Sim3 np(Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]), Eigen::Vector3d(p.t[0], p.t[1], p.t[2]),
                  std::exp(p.ls));
    const Sim3& op = vertices_[id].pose;
    const double change = (np.translation() - op.translation()).norm() +
                          op.quaternion().angularDistance(np.quaternion()) +
                          std::abs(std::log(np.scale() / op.scale()));
    max_change = std::max(max_change, change);
    vertices_[id].pose = np;
  }
  return max_change;
}

}  // namespace serdp::lsdslam
