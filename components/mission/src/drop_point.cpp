#include "magpie/mission/drop_point.hpp"

#include <limits>
#include <sstream>

namespace magpie::mission {

std::string DropPointOptions::Validate() const {
  std::ostringstream err;
  if (!(box_size_m.x() > 0.0 && box_size_m.x() <= 100.0 && box_size_m.y() > 0.0 && box_size_m.y() <= 100.0)) {
    err << "drop box size = [" << box_size_m.x() << ", " << box_size_m.y() << "], expected (0, 100] m each";
  } else if (!(margin_m >= 0.0 && margin_m <= 50.0)) {
    err << "drop margin_m = " << margin_m << ", expected [0, 50] m";
  } else if (!(occupied_radius_m > 0.0 && occupied_radius_m <= 20.0)) {
    err << "drop occupied_radius_m = " << occupied_radius_m << ", expected (0, 20] m";
  } else if (!(occupied_height_m > 0.0 && occupied_height_m <= 100.0)) {
    err << "drop occupied_height_m = " << occupied_height_m << ", expected (0, 100] m";
  } else if (!(wait_s >= 0.0 && wait_s <= 120.0)) {
    err << "drop wait_s = " << wait_s << ", expected [0, 120] s";
  }
  return err.str();
}

std::vector<Eigen::Vector2d> DropCandidates(const Eigen::Vector2d& center_W, const DropPointOptions& options) {
  std::vector<Eigen::Vector2d> out = {center_W};
  const Eigen::Vector2d half = 0.5 * options.box_size_m - Eigen::Vector2d::Constant(options.margin_m);
  if (half.x() <= 0.0 || half.y() <= 0.0) return out;
  for (const Eigen::Vector2d& s : {Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1), Eigen::Vector2d(1, 1),
                                  Eigen::Vector2d(-1, 1)}) {
    out.push_back(center_W + s.cwiseProduct(half));
  }
  for (const Eigen::Vector2d& s : {Eigen::Vector2d(0, -1), Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1),
                                  Eigen::Vector2d(-1, 0)}) {
    out.push_back(center_W + s.cwiseProduct(half));
  }
  return out;
}

namespace {
// Distance to the nearest occupying peer (+inf: none).
double NearestOccupant(const Eigen::Vector2d& p_W, double box_top_z, const std::vector<PeerState>& peers,
                       int64_t now_ns, const ClaimOptions& freshness, const DropPointOptions& options) {
  double best = std::numeric_limits<double>::infinity();
  for (const PeerState& peer : peers) {
    if (peer.on_ground || !PeerFresh(peer, now_ns, freshness)) continue;
    if (!(peer.p_WB.z() - box_top_z < options.occupied_height_m)) continue;
    const double d = (peer.p_WB.head<2>() - p_W).norm();
    if (d <= options.occupied_radius_m && d < best) best = d;
  }
  return best;
}
}  // namespace

bool DropPointOccupied(const Eigen::Vector2d& p_W, double box_top_z, const std::vector<PeerState>& peers,
                       int64_t now_ns, const ClaimOptions& freshness, const DropPointOptions& options) {
  return NearestOccupant(p_W, box_top_z, peers, now_ns, freshness, options) <
         std::numeric_limits<double>::infinity();
}

size_t ChooseDropPoint(const std::vector<Eigen::Vector2d>& candidates, double box_top_z,
                       const std::vector<PeerState>& peers, int64_t now_ns, const ClaimOptions& freshness,
                       const DropPointOptions& options, size_t rotate) {
  // The search order: the centre, the corners from `rotate`, the edge midpoints from `rotate`
  // (DropCandidates: 1 centre, then 4 corners, then 4 midpoints).
  std::vector<size_t> order = {0};
  for (size_t group = 1; group + 3 < candidates.size(); group += 4) {
    for (size_t k = 0; k < 4; ++k) order.push_back(group + (rotate + k) % 4);
  }
  for (size_t i = order.size(); i < candidates.size(); ++i) order.push_back(i);  // any other layout
  size_t best = 0;
  double best_d = -1.0;
  for (const size_t i : order) {
    const double d = NearestOccupant(candidates[i], box_top_z, peers, now_ns, freshness, options);
    if (d == std::numeric_limits<double>::infinity()) return i;
    if (d > best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

}  // namespace magpie::mission
