#include "magpie/planning/obstacle_map.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <queue>
#include <tuple>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <array>

namespace magpie::planning {
namespace {
constexpr double kSqrt2 = 1.4142135623730951;
constexpr double kSqrt3 = 1.7320508075688772;

// Reads a binary octree (.bt); false and *error naming the file when it cannot.
bool ReadTree(const std::string& path, octomap::OcTree* tree, std::string* error) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) {
    if (error) *error = path + ": cannot open";
    return false;
  }
  probe.close();
  if (!tree->readBinary(path)) {
    if (error) *error = path + ": not a binary octree (.bt)";
    return false;
  }
  return true;
}
}  // namespace

std::string ObstacleMapOptions::Validate() const {
  std::ostringstream err;
  if (!(clearance_m >= 0.0 && clearance_m <= 20.0)) {
    err << "clearance_m = " << clearance_m << ", expected [0, 20] m";
  } else if (!(voxel_size_m >= 0.05 && voxel_size_m <= 5.0)) {
    err << "voxel_size_m = " << voxel_size_m << ", expected [0.05, 5] m";
  } else if (!min_W.allFinite() || !max_W.allFinite() || !(min_W.array() < max_W.array()).all()) {
    err << "min_W/max_W = [" << min_W.transpose() << "]/[" << max_W.transpose()
        << "], expected finite with min < max on every axis (m)";
  } else if (!(snap_radius_m >= 0.0 && snap_radius_m <= 20.0)) {
    err << "snap_radius_m = " << snap_radius_m << ", expected [0, 20] m";
  } else if (max_expansions < 1000 || max_expansions > 100000000) {
    err << "max_expansions = " << max_expansions << ", expected [1000, 1e8]";
  } else if (max_voxels < 1000 || max_voxels > 200000000) {
    err << "max_voxels = " << max_voxels << ", expected [1000, 2e8]";
  }
  return err.str();
}

void ObstacleMap::Allocate() {
  error_ = options_.Validate();
  if (!error_.empty()) {
    error_ = "options: " + error_;
    return;
  }
  const Eigen::Vector3d extent = (options_.max_W - options_.min_W) / options_.voxel_size_m;
  nx_ = std::max<long>(1, static_cast<long>(std::ceil(extent.x() - 1e-9)));
  ny_ = std::max<long>(1, static_cast<long>(std::ceil(extent.y() - 1e-9)));
  nz_ = std::max<long>(1, static_cast<long>(std::ceil(extent.z() - 1e-9)));
  if (static_cast<double>(nx_) * ny_ * nz_ > static_cast<double>(options_.max_voxels)) {
    std::ostringstream err;
    err << "grid of " << nx_ << "x" << ny_ << "x" << nz_ << " voxels exceeds max_voxels = "
        << options_.max_voxels << " (raise voxel_size_m or shrink the box)";
    error_ = err.str();
    nx_ = ny_ = nz_ = 0;
    return;
  }
  blocked_.assign(static_cast<size_t>(nx_ * ny_ * nz_), 0);
}

ObstacleMap::ObstacleMap(const ObstacleMapOptions& options) : options_(options) { Allocate(); }

