#include "fusion/surface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <unordered_map>
#include <unordered_set>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/ply.h"

namespace serdp::fusion {

namespace {

struct EdgeKey {
  VoxelKey a, b;
  bool operator==(const EdgeKey&) const = default;
};
struct EdgeKeyHash {
  size_t operator()(const EdgeKey& e) const {
    return VoxelKeyHash{}(e.a) * 31u ^ VoxelKeyHash {}(e.b);
  }
};

bool Less(const VoxelKey& a, const VoxelKey& b) {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}

// The six tetrahedra around the cube diagonal 0-7 (corner bit 0 = +x, bit 1 = +y, bit 2 = +z).
constexpr std::array<std::array<int, 4>, 6> kTets{
    {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7}, {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}}};

class SurfaceBuilder {
 public:
  SurfaceBuilder(const VoxelGrid& grid, Mesh& mesh) : grid_(grid), mesh_(mesh) {}

  void Cube(const VoxelKey& base) {
    std::array<VoxelKey, 8> k;
    std::array<float, 8> f;
    for (int c = 0; c < 8; ++c) {
      k[c] = {base.x + (c & 1), base.y + ((c >> 1) & 1), base.z + ((c >> 2) & 1)};
      const Voxel* v = grid_.Find(k[c]);
      f[c] = (v ? grid_.LogOdds(k[c], *v) : 0.f) - grid_.options().occupied_threshold;
    }
    for (const auto& t : kTets) Tet(k, f, t);
  }

 private:
  int Vertex(const VoxelKey& a, float fa, const VoxelKey& b, float fb) {
    EdgeKey e = Less(a, b) ? EdgeKey{a, b} : EdgeKey{b, a};
    auto it = index_.find(e);
    if (it != index_.end()) return it->second;
    const float s = fa / (fa - fb);
    const Eigen::Vector3d p = grid_.CenterOf(a) + s * (grid_.CenterOf(b) - grid_.CenterOf(a));
    mesh_.vertices.push_back(p.cast<float>());
    const int idx = static_cast<int>(mesh_.vertices.size()) - 1;
    index_.emplace(e, idx);
    return idx;
  }

  void Triangle(int a, int b, int c, const Eigen::Vector3f& outward) {
    const Eigen::Vector3f n = (mesh_.vertices[b] - mesh_.vertices[a]).cross(mesh_.vertices[c] - mesh_.vertices[a]);
    if (n.dot(outward) < 0) std::swap(b, c);
    mesh_.triangles.emplace_back(a, b, c);
  }

  void Tet(const std::array<VoxelKey, 8>& k, const std::array<float, 8>& f, const std::array<int, 4>& t) {
    std::array<int, 4> in{}, out{};
    int ni = 0, no = 0;
    for (int c : t) (f[c] > 0 ? in[ni++] : out[no++]) = c;
    if (ni == 0 || no == 0) return;
    Eigen::Vector3f ci = Eigen::Vector3f::Zero(), co = Eigen::Vector3f::Zero();
    for (int i = 0; i < ni; ++i) ci += grid_.CenterOf(k[in[i]]).cast<float>() / static_cast<float>(ni);
    for (int i = 0; i < no; ++i) co += grid_.CenterOf(k[out[i]]).cast<float>() / static_cast<float>(no);
    const Eigen::Vector3f outward = co - ci;
    auto V = [&](int a, int b) { return Vertex(k[a], f[a], k[b], f[b]); };
    if (ni == 1) {
      Triangle(V(in[0], out[0]), V(in[0], out[1]), V(in[0], out[2]), outward);
    } else if (no == 1) {
      Triangle(V(in[0], out[0]), V(in[1], out[0]), V(in[2], out[0]), outward);
    } else {
      const int a = V(in[0], out[0]), b = V(in[0], out[1]), c = V(in[1], out[1]), d = V(in[1], out[0]);
      Triangle(a, b, c, outward);
      Triangle(a, c, d, outward);
    }
  }

  const VoxelGrid& grid_;
  Mesh& mesh_;
  std::unordered_map<EdgeKey, int, EdgeKeyHash> index_;
};

}  // namespace

