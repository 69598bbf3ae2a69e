// The flight controller's offboard-loss failsafe, as a PX4-class FCU does it (PX4: offboard lost
// after COM_OF_LOSS_T, then Hold, then Land at MPC_LAND_SPEED, land detector, disarm): when the
// companion stack's attitude commands stop -- a killed or frozen container, a dead link to the
// FCU -- the FCU holds its position on its own estimator, then descends at land_speed_mps,
// detects the touchdown and disarms. The vehicle comes down gently instead of falling.
//
// Mode machine (Step() once per physics step):
//   offboard --(no command for command_timeout_s)--> hold --(hold_s)--> land --(on ground)-->
//   disarmed   (on the ground already: offboard -> disarmed at once)
//   hold / land / disarmed --(commands back without a gap for resume_s, and either above
//   min_resume_height_m or disarmed on the ground)--> offboard
// The stack takes over again only from a safe state: after a steady stream of commands (a
// stuttering stack does not flip control back and forth), and not in the last metre of a
// failsafe landing (it finishes; the stack may take off again from the ground).
//
// The FCU's estimate is its own (PX4's EKF2 on the FCU's IMU, baro and GNSS), not the magpie
// stack's: in the simulator it is the vehicle state, as an FCU estimator good to a few
// centimetres, which is all a hold and a slow descent need.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "magpie/sim/hover_controller.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::sim {

struct FcuFailsafeOptions {
  double command_timeout_s = 0.5;    // offboard lost after this gap (PX4 COM_OF_LOSS_T), [0.01, 10] s
  double hold_s = 2.0;               // hover in place before descending, [0, 60] s
  double land_speed_mps = 0.7;       // descent speed (PX4 MPC_LAND_SPEED), [0.1, 3] m/s
  double resume_s = 1.0;             // commands back without a gap this long before the stack
                                     // has control again, [0, 60] s
  double min_resume_height_m = 1.0;  // ... and only above this height (or landed), [0, 100] m
  // The FCU's position loop in hold and land (no vertical integral: it would wind up on the
  // descent ramp and speed the touchdown up).
  HoverControllerOptions position = [] {
    HoverControllerOptions o;
    o.ki_z = 0.0;
    return o;
  }();

  std::string Validate() const;
};

enum class FcuMode : uint8_t { kOffboard, kHold, kLand, kDisarmed };
const char* ToString(FcuMode mode);

class FcuFailsafe {
 public:
  explicit FcuFailsafe(const FcuFailsafeOptions& options = {});

  // One physics step at now_ns. last_command_ns: when the stack's last accepted command came
  // (-1: never; a vehicle never commanded is not armed and stays as it is). estimate: the FCU's
  // state estimate; mass_kg with payload; ground_z_m: ground height. Returns true when the
  // failsafe commands the vehicle (*out set), false when the stack's last command applies.
  bool Step(int64_t now_ns, int64_t last_command_ns, const MulticopterState& estimate,
            double mass_kg, double ground_z_m, AttitudeThrustInput* out);

  FcuMode mode() const { return mode_; }
  // Times a failsafe started (offboard -> hold) and times the stack took over again.
  int activations() const { return activations_; }
  int resumptions() const { return resumptions_; }

 private:
  FcuFailsafeOptions options_;
  HoverController position_;
  FcuMode mode_ = FcuMode::kOffboard;
  int64_t mode_since_ns_ = 0;
  int64_t last_step_ns_ = -1;
  int64_t back_since_ns_ = -1;  // commands fresh without a gap since then (-1: not now)
  Eigen::Vector3d hold_W_ = Eigen::Vector3d::Zero();
  double hold_yaw_rad_ = 0.0;
  double z_ref_ = 0.0;
  int activations_ = 0;
  int resumptions_ = 0;
};

}  // namespace magpie::sim