ObstacleMap::ObstacleMap(const octomap::OcTree& tree, const ObstacleMapOptions& options)
    : options_(options) {
  Allocate();
  if (!error_.empty()) return;
  const double v = options_.voxel_size_m;
  const double inflate = options_.clearance_m + 0.5 * std::sqrt(3.0) * v;
  // Pass 1: the grid voxels (also just outside the box, within the inflation reach) that an
  // occupied leaf overlaps. Many fine leaves fall into one planning voxel: inflating each voxel
  // once instead of each leaf is ~10x cheaper, and a voxel's cube contains the leaf parts inside
  // it, so the result is only more conservative.
  const long reach = static_cast<long>(std::ceil(inflate / v)) + 1;
  const long ex = nx_ + 2 * reach, ey = ny_ + 2 * reach;
  std::unordered_set<long> core;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::point3d c3 = it.getCoordinate();
    const Eigen::Vector3d c(c3.x(), c3.y(), c3.z());
    const double half = 0.5 * it.getSize();
    const Eigen::Vector3d lo = (c.array() - half - options_.min_W.array()) / v;
    const Eigen::Vector3d hi = (c.array() + half - options_.min_W.array()) / v;
    long i0[3], i1[3];
    const long n[3] = {nx_, ny_, nz_};
    bool relevant = true;
    for (int k = 0; k < 3; ++k) {
      i0[k] = std::max<long>(-reach, static_cast<long>(std::floor(lo[k])));
      i1[k] = std::min<long>(n[k] - 1 + reach, static_cast<long>(std::ceil(hi[k])) - 1);
      relevant = relevant && i0[k] <= i1[k];
    }
    if (!relevant) continue;
    for (long iz = i0[2]; iz <= i1[2]; ++iz) {
      for (long iy = i0[1]; iy <= i1[1]; ++iy) {
        for (long ix = i0[0]; ix <= i1[0]; ++ix) {
          core.insert((ix + reach) + ex * ((iy + reach) + ey * (iz + reach)));
        }
      }
    }
  }
  // Pass 2: every voxel centre within `inflate` of a core voxel's cube is blocked.
  std::vector<std::array<long, 3>> ball;
  for (long dz = -reach; dz <= reach; ++dz) {
    for (long dy = -reach; dy <= reach; ++dy) {
      for (long dx = -reach; dx <= reach; ++dx) {
        const Eigen::Vector3d d = (Eigen::Vector3d(static_cast<double>(std::abs(dx)),
                                                   static_cast<double>(std::abs(dy)),
                                                   static_cast<double>(std::abs(dz))) *
                                       v -
                                   Eigen::Vector3d::Constant(0.5 * v))
                                      .cwiseMax(0.0);
        if (d.norm() <= inflate) ball.push_back({dx, dy, dz});
      }
    }
  }
  std::vector<long> sorted(core.begin(), core.end());
  std::sort(sorted.begin(), sorted.end());  // deterministic order (the result is the same anyway)
  for (const long key : sorted) {
    const long cx = key % ex - reach;
    const long cy = (key / ex) % ey - reach;
    const long cz = key / (ex * ey) - reach;
    for (const auto& d : ball) {
      const long ix = cx + d[0], iy = cy + d[1], iz = cz + d[2];
      if (ix < 0 || iy < 0 || iz < 0 || ix >= nx_ || iy >= ny_ || iz >= nz_) continue;
      blocked_[static_cast<size_t>(Index(ix, iy, iz))] = 1;
    }
  }
  if (options_.unknown_is_occupied) {
    for (long iz = 0; iz < nz_; ++iz) {
      for (long iy = 0; iy < ny_; ++iy) {
        for (long ix = 0; ix < nx_; ++ix) {
          const Eigen::Vector3d q = Center(ix, iy, iz);
          if (tree.search(q.x(), q.y(), q.z()) == nullptr) {
            blocked_[static_cast<size_t>(Index(ix, iy, iz))] = 1;
          }
        }
      }
    }
  }
  blocked_count_ = std::count(blocked_.begin(), blocked_.end(), 1);
}

std::unique_ptr<ObstacleMap> ObstacleMap::FromFile(const std::string& path,
                                                   const ObstacleMapOptions& options,
                                                   std::string* error) {
  octomap::OcTree tree(0.1);
  if (!ReadTree(path, &tree, error)) return nullptr;
  auto map = std::make_unique<ObstacleMap>(tree, options);
  if (!map->error().empty()) {
    if (error) *error = path + ": " + map->error();
    return nullptr;
  }
  return map;
}

Eigen::Vector3d ObstacleMap::Center(long ix, long iy, long iz) const {
  return options_.min_W +
         options_.voxel_size_m * Eigen::Vector3d(static_cast<double>(ix) + 0.5,
                                                 static_cast<double>(iy) + 0.5,
                                                 static_cast<double>(iz) + 0.5);
}

bool ObstacleMap::InBox(const Eigen::Vector3d& p) const {
  return p.allFinite() && (p.array() >= options_.min_W.array()).all() &&
         (p.array() <= options_.max_W.array()).all();
}

bool ObstacleMap::ToVoxel(const Eigen::Vector3d& p, long* ix, long* iy, long* iz) const {
  if (blocked_.empty() || !InBox(p)) return false;
  const Eigen::Vector3d g = (p - options_.min_W) / options_.voxel_size_m;
  *ix = std::clamp<long>(static_cast<long>(std::floor(g.x())), 0, nx_ - 1);
  *iy = std::clamp<long>(static_cast<long>(std::floor(g.y())), 0, ny_ - 1);
  *iz = std::clamp<long>(static_cast<long>(std::floor(g.z())), 0, nz_ - 1);
  return true;
}

bool ObstacleMap::Blocked(long ix, long iy, long iz) const {
  if (ix < 0 || iy < 0 || iz < 0 || ix >= nx_ || iy >= ny_ || iz >= nz_) return true;
  return blocked_[static_cast<size_t>(Index(ix, iy, iz))] != 0;
}