Mesh ExtractSurface(const VoxelGrid& grid) {
  Mesh mesh;
  SurfaceBuilder builder(grid, mesh);
  std::unordered_set<VoxelKey, VoxelKeyHash> cubes;
  // Only cubes with an occupied corner can hold a crossing.
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (!grid.IsOccupied(k, v)) return;
    for (int c = 0; c < 8; ++c) cubes.insert({k.x - (c & 1), k.y - ((c >> 1) & 1), k.z - ((c >> 2) & 1)});
  });
  for (const auto& base : cubes) builder.Cube(base);
  return mesh;
}

void WriteVoxelsCsv(const std::filesystem::path& path, const VoxelGrid& grid, const ShadowLog* shadows) {
  std::ofstream f(path);
  if (!f) throw CantCreateError("cannot write " + path.string());
  f << "x,y,z,sonar_lo,sonar_occ,sonar_free,vision_lo,vision_occ,vision_free,vision_occluded,vision_confident,fused_"
       "lo,sonar_shadowed,sonar_behind\n";
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    const float lo = grid.LogOdds(k, v);
    // Carved-only voxels too: what-ifs ask what the sonar observed at all, not only its returns.
    if (v.sonar_occupied == 0 && v.sonar_free == 0 && v.vision_occupied == 0 && lo <= grid.options().occupied_threshold)
      return;
    const Eigen::Vector3d c = grid.CenterOf(k);
    f << c.x() << ',' << c.y() << ',' << c.z() << ',' << grid.SonarLogOdds(v) << ',' << v.sonar_occupied << ','
      << v.sonar_free << ',' << v.vision_log_odds << ',' << int{v.vision_occupied} << ',' << int{v.vision_free} << ','
      << int{v.vision_occluded} << ',' << int{v.vision_confident} << ',' << lo;
    std::array<uint16_t, 2> n{0, 0};
    if (shadows)
      if (const auto it = shadows->find(k); it != shadows->end()) n = it->second;
    f << ',' << n[0] << ',' << n[1] << '\n';
  });
  if (!f) throw WriteError("write error on " + path.string());
}

void WriteOccupiedPly(const std::filesystem::path& path, const VoxelGrid& grid) {
  struct Rec {
    float x, y, z;
    uint8_t r, g, b, source;
    float log_odds;
  };
  std::vector<Rec> recs;
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (!grid.IsOccupied(k, v)) return;
    const Eigen::Vector3d c = grid.CenterOf(k);
    const Source s = VoxelGrid::SourceOf(v);
    const uint8_t red = (s == Source::kSonar || s == Source::kBoth) ? 255 : 0;
    const uint8_t green = (s == Source::kVision || s == Source::kBoth) ? 255 : 0;
    recs.push_back({static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()), red, green, 0,
                    static_cast<uint8_t>(s), grid.LogOdds(k, v)});
  });
  PlyHeader h;
  h.comments = {"serdp occupancy: source 1 sonar, 2 vision, 3 both"};
  h.elements = {{"vertex",
                 recs.size(),
                 {{"x", "float", ""},
                  {"y", "float", ""},
                  {"z", "float", ""},
                  {"red", "uchar", ""},
                  {"green", "uchar", ""},
                  {"blue", "uchar", ""},
                  {"source", "uchar", ""},
                  {"log_odds", "float", ""}}}};
  PlyWriter w(path, h);
  for (const Rec& r : recs) {
    w.Write(&r.x, 12);
    w.Write(&r.r, 4);
    w.Put(r.log_odds);
  }
  w.Close();
}

void WriteMeshPly(const std::filesystem::path& path, const Mesh& mesh) {
  PlyHeader h;
  h.elements = {{"vertex", mesh.vertices.size(), {{"x", "float", ""}, {"y", "float", ""}, {"z", "float", ""}}},
                {"face", mesh.triangles.size(), {{"vertex_indices", "int", "uchar"}}}};
  PlyWriter w(path, h);
  for (const auto& v : mesh.vertices) w.Write(v.data(), 12);
  for (const auto& t : mesh.triangles) {
    w.Put(uint8_t{3});
    w.Write(t.data(), 12);
  }
  w.Close();
}

bool WithinOneVoxel(const VoxelSet& set, const VoxelKey& k) {
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (set.count({k.x + dx, k.y + dy, k.z + dz})) return true;
  return false;
}

