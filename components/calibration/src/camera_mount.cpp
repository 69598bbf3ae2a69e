#include "magpie/calibration/camera_mount.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "magpie/object_detection/camera_mount.hpp"

namespace magpie::calibration {
namespace {

Eigen::Matrix3d RNadir() { return perception::CameraMountT_BC(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).linear(); }

// Residual of one sighting: the measured pixel minus the surveyed point projected through
// T_WB * T_BC, with R_BC = R_BC0 * Exp(dtheta) and p_BC the optical centre in B.
struct Reprojection {
  Reprojection(const Sighting& s, const Pinhole& k, const Eigen::Matrix3d& R_BC0)
      : uv(s.uv_px), camera(k), R0(R_BC0) {
    // The surveyed point in B, fixed: p_B = R_WB^T (p_W - p_WB).
    p_B = s.T_WB.linear().transpose() * (s.p_W_m - s.T_WB.translation());
  }
  template <class T>
  bool operator()(const T* dtheta, const T* p_BC, T* residual) const {
    // p_C = R_BC^T (p_B - p_BC) = Exp(dtheta)^T R0^T (p_B - p_BC).
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = T(p_B[i]) - p_BC[i];
    T q[3];
    for (int i = 0; i < 3; ++i) q[i] = T(R0(0, i)) * d[0] + T(R0(1, i)) * d[1] + T(R0(2, i)) * d[2];
    const T minus[3] = {-dtheta[0], -dtheta[1], -dtheta[2]};
    T p_C[3];
    ceres::AngleAxisRotatePoint(minus, q, p_C);
    if (p_C[2] < T(1e-3)) p_C[2] = T(1e-3);  // behind the camera: checked before the solve
    residual[0] = T(camera.fx) * p_C[0] / p_C[2] + T(camera.cx) - T(uv.x());
    residual[1] = T(camera.fy) * p_C[1] / p_C[2] + T(camera.cy) - T(uv.y());
    return true;
  }
  Eigen::Vector2d uv;
  Pinhole camera;
  Eigen::Matrix3d R0;
  Eigen::Vector3d p_B;
};

double Rms(const std::vector<double>& squared) {
  if (squared.empty()) return 0.0;
  double s = 0.0;
  for (double x : squared) s += x;
  return std::sqrt(s / static_cast<double>(squared.size()));
}

}  // namespace

Eigen::Isometry3d MountT_BC(const CameraMount& m) { return perception::CameraMountT_BC(m.p_BC_m, m.rpy_offset_rad); }

Eigen::Vector3d RpyOffsetOf(const Eigen::Matrix3d& R_BC) {
  const Eigen::Matrix3d r = RNadir().transpose() * R_BC;  // Rz(yaw) Ry(pitch) Rx(roll)
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return {roll, pitch, yaw};
}

double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

bool Reproject(const Pinhole& camera, const Eigen::Isometry3d& T_BC, const Eigen::Isometry3d& T_WB,
               const Eigen::Vector3d& p_W, Eigen::Vector2d* uv) {
  const Eigen::Vector3d p_C = (T_WB * T_BC).inverse() * p_W;
  if (!(p_C.z() > 1e-3)) return false;
  *uv = camera.Project(p_C);
  return true;
}

bool SolveCameraMount(const std::vector<Sighting>& sightings, const Pinhole& camera,
                      const CameraMount& initial, const MountSolveOptions& options,
                      MountSolveResult* result, std::string* error) {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(camera.fx > 0.0 && camera.fy > 0.0)) return fail("the camera's fx and fy must be > 0");
  if (sightings.size() < 10) {
    return fail("only " + std::to_string(sightings.size()) + " sightings of surveyed discs (at least 10 needed)");
  }
  const Eigen::Isometry3d T_BC0 = MountT_BC(initial);
  std::vector<double> before;
  for (const Sighting& s : sightings) {
    Eigen::Vector2d uv;
    if (!Reproject(camera, T_BC0, s.T_WB, s.p_W_m, &uv)) {
      return fail("a sighting at " + std::to_string(s.stamp_ns * 1e-9) + " s is behind the camera at the initial mount");
    }
    before.push_back((uv - s.uv_px).squaredNorm());
  }
  double dtheta[3] = {0.0, 0.0, 0.0};
  double p_BC[3] = {initial.p_BC_m.x(), initial.p_BC_m.y(), initial.p_BC_m.z()};
  ceres::Problem problem;
  for (const Sighting& s : sightings) {
    auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 3, 3>(new Reprojection(s, camera, T_BC0.linear()));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_px), dtheta, p_BC);
  }
  if (!options.estimate_translation) problem.SetParameterBlockConstant(p_BC);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) return fail("Ceres found no usable solution: " + summary.BriefReport());

  MountSolveResult r;
  const Eigen::Vector3d w(dtheta[0], dtheta[1], dtheta[2]);
  const Eigen::Matrix3d R_BC =
      T_BC0.linear() * (w.norm() > 0.0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                       : Eigen::Matrix3d::Identity());
  r.mount.p_BC_m = Eigen::Vector3d(p_BC[0], p_BC[1], p_BC[2]);
  r.mount.rpy_offset_rad = RpyOffsetOf(R_BC);
  r.sightings = static_cast<int>(sightings.size());
  r.rms_before_px = Rms(before);
  const Eigen::Isometry3d T_BC = MountT_BC(r.mount);
  std::vector<double> after;
  for (const Sighting& s : sightings) {
    Eigen::Vector2d uv;
    if (!Reproject(camera, T_BC, s.T_WB, s.p_W_m, &uv)) continue;
    const double e2 = (uv - s.uv_px).squaredNorm();
    if (e2 < options.inlier_px * options.inlier_px) after.push_back(e2);
  }
  r.inliers = static_cast<int>(after.size());
  r.rms_after_px = Rms(after);
  // 1-sigma from the Gauss-Newton covariance, scaled by the inliers' residual variance.
  ceres::Covariance::Options co;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{dtheta, dtheta}};
  if (options.estimate_translation) blocks.push_back({p_BC, p_BC});
  if (covariance.Compute(blocks, &problem)) {
    double c[9];
    const double scale = r.inliers > 6 ? r.rms_after_px * r.rms_after_px / 2.0 : 1.0;
    covariance.GetCovarianceBlock(dtheta, dtheta, c);
    for (int i = 0; i < 3; ++i) r.rotation_sigma_rad[i] = std::sqrt(std::max(0.0, c[4 * i] * scale));
    if (options.estimate_translation) {
      covariance.GetCovarianceBlock(p_BC, p_BC, c);
      for (int i = 0; i < 3; ++i) r.translation_sigma_m[i] = std::sqrt(std::max(0.0, c[4 * i] * scale));
    }
  }
  r.report = summary.BriefReport();
  *result = r;
  return true;
}

