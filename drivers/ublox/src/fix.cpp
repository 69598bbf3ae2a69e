#include "magpie/ublox/fix.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::ublox {

GnssFix FixFromPvt(const NavPvt& pvt, int64_t arrival_ns) {
  GnssFix f;
  f.itow_ms = pvt.itow_ms;
  f.fix_type = static_cast<FixType>(pvt.fix_type);
  f.gnss_fix_ok = pvt.gnss_fix_ok();
  f.diff_soln = pvt.diff_soln();
  f.carrier = pvt.carrier();
  f.num_sv = pvt.num_sv;
  f.position_valid = !pvt.invalid_llh();
  f.latitude_deg = pvt.lat_1e7deg * 1e-7;
  f.longitude_deg = pvt.lon_1e7deg * 1e-7;
  f.height_m = pvt.height_mm * 1e-3;
  f.h_acc_m = pvt.h_acc_mm * 1e-3;
  f.v_acc_m = pvt.v_acc_mm * 1e-3;
  f.stamp_ns = arrival_ns;
  f.complete_ns = arrival_ns;
  return f;
}

void RefineWithHppos(const NavHpposllh& hp, GnssFix* fix) {
  if (hp.invalid_llh()) return;
  // Integer sums first (1e-9 deg, 0.1 mm), one rounding at the end.
  fix->latitude_deg = (static_cast<int64_t>(hp.lat_1e7deg) * 100 + hp.lat_hp_1e9deg) * 1e-9;
  fix->longitude_deg = (static_cast<int64_t>(hp.lon_1e7deg) * 100 + hp.lon_hp_1e9deg) * 1e-9;
  fix->height_m = (static_cast<int64_t>(hp.height_mm) * 10 + hp.height_hp_01mm) * 1e-4;
  fix->h_acc_m = hp.h_acc_01mm * 1e-4;
  fix->v_acc_m = hp.v_acc_01mm * 1e-4;
  fix->high_precision = true;
}

void EpochAssembler::Emit(GnssFix fix, bool paired, std::vector<GnssFix>* out) {
  ++counters_.epochs;
  if (paired) {
    ++counters_.paired;
  } else if (high_precision_) {
    ++counters_.pvt_only;
  }
  out->push_back(fix);
}

void EpochAssembler::Add(const NavPvt& m, int64_t arrival_ns, std::vector<GnssFix>* out) {
  if (!high_precision_) {
    Emit(FixFromPvt(m, arrival_ns), false, out);
    return;
  }
  if (pending_pvt_) {  // its NAV-HPPOSLLH never came
    pending_pvt_->complete_ns = arrival_ns;
    Emit(*pending_pvt_, false, out);
    pending_pvt_.reset();
  }
  GnssFix fix = FixFromPvt(m, arrival_ns);
  if (pending_hp_) {
    if (pending_hp_->itow_ms == m.itow_ms) {  // NAV-HPPOSLLH first
      RefineWithHppos(*pending_hp_, &fix);
      fix.stamp_ns = std::min(fix.stamp_ns, pending_hp_arrival_ns_);
      pending_hp_.reset();
      Emit(fix, true, out);
      return;
    }
    ++counters_.orphan_hppos;
    pending_hp_.reset();
  }
  pending_pvt_ = fix;
}

void EpochAssembler::Add(const NavHpposllh& m, int64_t arrival_ns, std::vector<GnssFix>* out) {
  if (!high_precision_) return;  // not configured: ignored
  if (pending_pvt_ && pending_pvt_->itow_ms == m.itow_ms) {
    GnssFix fix = *pending_pvt_;
    pending_pvt_.reset();
    RefineWithHppos(m, &fix);
    fix.complete_ns = arrival_ns;
    Emit(fix, true, out);
    return;
  }
  if (pending_pvt_) {  // another epoch's: that NAV-PVT goes alone
    pending_pvt_->complete_ns = arrival_ns;
    Emit(*pending_pvt_, false, out);
    pending_pvt_.reset();
  }
  if (pending_hp_) ++counters_.orphan_hppos;
  pending_hp_ = m;
  pending_hp_arrival_ns_ = arrival_ns;
}

void EpochAssembler::Expire(int64_t now_ns, std::vector<GnssFix>* out) {
  if (pending_pvt_ && now_ns - pending_pvt_->stamp_ns >= max_wait_ns_) {
    GnssFix fix = *pending_pvt_;
    pending_pvt_.reset();
    fix.complete_ns = now_ns;
    Emit(fix, false, out);
  }
}

void EpochAssembler::Reset() {
  pending_pvt_.reset();
  pending_hp_.reset();
}

MapResult ToNavSatFix(const GnssFix& fix, const MappingOptions& options, NavSatFixFields* out,
                      std::string* why) {
  auto reject = [&](const std::string& text) {
    if (why) *why = text;
    return MapResult::kRejected;
  };
  NavSatFixFields m;
  m.service = navsat::kServiceGps;
  const bool position_finite = std::isfinite(fix.latitude_deg) && std::isfinite(fix.longitude_deg) &&
                               std::isfinite(fix.height_m);
  const bool usable = fix.position_valid && fix.gnss_fix_ok &&
                      (fix.fix_type == FixType::k3d || fix.fix_type == FixType::kGnssDeadReckoning);
  if (usable) {
    if (!position_finite) return reject("position not finite");
    if (std::fabs(fix.latitude_deg) > 90.0 || std::fabs(fix.longitude_deg) > 180.0) {
      return reject("latitude/longitude outside [-90, 90] / [-180, 180] deg");
    }
    double sigma_h = fix.h_acc_m;
    const double sigma_v = fix.v_acc_m;
    if (!(std::isfinite(sigma_h) && sigma_h > 0.0) || !(std::isfinite(sigma_v) && sigma_v > 0.0)) {
      return reject("accuracy estimates hAcc/vAcc must be finite and > 0 m for a fix");
    }
    if (fix.carrier == CarrierSolution::kFloat) sigma_h = std::max(sigma_h, options.float_min_sigma_m);
    m.status = fix.carrier != CarrierSolution::kNone ? navsat::kStatusGbasFix
               : fix.diff_soln                       ? navsat::kStatusSbasFix
                                                     : navsat::kStatusFix;
    m.latitude_deg = fix.latitude_deg;
    m.longitude_deg = fix.longitude_deg;
    m.altitude_m = fix.height_m;
    m.covariance[0] = sigma_h * sigma_h;
    m.covariance[4] = sigma_h * sigma_h;
    m.covariance[8] = sigma_v * sigma_v;
    m.covariance_type = navsat::kCovarianceDiagonalKnown;
    *out = m;
    return MapResult::kFix;
  }
  m.status = navsat::kStatusNoFix;
  if (fix.position_valid && position_finite && std::fabs(fix.latitude_deg) <= 90.0 &&
      std::fabs(fix.longitude_deg) <= 180.0) {
    m.latitude_deg = fix.latitude_deg;
    m.longitude_deg = fix.longitude_deg;
    m.altitude_m = fix.height_m;
  }
  m.covariance_type = navsat::kCovarianceUnknown;
  *out = m;
  return MapResult::kNoFix;
}

}  // namespace magpie::ublox
