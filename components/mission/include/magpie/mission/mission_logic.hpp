// The decentralized mission finite state machine (paper Sec. "Decentralized Finite State
// Machine"): after take-off an agent alternates between exploring its region and greedily picking
// up and delivering objects; it lands when the battery is low and it is not delivering, and at the
// end (sweep done, no known objects). Pure logic: the caller feeds MissionInputs each tick (any
// rate, stamps from the Clock) and publishes the MissionOutput; no DDS, no wall clock, no
// randomness, so the same inputs always give the same outputs.
//
// States, exits and timeouts: see docs/mission.md (table) and the comments in mission_logic.cpp.
#pragma once

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "magpie/mission/claims.hpp"
#include "magpie/mission/drop_point.hpp"
#include "magpie/mission/object_memory.hpp"
#include "magpie/mission/servoing.hpp"
#include "magpie/mission/takeover.hpp"
#include "magpie/mission/types.hpp"
#include "magpie/planning/obstacle_map.hpp"
#include "magpie/planning/sweep_planner.hpp"

namespace magpie::mission {

// Per-state timeouts, seconds, each (0, 1e5]. Idle and Landed wait for an operator: no timeout.
struct MissionTimeouts {
  double takeoff_s = 30.0;
  double explore_s = 1500.0;  // the whole sweep (time spent in Explore, cumulative)
  double servo_s = 40.0;
  double grasp_s = 20.0;
  double verify_s = 8.0;
  double deliver_s = 120.0;
  double release_s = 6.0;
  double recover_s = 20.0;
  double land_s = 90.0;
  double return_s = 300.0;  // the flight home (then land)
};

struct MissionOptions {
  std::string agent_id = "mav1";        // as in AgentState; tie-break of claims, non-empty
  double takeoff_altitude_m = 10.0;     // body z after take-off and for recover, (0.5, 200] m
  double transit_altitude_m = 10.0;     // body z for delivery transit, (0.5, 200] m
  double climb_speed_mps = 1.0;         // take-off / recover / verify climb, (0, 5] m/s
  double cruise_speed_mps = 3.0;        // sweep speed (the camera searches), (0, 15] m/s
  // Flights that do not search: deliveries, the way back to where the sweep broke off, the
  // routes around obstacles, revisits of remembered objects and the return home. 0: the cruise
  // speed. [0, 15] m/s.
  double transit_speed_mps = 0.0;
  double cruise_accel_mps2 = 1.0;       // slows down before waypoints, (0, 10] m/s^2
  double lookahead_m = 3.0;             // carrot distance along the path, (0, 50] m
  double waypoint_tolerance_m = 0.5;    // waypoint / altitude reached, (0, 10] m
  double ground_z_m = 0.0;              // ground height (body z when landed), [-1e4, 1e4] m
  double land_speed_mps = 0.5;          // the last land_slow_height_m of a landing, (0, 3] m/s
  // Above land_slow_height_m over the ground a landing descends this fast (as PX4 lands: fast,
  // then slow near the ground). 0: land_speed_mps all the way. [0, 3] m/s.
  double land_fast_speed_mps = 0.0;
  double land_slow_height_m = 2.0;      // [0, 100] m
  // Landed when body z - ground_z is below this (and |v| < 0.3 m/s): the vehicle's resting CoM
  // height (0.2 m for the simulated one) plus the estimator's vertical error, (0, 2] m. At the
  // resting height itself a few centimetres of estimate bias kept a landed vehicle "landing"
  // until land_s ran out.
  double landed_height_m = 0.4;
  double battery_low_v = 21.0;          // land below this unless delivering, [0, 100] V
  double battery_critical_v = 19.8;     // land below this even when delivering, [0, low] V
  double odometry_timeout_s = 0.5;      // vehicle state older than this: land, (0, 10] s
  // Take off only while the pre-flight checks' newest report (no older than
  // preflight_timeout_s, (0, 60] s) is ok (docs/hardware.md "Pre-flight checks").
  bool require_preflight = false;
  double preflight_timeout_s = 3.0;
  double track_timeout_s = 1.0;         // target track older than this: object lost, (0, 10] s
  double blind_height_m = 0.7;          // in the last part of the descent (gripper less than this
                                        // above the object) the gripper may hide the object from
                                        // the camera: [0, 5] m ...
  double blind_track_timeout_s = 3.0;   // ... there the descent continues on the last estimate
  // While servoing (approach and centring), the track may be unseen this long before the object
  // counts as lost: braking from cruise speed tilts the camera away for a moment, [0, 20] s.
  double servo_track_timeout_s = 3.0;
  // Recover retries once the target is seen again above this height (capped at the sweep
  // altitude), instead of climbing all the way first, [0.5, 100] m.
  double recover_retry_altitude_m = 3.0;
                                        // for this long, [0, 20] s
  int min_hall_contacts = 2;            // Hall sensors (of 4) needed for contact, [1, 4]
  double contact_loss_grace_s = 0.3;    // contact may drop out this long, [0, 5] s
  double contact_wait_s = 1.5;          // at the bottom of the descent without contact, [0, 20] s
  double verify_height_m = 1.5;         // climb this far with the object, [0.2, 20] m
  double verify_hold_s = 0.5;           // contact held at the verify height, [0, 10] s
  Eigen::Vector3d drop_box_W = Eigen::Vector3d(45.0, -4.0, 0.0);  // box centre, top z, ENU m
  double drop_height_m = 2.0;           // gripper height above the box to release, [0.3, 20] m
  double drop_tolerance_m = 0.5;        // release point reached, (0, 5] m
  // An agent that waits (sweep done: for objects peers claimed, for a helper) hovers at the
  // sweep altitude at least this far horizontally from every peer's claimed object, [0, 50] m.
  double wait_clearance_m = 4.0;
  // Release only when calm: horizontal speed at most release_max_speed_mps, [0.01, 5] m/s, and
  // the object's predicted landing point (the vehicle's position plus its horizontal velocity
  // times the fall time from its height above the box top) inside the box by at least
  // release_inset_m, [0, min(box_size_m) / 2) m. A release at transit speed within
  // drop_tolerance_m of the point can throw the object out of the box.
  double release_max_speed_mps = 0.3;
  double release_inset_m = 0.3;
  // Other release points of the box when a peer occupies the one we fly to (drop_point.hpp);
  // box_size_m is the drop box's x, y extent.
  DropPointOptions drop;
  double drop_approach_radius_m = 8.0;  // occupancy is judged within this horizontal distance of
                                        // the box centre, (0, 100] m
  double drop_exclusion_radius_m = 3.0; // tracks this close to the box are delivered objects,
                                        // [0, 50] m (horizontal)
  double carried_ignore_radius_m = 1.0; // while carrying, tracks this close are ours, [0, 10] m
  double release_wait_s = 1.0;          // after an off pulse before checking, (0, 10] s
  int release_retries = 2;              // extra off pulses, [0, 10]
  int transition_log_size = 32;         // transitions kept in MissionStatus, [1, 1000]
  int sweep_passes = 1;                 // fly the sweep this many times before "region done"
  // Sweep done: blacklisted objects get this many more rounds of attempts (failures reset)
  // before the agent lands, [0, 10].
  int blacklist_retry_rounds = 1;
  // Pick-ups next to mapped obstacles (SetStaticObstacles): the descent column above an object
  // (from the vehicle's grasp height up to transit_altitude_m) must keep the vehicle centre this
  // far from every obstacle box, else a static object is blacklisted (with the reason in the
  // transition log) and a moving one is followed at the servo height, not descended on, until it
  // is clear, for at most blocked_follow_s, [0, 20] m; 0 = no check. Keep it above the position
  // controller's static_clearance_m (which would stop the descent beside the obstacle anyway).
  double pick_clearance_m = 1.1;
  double blocked_follow_s = 15.0;     // (0, 1e4] s
  double static_speed_mps = 0.1;      // tracks slower than this count as static here, [0, 10] m/s
                                        // (moving objects can slip past one pass), [1, 100]
  MissionTimeouts timeouts;
  ServoOptions servo;
  ClaimOptions claims;
  ObjectMemoryOptions memory;           // memory.max_failures: blacklist after N failed attempts
  TakeoverOptions takeover;             // sweeping lost members' regions (SetTeam)

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

class MissionLogic {
 public:
  // nullptr and *error set when the options are invalid or the sweep plan is not ok. `map` may be
  // null (no obstacles); it must outlive the logic.
  static std::unique_ptr<MissionLogic> Create(const MissionOptions& options,
                                              planning::SweepPlan sweep,
                                              const planning::ObstacleMap* map,
                                              std::string* error);