bool ObstacleMap::IsFree(const Eigen::Vector3d& p_W) const {
  long ix, iy, iz;
  return ToVoxel(p_W, &ix, &iy, &iz) && !Blocked(ix, iy, iz);
}

bool ObstacleMap::SegmentFree(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W) const {
  long v[3], end[3];
  if (!ToVoxel(a_W, &v[0], &v[1], &v[2]) || !ToVoxel(b_W, &end[0], &end[1], &end[2])) {
    return false;
  }
  // Amanatides-Woo traversal in grid units.
  const Eigen::Vector3d g0 = (a_W - options_.min_W) / options_.voxel_size_m;
  const Eigen::Vector3d d = (b_W - a_W) / options_.voxel_size_m;
  long step[3];
  double t_max[3], t_delta[3];
  for (int k = 0; k < 3; ++k) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (d[k] > 0.0) {
      step[k] = 1;
      t_max[k] = (static_cast<double>(v[k] + 1) - g0[k]) / d[k];
      t_delta[k] = 1.0 / d[k];
    } else if (d[k] < 0.0) {
      step[k] = -1;
      t_max[k] = (static_cast<double>(v[k]) - g0[k]) / d[k];
      t_delta[k] = -1.0 / d[k];
    } else {
      step[k] = 0;
      t_max[k] = kInf;
      t_delta[k] = kInf;
    }
  }
  const long max_steps = nx_ + ny_ + nz_ + 3;
  for (long s = 0; s <= max_steps; ++s) {
    if (Blocked(v[0], v[1], v[2])) return false;
    if (v[0] == end[0] && v[1] == end[1] && v[2] == end[2]) return true;
    const int k = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2)
                                      : (t_max[1] < t_max[2] ? 1 : 2);
    if (t_max[k] > 1.0) return true;  // reached b inside the current voxel
    v[k] += step[k];
    t_max[k] += t_delta[k];
  }
  return true;
}

bool ObstacleMap::Snap(const Eigen::Vector3d& p, Eigen::Vector3d* out) const {
  if (IsFree(p)) {
    *out = p;
    return true;
  }
  if (blocked_.empty() || !p.allFinite()) return false;
  const double v = options_.voxel_size_m;
  const long r = static_cast<long>(std::ceil(options_.snap_radius_m / v));
  const Eigen::Vector3d g = (p - options_.min_W) / v;
  const long cx = static_cast<long>(std::floor(g.x()));
  const long cy = static_cast<long>(std::floor(g.y()));
  const long cz = static_cast<long>(std::floor(g.z()));
  double best = std::numeric_limits<double>::infinity();
  for (long iz = cz - r; iz <= cz + r; ++iz) {
    for (long iy = cy - r; iy <= cy + r; ++iy) {
      for (long ix = cx - r; ix <= cx + r; ++ix) {
        if (Blocked(ix, iy, iz)) continue;
        const Eigen::Vector3d q = Center(ix, iy, iz);
        const double dist = (q - p).norm();
        if (dist <= options_.snap_radius_m && dist < best) {
          best = dist;
          *out = q;
        }
      }
    }
  }
  return std::isfinite(best);
}

