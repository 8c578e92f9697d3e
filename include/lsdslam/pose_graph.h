#pragma once
// Keyframe pose graph optimised with Ceres: Sim(3) vertices (mono) or SE(3) with the scale
// held fixed (stereo). Edges carry a measured from_from_to transform and its information
// (the Sim(3) tracker's Hessian, in the left-perturbation tangent [v w sigma]).
#include <map>
#include <vector>

#include "lsdslam/lie.h"

namespace serdp::lsdslam {

struct PoseGraphEdge {
  int from = -1, to = -1;
  Sim3 from_from_to;
  Matrix7d information = Matrix7d::Identity();
  bool odometry = false;
  bool degraded = false;  // its information was multiplied by Options::health_degraded_edge_weight
};

struct PoseGraphOptions {
  bool scale_fixed = false;  // SE(3) graph: keyframe scales are constants
  double huber_delta = 474;  // on the whitened residual norm (upstream 5 sqrt(6000 * 1.5))
  int max_iterations = 5;
};

class PoseGraph {
 public:
  void AddVertex(int id, const Sim3& world_from_kf, bool fixed = false);
  void SetPose(int id, const Sim3& world_from_kf);
  void AddEdge(const PoseGraphEdge& edge);
  bool HasVertex(int id) const { return vertices_.count(id) > 0; }
  bool Connected(int a, int b) const;
  Sim3 Pose(int id) const { return vertices_.at(id).pose; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  std::vector<int> VertexIds() const;
  // Runs Ceres; returns the largest pose change (translation norm + rotation angle + |log s|).
  double Optimize(const PoseGraphOptions& options);
  // Sum of squared whitened edge errors.
  double Chi2() const;

 private:
  struct Vertex {
    Sim3 pose;
    bool fixed = false;
  };
  std::map<int, Vertex> vertices_;
  std::vector<PoseGraphEdge> edges_;
};

}  // namespace serdp::lsdslam