std::vector<Sighting> Associate(const std::vector<Detection>& detections,
                                const std::vector<Eigen::Isometry3d>& poses,
                                const std::vector<SurveyedDisc>& survey, const Pinhole& camera,
                                const CameraMount& mount, const AssociationOptions& options,
                                int* unmatched) {
  std::vector<Sighting> out;
  int missed = 0;
  const Eigen::Isometry3d T_BC = MountT_BC(mount);
  for (size_t i = 0; i < detections.size() && i < poses.size(); ++i) {
    const Detection& d = detections[i];
    double best = std::numeric_limits<double>::infinity(), second = best;
    int best_disc = -1;
    for (size_t k = 0; k < survey.size(); ++k) {
      if (survey[k].color != d.color) continue;
      Eigen::Vector2d uv;
      if (!Reproject(camera, T_BC, poses[i], survey[k].p_W_m, &uv)) continue;
      const double e = (uv - d.uv_px).norm();
      if (e < best) {
        second = best;
        best = e;
        best_disc = static_cast<int>(k);
      } else if (e < second) {
        second = e;
      }
    }
    if (best_disc < 0 || best > options.gate_px || second < options.ambiguity_ratio * best) {
      ++missed;
      continue;
    }
    Sighting s;
    s.stamp_ns = d.stamp_ns;
    s.uv_px = d.uv_px;
    s.T_WB = poses[i];
    s.p_W_m = survey[static_cast<size_t>(best_disc)].p_W_m;
    s.disc = best_disc;
    out.push_back(s);
  }
  if (unmatched) *unmatched = missed;
  return out;
}

}  // namespace magpie::calibration