  // One step. Stamps must not go backwards (such a tick is rejected and the last output repeated).
  MissionOutput Tick(const MissionInputs& in);

  Mode mode() const { return mode_; }
  // Why a start command would be refused now (no fresh vehicle state, battery low, the
  // pre-flight checks), empty when it would be accepted. As of the last Tick.
  std::string StartBlocker() const;
  const planning::SweepProgress& progress() const { return progress_; }
  const ObjectMemory& memory() const { return memory_; }
  const MissionStatus& status() const { return status_; }
  const MissionOptions& options() const { return options_; }
  // The team: every member's sweep plan (plans[own_index] is this agent's own, the one given to
  // Create), for taking over the unswept part of a lost member's region (takeover.hpp). Without
  // it there is no takeover. false and *error when own_index is out of range.
  bool SetTeam(std::vector<planning::SweepPlan> plans, int own_index, std::string* error);
  // Pieces of lost members' regions this agent sweeps after its own (empty: none).
  const std::vector<TakeoverPiece>& takeover_pieces() const { return pieces_; }
  // The surveyed obstacles as boxes in W (planning::LoadOccupiedBoxes); replaces the previous.
  void SetStaticObstacles(std::vector<common::Aabb> boxes) { static_boxes_ = std::move(boxes); }
  // Where to land from p: p itself, or the nearest point whose column is clear of the mapped
  // obstacles and lost members' vehicles by pick_clearance_m (at p's height).
  Eigen::Vector3d LandingSpot(const Eigen::Vector3d& p) const;
  // Smallest distance from the vehicle centre's descent column above the object at p_WO (grasp
  // height .. transit_altitude_m) to a mapped box or a lost member's vehicle; +inf without.
  double DescentClearance(const Eigen::Vector3d& p_WO) const;

