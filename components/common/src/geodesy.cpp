#include "magpie/common/geodesy.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::common {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

// Prime vertical radius of curvature N(phi) [m].
double PrimeVerticalRadius(double sin_lat) {
  return kWgs84A / std::sqrt(1.0 - kWgs84E2 * sin_lat * sin_lat);
}

}  // namespace

std::string GeodeticPoint::Validate() const {
  std::ostringstream out;
  if (!std::isfinite(latitude_deg) || latitude_deg < -90.0 || latitude_deg > 90.0) {
    out << "latitude_deg = " << latitude_deg << ", expected a number in [-90, 90]";
  } else if (!std::isfinite(longitude_deg) || longitude_deg < -180.0 || longitude_deg > 180.0) {
    out << "longitude_deg = " << longitude_deg << ", expected a number in [-180, 180]";
  } else if (!std::isfinite(altitude_m) || altitude_m < -1.0e4 || altitude_m > 1.0e5) {
    out << "altitude_m = " << altitude_m << ", expected a number in [-10000, 100000]";
  }
  return out.str();
}

Eigen::Vector3d GeodeticToEcef(const GeodeticPoint& point) {
  const double lat = point.latitude_deg * kDegToRad;
  const double lon = point.longitude_deg * kDegToRad;
  const double sin_lat = std::sin(lat);
  const double cos_lat = std::cos(lat);
  const double n = PrimeVerticalRadius(sin_lat);
  const double h = point.altitude_m;
  return {(n + h) * cos_lat * std::cos(lon), (n + h) * cos_lat * std::sin(lon),
          (n * (1.0 - kWgs84E2) + h) * sin_lat};
}

GeodeticPoint EcefToGeodetic(const Eigen::Vector3d& p_ecef) {
  // Heikkinen's closed form (as given by Zhu 1993), exact up to rounding.
  const double x = p_ecef.x();
  const double y = p_ecef.y();
  const double z = p_ecef.z();
  const double a2 = kWgs84A * kWgs84A;
  const double b2 = kWgs84B * kWgs84B;
  const double e2 = kWgs84E2;
  const double ep2 = (a2 - b2) / b2;
  const double p = std::hypot(x, y);
  GeodeticPoint out;
  out.longitude_deg = std::atan2(y, x) * kRadToDeg;
  if (p < 1.0e-9) {  // On the polar axis.
    out.latitude_deg = z >= 0.0 ? 90.0 : -90.0;
    out.altitude_m = std::abs(z) - kWgs84B;
    return out;
  }
  const double f = 54.0 * b2 * z * z;
  const double g = p * p + (1.0 - e2) * z * z - e2 * (a2 - b2);
  const double c = e2 * e2 * f * p * p / (g * g * g);
  const double s = std::cbrt(1.0 + c + std::sqrt(c * c + 2.0 * c));
  const double k = s + 1.0 + 1.0 / s;
  const double pp = f / (3.0 * k * k * g * g);
  const double q = std::sqrt(1.0 + 2.0 * e2 * e2 * pp);
  const double r0_sq =
      0.5 * a2 * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z * z / (q * (1.0 + q)) - 0.5 * pp * p * p;
  const double r0 = -(pp * e2 * p) / (1.0 + q) + std::sqrt(std::max(0.0, r0_sq));
  const double u = std::hypot(p - e2 * r0, z);
  const double v = std::sqrt((p - e2 * r0) * (p - e2 * r0) + (1.0 - e2) * z * z);
  const double z0 = b2 * z / (kWgs84A * v);
  double lat = std::atan((z + ep2 * z0) / p);
  double h = u * (1.0 - b2 / (kWgs84A * v));
  // One Newton refinement on the exact relations removes the last rounding residue.
  for (int i = 0; i < 1; ++i) {
    const double sin_lat = std::sin(lat);
    const double cos_lat = std::cos(lat);
    const double n = PrimeVerticalRadius(sin_lat);
    // Residual of p = (N + h) cos(lat), z = (N (1 - e2) + h) sin(lat), projected on the normal
    // and the meridian tangent.
    const double dp = p - (n + h) * cos_lat;
    const double dz = z - (n * (1.0 - e2) + h) * sin_lat;
    h += dp * cos_lat + dz * sin_lat;
    const double m = kWgs84A * (1.0 - e2) / std::pow(1.0 - e2 * sin_lat * sin_lat, 1.5);
    lat += (-dp * sin_lat + dz * cos_lat) / (m + h);
  }
  out.latitude_deg = lat * kRadToDeg;
  out.altitude_m = h;
  return out;
}

LocalEnuFrame::LocalEnuFrame(const GeodeticPoint& origin) : origin_(origin) {
  origin_.latitude_deg =
      std::isfinite(origin.latitude_deg) ? std::clamp(origin.latitude_deg, -90.0, 90.0) : 0.0;
  origin_.longitude_deg =
      std::isfinite(origin.longitude_deg) ? std::clamp(origin.longitude_deg, -180.0, 180.0) : 0.0;
  origin_.altitude_m = std::isfinite(origin.altitude_m) ? origin.altitude_m : 0.0;
  origin_ecef_ = GeodeticToEcef(origin_);
  const double lat = origin_.latitude_deg * kDegToRad;
  const double lon = origin_.longitude_deg * kDegToRad;
  const double sl = std::sin(lat), cl = std::cos(lat), so = std::sin(lon), co = std::cos(lon);
  R_enu_ecef_ << -so, co, 0.0,  //
      -sl * co, -sl * so, cl,   //
      cl * co, cl * so, sl;
}

Eigen::Vector3d LocalEnuFrame::EcefToEnu(const Eigen::Vector3d& p_ecef) const {
  return R_enu_ecef_ * (p_ecef - origin_ecef_);
}

Eigen::Vector3d LocalEnuFrame::EnuToEcef(const Eigen::Vector3d& p_enu) const {
  return origin_ecef_ + R_enu_ecef_.transpose() * p_enu;
}

Eigen::Vector3d LocalEnuFrame::GeodeticToEnu(const GeodeticPoint& point) const {
  return EcefToEnu(GeodeticToEcef(point));
}

GeodeticPoint LocalEnuFrame::EnuToGeodetic(const Eigen::Vector3d& p_enu) const {
  return EcefToGeodetic(EnuToEcef(p_enu));
}

}  // namespace magpie::common
