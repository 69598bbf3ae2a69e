// One navigation epoch from NAV-PVT (+ NAV-HPPOSLLH of the same iTOW) and its mapping to the
// fields of sensor_msgs/NavSatFix, with the conventions of magpie's simulator (docs/hardware.md,
// "GNSS (u-blox)"). Pure: the adapter copies NavSatFixFields into the DDS message.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magpie/ublox/messages.hpp"

namespace magpie::ublox {

struct GnssFix {
  uint32_t itow_ms = 0;
  FixType fix_type = FixType::kNoFix;
  bool gnss_fix_ok = false;
  bool diff_soln = false;
  CarrierSolution carrier = CarrierSolution::kNone;
  uint8_t num_sv = 0;
  bool position_valid = false;  // NAV-PVT's invalidLlh clear
  bool high_precision = false;  // position and accuracies from NAV-HPPOSLLH
  double latitude_deg = 0.0;    // WGS84
  double longitude_deg = 0.0;
  double height_m = 0.0;  // above the ellipsoid
  double h_acc_m = 0.0;   // the receiver's horizontal / vertical accuracy estimates
  double v_acc_m = 0.0;
  int64_t stamp_ns = 0;     // arrival of the epoch's first frame (the caller's clock)
  int64_t complete_ns = 0;  // when the epoch was complete: its last frame's arrival, or when
                            // a NAV-PVT stopped waiting for its NAV-HPPOSLLH
};

// The epoch NAV-PVT alone describes (standard precision: 1e-7 deg, mm).
GnssFix FixFromPvt(const NavPvt& pvt, int64_t arrival_ns);
// Position and accuracies replaced by NAV-HPPOSLLH's (1e-9 deg, 0.1 mm) unless it is invalid.
void RefineWithHppos(const NavHpposllh& hp, GnssFix* fix);

struct AssemblerCounters {
  uint64_t epochs = 0;        // epochs handed out (one per NAV-PVT)
  uint64_t paired = 0;        // ... of which with their NAV-HPPOSLLH
  uint64_t pvt_only = 0;      // ... of which without it although high_precision (lost or late)
  uint64_t orphan_hppos = 0;  // NAV-HPPOSLLH dropped: no NAV-PVT of its iTOW came
  // Invariants: epochs + waiting() == NAV-PVT added;
  //             paired + orphan_hppos + hp_waiting() == NAV-HPPOSLLH added (high_precision).
};

// Pairs NAV-PVT and NAV-HPPOSLLH by iTOW (the receiver sends NAV-PVT first, but either order
// works). With high_precision off, every NAV-PVT is an epoch at once. With it on, a NAV-PVT
// waits for its NAV-HPPOSLLH until a message of another epoch arrives or `max_wait_ns` has
// passed (Expire), then goes out alone (counted in pvt_only).
class EpochAssembler {
 public:
  EpochAssembler(bool high_precision, int64_t max_wait_ns)
      : high_precision_(high_precision), max_wait_ns_(max_wait_ns) {}
  // Completed epochs are appended to `out`, oldest first.
  void Add(const NavPvt& m, int64_t arrival_ns, std::vector<GnssFix>* out);
  void Add(const NavHpposllh& m, int64_t arrival_ns, std::vector<GnssFix>* out);
  void Expire(int64_t now_ns, std::vector<GnssFix>* out);
  void Reset();
  bool waiting() const { return pending_pvt_.has_value(); }
  bool hp_waiting() const { return pending_hp_.has_value(); }
  const AssemblerCounters& counters() const { return counters_; }

 private:
  void Emit(GnssFix fix, bool paired, std::vector<GnssFix>* out);
  bool high_precision_;
  int64_t max_wait_ns_;
  std::optional<GnssFix> pending_pvt_;
  std::optional<NavHpposllh> pending_hp_;
  int64_t pending_hp_arrival_ns_ = 0;
  AssemblerCounters counters_;
};

// sensor_msgs/NavSatStatus and NavSatFix constants (the IDL's; the adapter static_asserts that
// they match the generated ones).
namespace navsat {
constexpr int8_t kStatusNoFix = -1;
constexpr int8_t kStatusFix = 0;
constexpr int8_t kStatusSbasFix = 1;
constexpr int8_t kStatusGbasFix = 2;
constexpr uint16_t kServiceGps = 1;
constexpr uint8_t kCovarianceUnknown = 0;
constexpr uint8_t kCovarianceDiagonalKnown = 2;
}  // namespace navsat

struct NavSatFixFields {
  int8_t status = navsat::kStatusNoFix;
  uint16_t service = navsat::kServiceGps;
  double latitude_deg = 0.0;
  double longitude_deg = 0.0;
  double altitude_m = 0.0;                // above the WGS84 ellipsoid
  std::array<double, 9> covariance{};     // m^2, ENU, row-major
  uint8_t covariance_type = navsat::kCovarianceUnknown;
};

struct MappingOptions {
  // An RTK float solution reports at least this horizontal sigma [m]: state_estimation tells
  // float from fixed by sigma_h > rtk_float_sigma_m (0.1 m), as the simulator's 0.3 m / 0.02 m.
  double float_min_sigma_m = 0.15;
};

enum class MapResult {
  kFix,       // a position to publish
  kNoFix,     // no usable position (status NO_FIX, covariance unknown)
  kRejected,  // non-finite or out-of-range values: nothing to publish
};

// status:   NO_FIX (-1)  invalidLlh, !gnssFixOK, or fixType not 3D / GNSS+dead reckoning
//           GBAS_FIX (2) carrSoln float or fixed (RTK), as the simulator
//           SBAS_FIX (1) diffSoln without carrier solution (SBAS or code-differential)
//           FIX (0)      otherwise (single point)
// position: NAV-HPPOSLLH's when it came, else NAV-PVT's; altitude above the ellipsoid
// covariance: diag(sigma_h^2, sigma_h^2, sigma_v^2), ENU, DIAGONAL_KNOWN; sigma_h = hAcc
//           (floored at float_min_sigma_m for RTK float), sigma_v = vAcc
// service:  SERVICE_GPS, as the simulator.
MapResult ToNavSatFix(const GnssFix& fix, const MappingOptions& options, NavSatFixFields* out,
                      std::string* why = nullptr);

}  // namespace magpie::ublox