PathResult ObstacleMap::FindPath(const Eigen::Vector3d& start_W,
                                 const Eigen::Vector3d& goal_W) const {
  PathResult result;
  if (!error_.empty()) {
    result.error = "map: " + error_;
    return result;
  }
  if (!start_W.allFinite() || !goal_W.allFinite()) {
    result.error = "start or goal is not finite";
    return result;
  }
  Eigen::Vector3d start, goal;
  if (!Snap(start_W, &start)) {
    result.error = "start is blocked or outside the planning box with no free voxel within "
                   "snap_radius_m";
    return result;
  }
  if (!Snap(goal_W, &goal)) {
    result.error = "goal is blocked or outside the planning box with no free voxel within "
                   "snap_radius_m";
    return result;
  }
  auto finish = [&result]() {
    result.ok = true;
    result.length_m = 0.0;
    for (size_t i = 1; i < result.points_W.size(); ++i) {
      result.length_m += (result.points_W[i] - result.points_W[i - 1]).norm();
    }
    return result;
  };
  if (SegmentFree(start, goal)) {
    result.points_W = {start, goal};
    if (start != start_W) result.points_W.insert(result.points_W.begin(), start_W);
    if (goal != goal_W) result.points_W.push_back(goal_W);
    return finish();
  }
  result.used_search = true;
  long s[3], g[3];
  ToVoxel(start, &s[0], &s[1], &s[2]);
  ToVoxel(goal, &g[0], &g[1], &g[2]);
  const long start_idx = Index(s[0], s[1], s[2]);
  const long goal_idx = Index(g[0], g[1], g[2]);
  // Sparse node table: a query touches a tiny part of the grid (a dense table over a 110x90x19 m
  // box at 0.25 m would be ~100 MB per query).
  struct Node {
    double cost;
    long parent;
  };
  std::unordered_map<long, Node> nodes;
  nodes.reserve(1 << 16);
  // (f, -g, index): among equal f the deepest node first (with the octile heuristic a whole
  // family of optimal grid paths has equal f), then by index: deterministic.
  using Entry = std::tuple<double, double, long>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const double v = options_.voxel_size_m;
  // Heuristic: the 3D octile distance, the exact obstacle-free cost on the 26-connected grid
  // (admissible and consistent). Plain Euclidean distance underestimates every diagonal detour
  // and made A* expand a whole ellipsoid: ~790 k nodes for a 62 m transit past the tower in
  // mbzirc2017, against a few thousand with this one.
  auto h = [&](long ix, long iy, long iz) {
    long d[3] = {std::labs(ix - g[0]), std::labs(iy - g[1]), std::labs(iz - g[2])};
    std::sort(d, d + 3);  // d[0] <= d[1] <= d[2]
    return v * (kSqrt3 * static_cast<double>(d[0]) + kSqrt2 * static_cast<double>(d[1] - d[0]) +
                static_cast<double>(d[2] - d[1]));
  };
  nodes[start_idx] = Node{0.0, -1};
  open.push({h(s[0], s[1], s[2]), -0.0, start_idx});
  bool found = false;
  while (!open.empty()) {
    const double f = std::get<0>(open.top());
    const long idx = std::get<2>(open.top());
    open.pop();
    const long ix = idx % nx_;
    const long iy = (idx / nx_) % ny_;
    const long iz = idx / (nx_ * ny_);
    const double gc = nodes[idx].cost;
    if (f > gc + h(ix, iy, iz) + 1e-9) continue;  // stale entry
    if (idx == goal_idx) {
      found = true;
      break;
    }
    if (++result.expansions > options_.max_expansions) break;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const long jx = ix + dx, jy = iy + dy, jz = iz + dz;
          if (Blocked(jx, jy, jz)) continue;
          const double step = v * std::sqrt(static_cast<double>(dx * dx + dy * dy + dz * dz));
          const long j = Index(jx, jy, jz);
          const double nc = gc + step;
          auto it = nodes.find(j);
          if (it == nodes.end() || nc + 1e-9 < it->second.cost) {
            nodes[j] = Node{nc, idx};
            open.push({nc + h(jx, jy, jz), -nc, j});
          }
        }
      }
    }
  }
  if (!found) {
    result.error = result.expansions > options_.max_expansions
                       ? "A* exceeded max_expansions"
                       : "no free path between start and goal at this clearance";
    return result;
  }
  std::vector<Eigen::Vector3d> raw;
  for (long idx = goal_idx; idx != -1; idx = nodes[idx].parent) {
    raw.push_back(Center(idx % nx_, (idx / nx_) % ny_, idx / (nx_ * ny_)));
    if (idx == start_idx) break;
  }
  std::reverse(raw.begin(), raw.end());
  raw.front() = start;  // the exact (free) start and goal instead of voxel centres
  raw.back() = goal;
  // Shortcut smoothing.
  std::vector<Eigen::Vector3d> smooth{raw.front()};
  size_t i = 0;
  while (i + 1 < raw.size()) {
    size_t j = raw.size() - 1;
    while (j > i + 1 && !SegmentFree(raw[i], raw[j])) --j;
    smooth.push_back(raw[j]);
    i = j;
  }
  if (start != start_W) smooth.insert(smooth.begin(), start_W);
  if (goal != goal_W) smooth.push_back(goal_W);
  result.points_W = std::move(smooth);
  return finish();
}