 private:
  MissionLogic(const MissionOptions& options, planning::SweepPlan sweep,
               const planning::ObstacleMap* map);

  void ReadInputs(const MissionInputs& in);
  // `op`: the operator's command (status, log), nullptr for the component's own (auto start).
  void HandleCommand(Command command, const OperatorCommand* op);
  void LogTransition(Mode to, const std::string& reason);  // the log entry of Enter
  // Pause keeps the paused state's variables untouched; Resume restores it (timeouts do not run
  // while paused).
  void Pause(const std::string& reason);
  void Resume(const std::string& reason);
  void Step(const MissionInputs& in);
  void Enter(Mode to, const std::string& reason);
  MissionOutput Output(const MissionInputs& in);

  // State steps (each may call Enter once).
  void StepTakeOff();
  void StepExplore(const MissionInputs& in);
  void StepServo(const MissionInputs& in);
  void StepGrasp(const MissionInputs& in);
  void StepVerify();
  void StepDeliver();
  void StepRelease();
  void StepRecover(const MissionInputs& in);
  void StepLand();
  void StepReturn();

  double Elapsed() const;   // s in the current mode
  double Timeout(Mode m) const;
  bool Contact() const {
    return gripper_.contact || gripper_.hall_contacts >= options_.min_hall_contacts;
  }
  bool ContactLostTooLong();
  bool Reached(const Eigen::Vector3d& p) const;
  // The release conditions beyond the point (release_max_speed_mps, release_inset_m).
  bool CalmRelease() const;
  Eigen::Vector3d GripperNow() const;
  int SelectCandidate(const MissionInputs& in);
  bool PeerBeatsObject(const MissionInputs& in, const TrackedObject& t) const;
  // Gives the target up (and enters `to`) when another agent's claim on it wins.
  bool YieldIfOutclaimed(const MissionInputs& in, Mode to, const char* context);
  void FailTarget();  // counts a failed attempt on the target (may blacklist it)
  // Lost members from the peers' states; re-splits their remainder when the set changes.
  void UpdateTakeover(const MissionInputs& in);
  // The first piece not yet swept (-1: none), and its next waypoint (nullptr: none).
  int OpenPiece() const;
  const planning::Waypoint* TakeoverWaypoint() const;
  void UpdateHelp();
  bool HelpOpen() const { return help_.region >= 0 && help_next_ < help_.end; }
  // Our own sweep's next target: waypoint next_index, or the cut point inside the leg into
  // own_end_ where a helper takes over. False once the own sweep is done.
  bool OwnSweepTarget(Eigen::Vector3d* p, double* yaw) const;
  bool OwnSweepDone() const {
    Eigen::Vector3d p;
    double yaw;
    return !OwnSweepTarget(&p, &yaw);
  }
  // The help piece's next target: its cut point first when it starts inside a leg.
  const Eigen::Vector3d HelpTarget() const;
  // Where our sweep has got to, as a cut position (waypoint index - 1 + fraction of the leg
  // into it), from the vehicle or the point where the sweep broke off.
  double ProgressPosition() const;
  std::string MemberName(int index) const;
  // Where to hover while waiting (for peers' claims, for a helper): mission_logic.cpp.
  Eigen::Vector3d WaitPoint(const MissionInputs& in) const;
  bool DescentBlocked(const Eigen::Vector3d& p_WO) const {
    return options_.pick_clearance_m > 0.0 && DescentClearance(p_WO) < options_.pick_clearance_m;
  }
  void Pulse(MagnetCommand magnet);
  std::vector<Eigen::Vector3d> Transit(const Eigen::Vector3d& from, const Eigen::Vector3d& to);
  // The route from `from` to the release point drop_candidates_[drop_index_]: over it at
  // `altitude`, then down (empty: no path).
  std::vector<Eigen::Vector3d> DropRoute(const Eigen::Vector3d& from, double altitude);
  // Moves to another release point when a peer has occupied ours for drop.wait_s.
  void UpdateDropPoint();
  bool ExploreTarget(Eigen::Vector3d* target, double* yaw) const;
  void AdvanceExplore();
  // Reference moving along the segment from -> to at cruise speed (slowing down with
  // cruise_accel_mps2 towards `to`), never more than lookahead_m ahead of the vehicle's projection.
  // `speed`: the segment's cruise speed (the sweep's or the transit's).
  PositionReference Carrot(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double yaw,
                           double speed);
  double TransitSpeed() const;
  double LandSpeed() const;  // at the reference's height z_ramp_
  PositionReference Hold(const Eigen::Vector3d& p, double yaw) const;

