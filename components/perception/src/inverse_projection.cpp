#include "magpie/perception/inverse_projection.hpp"

#include <cmath>

namespace magpie::perception {

bool InverseProject(const Eigen::Vector3d& u1n, const Eigen::Vector3d& u2n,
                    const Eigen::Vector3d& n_C, double distance_m, InverseProjection* out) {
  if (!u1n.allFinite() || !u2n.allFinite() || !n_C.allFinite() || !std::isfinite(distance_m) ||
      !(distance_m > 0.0)) {
    return false;
  }
  const double n_u1 = n_C.dot(u1n);
  const double n_u2 = n_C.dot(u2n);
  // Denominator shared by equations (5) and (6).
  const double denominator = (n_u2 * u1n - n_u1 * u2n).norm();
  if (!(denominator > 1e-12 * u1n.norm() * u2n.norm() * n_C.norm())) return false;
  // Both rays must hit the plane on the same side (otherwise no plane point pair exists with
  // p1 - p2 perpendicular to n_O along these rays in front of the camera).
  if (n_u1 * n_u2 <= 0.0) return false;
  const double lambda1 = std::abs(n_u2) / denominator;  // equation (5)
  const double lambda2 = std::abs(n_u1) / denominator;  // equation (6)
  out->p1_C = lambda1 * distance_m * u1n;               // equation (3)
  out->p2_C = lambda2 * distance_m * u2n;               // equation (4)
  if (!(out->p1_C.z() > 0.0) || !(out->p2_C.z() > 0.0)) return false;
  out->p_C = 0.5 * (out->p1_C + out->p2_C);  // "mean of p1 and p2 as the centre"
  return true;
}

}  // namespace magpie::perception