bool ObstacleMap::RouteAroundObstacles(const Eigen::Vector3d& start_W, SweepPlan* plan) const {
  std::vector<Waypoint> out;
  Eigen::Vector3d prev = start_W;
  for (const Waypoint& wp : plan->waypoints) {
    if (!IsFree(wp.p_W)) {
      ++plan->skipped_waypoints;
      continue;
    }
    if (!SegmentFree(prev, wp.p_W)) {
      const PathResult path = FindPath(prev, wp.p_W);
      if (!path.ok) {
        plan->error = "no free path to waypoint at [" +
                      std::to_string(wp.p_W.x()) + ", " + std::to_string(wp.p_W.y()) + ", " +
                      std::to_string(wp.p_W.z()) + "]: " + path.error;
        plan->waypoints = out;
        plan->ok = false;
        return false;
      }
      for (size_t k = 1; k + 1 < path.points_W.size(); ++k) {
        Waypoint detour = wp;
        detour.p_W = path.points_W[k];
        detour.kind = WaypointKind::kDetour;
        out.push_back(detour);
      }
    }
    out.push_back(wp);
    prev = wp.p_W;
  }
  plan->waypoints = std::move(out);
  plan->length_m = 0.0;
  Eigen::Vector2d p = start_W.head<2>();
  for (size_t k = 0; k < plan->waypoints.size(); ++k) {
    const Eigen::Vector2d q = plan->waypoints[k].p_W.head<2>();
    if (k > 0) plan->length_m += (q - p).norm();
    p = q;
  }
  return true;
}

}  // namespace magpie::planning

namespace magpie::planning {

std::vector<common::Aabb> MergeOccupiedBoxes(const octomap::OcTree& tree) {
  const double res = tree.getResolution();
  // Occupied voxels at the tree's resolution, keyed by integer coordinates (voxel i spans
  // [i res, (i + 1) res)); a pruned leaf of size s covers (s / res)^3 of them.
  struct Key {
    long x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      return static_cast<size_t>(k.x * 73856093L ^ k.y * 19349663L ^ k.z * 83492791L);
    }
  };
  std::unordered_set<Key, KeyHash> occupied;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::point3d c = it.getCoordinate();
    const double half = 0.5 * it.getSize();
    const long n = std::max<long>(1, std::lround(it.getSize() / res));
    const long x0 = static_cast<long>(std::floor((c.x() - half) / res + 0.5));
    const long y0 = static_cast<long>(std::floor((c.y() - half) / res + 0.5));
    const long z0 = static_cast<long>(std::floor((c.z() - half) / res + 0.5));
    for (long dz = 0; dz < n; ++dz) {
      for (long dy = 0; dy < n; ++dy) {
        for (long dx = 0; dx < n; ++dx) occupied.insert({x0 + dx, y0 + dy, z0 + dz});
      }
    }
  }
  std::vector<Key> order(occupied.begin(), occupied.end());
  std::sort(order.begin(), order.end(), [](const Key& a, const Key& b) {
    return std::tie(a.z, a.y, a.x) < std::tie(b.z, b.y, b.x);
  });
  std::unordered_set<Key, KeyHash> used;
  auto free_voxel = [&](long x, long y, long z) {
    const Key k{x, y, z};
    return occupied.count(k) != 0 && used.count(k) == 0;
  };
  std::vector<common::Aabb> boxes;
  for (const Key& s : order) {
    if (used.count(s) != 0) continue;
    long x1 = s.x;
    while (free_voxel(x1 + 1, s.y, s.z)) ++x1;
    auto row_free = [&](long y, long z) {
      for (long x = s.x; x <= x1; ++x) {
        if (!free_voxel(x, y, z)) return false;
      }
      return true;
    };
    long y1 = s.y;
    while (row_free(y1 + 1, s.z)) ++y1;
    auto layer_free = [&](long z) {
      for (long y = s.y; y <= y1; ++y) {
        if (!row_free(y, z)) return false;
      }
      return true;
    };
    long z1 = s.z;
    while (layer_free(z1 + 1)) ++z1;
    for (long z = s.z; z <= z1; ++z) {
      for (long y = s.y; y <= y1; ++y) {
        for (long x = s.x; x <= x1; ++x) used.insert({x, y, z});
      }
    }
    common::Aabb b;
    b.lo_W = res * Eigen::Vector3d(static_cast<double>(s.x), static_cast<double>(s.y),
                                   static_cast<double>(s.z));
    b.hi_W = res * Eigen::Vector3d(static_cast<double>(x1 + 1), static_cast<double>(y1 + 1),
                                   static_cast<double>(z1 + 1));
    boxes.push_back(b);
  }
  return boxes;
}

bool LoadOccupiedBoxes(const std::string& path, std::vector<common::Aabb>* boxes,
                       std::string* error) {
  octomap::OcTree tree(0.1);
  if (!ReadTree(path, &tree, error)) return false;
  *boxes = MergeOccupiedBoxes(tree);
  return true;
}

}  // namespace magpie::planning