  MissionOptions options_;
  planning::SweepPlan sweep_;
  const planning::ObstacleMap* map_;
  std::vector<common::Aabb> static_boxes_;
  std::vector<planning::SweepPlan> team_plans_;
  int own_index_ = -1;
  std::vector<int> lost_;                 // team indices, sorted
  // Where the lost members were last heard: their vehicles came down there (the FCU failsafe
  // lands in place), unseen by anyone's avoidance, so descents keep clear of them like of the
  // mapped obstacles (DescentClearance).
  std::vector<common::Aabb> lost_vehicles_;
  std::vector<TakeoverPiece> pieces_;     // ours, in order
  std::vector<size_t> piece_next_;        // per piece: next waypoint to fly
  std::vector<bool> piece_started_;       // per piece: transit to it planned
  // Helping live members (takeover.hpp "Helping a live member").
  std::vector<MemberState> members_;      // per team index, as last heard (UpdateTakeover)
  std::map<int, std::string> member_names_;  // team index -> agent id, as heard
  TakeoverPiece help_;                    // our offer; region -1: none
  size_t help_next_ = 0;                  // next waypoint of it to fly
  bool help_started_ = false;             // transit to it planned
  bool help_reached_start_ = false;       // at its cut point (pieces starting inside a leg)
  size_t own_end_ = 0;                    // our own sweep ends here (a helper sweeps the rest) ...
  double own_end_fraction_ = 0.0;         // ... inside the leg into own_end_ (CutPoint)
  bool own_end_reached_ = false;          // at that cut point
  size_t tail_done_from_ = 0;             // a helper reported our sweep from this cut on done
  double tail_done_fraction_ = 0.0;
  int helper_index_ = -1;                 // team index of the helper our sweep waits for
  bool waiting_for_helper_ = false;       // hovering at wait_W_ for a helper (either side)
  int64_t flight_since_ns_ = -1;          // take-off time (never-heard members)
  int64_t awake_since_ns_ = 0;            // ticking without a gap since then