SurfaceMetrics EvaluateSurface(const VoxelGrid& grid, const std::vector<Eigen::Vector3d>& true_surface,
                               const Eigen::AlignedBox3d& region) {
  VoxelSet truth, predicted;
  for (const auto& p : true_surface)
    if (region.contains(p)) truth.insert(grid.KeyOf(p));
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (grid.IsOccupied(k, v) && region.contains(grid.CenterOf(k))) predicted.insert(k);
  });
  SurfaceMetrics m;
  for (const auto& k : predicted) (WithinOneVoxel(truth, k) ? m.true_positive : m.false_positive)++;
  for (const auto& k : truth)
    if (!WithinOneVoxel(predicted, k)) ++m.false_negative;
  const double denom = static_cast<double>(m.true_positive + m.false_positive + m.false_negative);
  m.iou = denom > 0 ? static_cast<double>(m.true_positive) / denom : 0.0;
  m.precision = predicted.empty() ? 0.0 : static_cast<double>(m.true_positive) / static_cast<double>(predicted.size());
  m.recall = truth.empty() ? 0.0 : 1.0 - static_cast<double>(m.false_negative) / static_cast<double>(truth.size());
  return m;
}

namespace {

// Points hashed into cubic cells of side `cell`; Nearest searches the 27 cells around q.
class PointHash {
 public:
  PointHash(const std::vector<Eigen::Vector3d>& pts, double cell) : cell_(cell) {
    for (const auto& p : pts) cells_[Key(p)].push_back(p);
  }
  double Nearest(const Eigen::Vector3d& q, double cap) const {
    double best2 = cap * cap;
    const VoxelKey k = Key(q);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = cells_.find({k.x + dx, k.y + dy, k.z + dz});
          if (it == cells_.end()) continue;
          for (const auto& p : it->second) best2 = std::min(best2, (p - q).squaredNorm());
        }
    return std::sqrt(best2);
  }

 private:
  VoxelKey Key(const Eigen::Vector3d& p) const {
    return {static_cast<int32_t>(std::floor(p.x() / cell_)), static_cast<int32_t>(std::floor(p.y() / cell_)),
            static_cast<int32_t>(std::floor(p.z() / cell_))};
  }
  double cell_;
  std::unordered_map<VoxelKey, std::vector<Eigen::Vector3d>, VoxelKeyHash> cells_;
};

}  // namespace

MeshMetrics EvaluateMesh(const Mesh& mesh, const std::vector<Eigen::Vector3d>& true_surface,
                         const Eigen::AlignedBox3d& region, double tolerance, double max_distance) {
  SERDP_CHECK_ARG(tolerance > 0 && max_distance >= tolerance, "mesh tolerance must be in (0, max_distance]");
  std::vector<Eigen::Vector3d> truth, verts;
  for (const auto& p : true_surface)
    if (region.contains(p)) truth.push_back(p);
  for (const auto& v : mesh.vertices)
    if (region.contains(v.cast<double>())) verts.push_back(v.cast<double>());
  MeshMetrics m;
  m.vertices = verts.size();
  if (verts.empty() || truth.empty()) return m;
  const PointHash truth_hash(truth, max_distance), vert_hash(verts, tolerance);
  std::vector<double> d;
  d.reserve(verts.size());
  for (const auto& v : verts) d.push_back(truth_hash.Nearest(v, max_distance));
  std::sort(d.begin(), d.end());
  m.median_m = d[d.size() / 2];
  m.p90_m = d[d.size() * 9 / 10];
  size_t covered = 0;
  for (const auto& p : truth) covered += vert_hash.Nearest(p, tolerance) < tolerance;
  m.completeness = static_cast<double>(covered) / static_cast<double>(truth.size());
  return m;
}

double CarvedFraction(const VoxelGrid& grid, const std::function<bool(const Eigen::Vector3d&)>& is_free,
                      const Eigen::AlignedBox3d& region, CarveDenominator denominator, size_t* considered) {
  size_t n = 0, carved = 0;
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    const int free_evidence = v.sonar_free + v.vision_free;
    if (denominator == CarveDenominator::kSeenFree ? free_evidence == 0
                                                   : free_evidence + v.sonar_occupied + v.vision_occupied == 0)
      return;
    const Eigen::Vector3d c = grid.CenterOf(k);
    if (!region.contains(c) || !is_free(c)) return;
    ++n;
    carved += grid.LogOdds(k, v) < 0;
  });
  if (considered) *considered = n;
  return n ? static_cast<double>(carved) / static_cast<double>(n) : 0.0;
}

}  // namespace serdp::fusion