  Mode mode_ = Mode::kIdle;
  Mode paused_from_ = Mode::kIdle;     // the state a pause interrupted
  int64_t paused_elapsed_ns_ = 0;      // time spent in it before the pause
  Eigen::Vector3d pause_hold_W_ = Eigen::Vector3d::Zero();
  double pause_yaw_ = 0.0;
  Eigen::Vector3d home_W_ = Eigen::Vector3d::Zero();  // where the last take-off started
  bool return_pending_ = false;        // return-and-land after the delivery in hand
  int64_t now_ns_ = 0;
  int64_t mode_since_ns_ = 0;
  bool have_tick_ = false;
  double dt_s_ = 0.0;
  double explore_time_s_ = 0.0;
  MissionOutput last_output_;

  bool have_vehicle_ = false;
  bool vehicle_fresh_ = false;
  VehicleState vehicle_;
  GripperState gripper_;
  bool battery_low_ = false;
  bool have_preflight_ = false;
  PreflightState preflight_;
  bool battery_critical_ = false;
  double battery_v_ = 0.0;

  MissionStatus status_;
  ObjectMemory memory_;
  planning::SweepProgress progress_;

  // Path following (explore detours, delivery).
  std::vector<Eigen::Vector3d> route_;
  size_t route_index_ = 0;
  Eigen::Vector3d segment_start_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d carrot_from_ = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d carrot_to_ = Eigen::Vector3d::Constant(std::nan(""));
  double carrot_s_ = 0.0;  // arc length of the reference along the current segment, m
  double carrot_v_ = 0.0;  // the reference's speed along it, m/s
  int revisit_id_ = -1;
  int sweep_pass_ = 1;  // the pass being flown
  int retry_round_ = 0;  // blacklist rounds used
  int retry_unseen_ = 0;     // pardoned objects not found where they were remembered
  bool retry_swept_ = false; // the extra sweep for them has been flown

  // Target object and claim.
  int target_id_ = -1;
  Claim claim_;
  ClaimJudge claim_judge_;  // the peers' claims that count
  // Delivery: the release point (an index into drop_candidates_) and since when a peer occupies it.
  std::vector<Eigen::Vector2d> drop_candidates_;
  size_t drop_index_ = 0;
  int64_t drop_occupied_since_ns_ = -1;
  bool waiting_for_claims_ = false;  // sweep done, hovering at wait_W_ for objects others claimed
  Eigen::Vector3d wait_W_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d wait_from_W_ = Eigen::Vector3d::Zero();  // where the vehicle was when it began
  MissionInputs judged_;    // this tick's inputs with the peers' claims judged
  double yaw_hold_ = 0.0;
  int64_t centred_since_ns_ = -1;
  int64_t blocked_since_ns_ = -1;  // servo target next to an obstacle since then
  double z_ref_G_ = 0.0;
  int64_t last_pulse_ns_ = 0;
  int64_t bottom_since_ns_ = -1;
  int64_t contact_lost_since_ns_ = -1;
  int64_t hold_since_ns_ = -1;
  int release_attempts_ = 0;
  Eigen::Vector3d hold_W_ = Eigen::Vector3d::Zero();  // take-off / verify / release / land point
  double z_ramp_ = 0.0;                                // take-off / recover / land ramp, body z
  GripperCommand gripper_cmd_;
};

}  // namespace magpie::mission
