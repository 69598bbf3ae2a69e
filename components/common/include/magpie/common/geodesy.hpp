// WGS84 geodetic <-> ECEF <-> local ENU conversions.
//
// Geodetic coordinates follow sensor_msgs/NavSatFix: latitude and longitude in degrees
// (north and east positive), altitude in metres above the WGS84 ellipsoid. The conversions are
// closed form (Heikkinen 1982 / Zhu 1993 for ECEF -> geodetic, refined by one Newton step), so
// a round trip is exact to well below a micrometre anywhere outside the Earth's core.
#pragma once

#include <string>

#include <Eigen/Core>

namespace magpie::common {

// WGS84 ellipsoid constants.
constexpr double kWgs84A = 6378137.0;                   // semi-major axis [m]
constexpr double kWgs84F = 1.0 / 298.257223563;         // flattening [-]
constexpr double kWgs84B = kWgs84A * (1.0 - kWgs84F);   // semi-minor axis [m]
constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);  // first eccentricity squared [-]

struct GeodeticPoint {
  double latitude_deg = 0.0;   // [-90, 90], north positive
  double longitude_deg = 0.0;  // [-180, 180], east positive
  double altitude_m = 0.0;     // above the WGS84 ellipsoid

  // Empty if valid, else a message naming the bad field and the expected range.
  std::string Validate() const;
};

// Earth-centred, Earth-fixed coordinates [m] of a geodetic point.
Eigen::Vector3d GeodeticToEcef(const GeodeticPoint& point);

// Geodetic point of ECEF coordinates [m]. Longitude in (-180, 180].
GeodeticPoint EcefToGeodetic(const Eigen::Vector3d& p_ecef);

// A local East-North-Up tangent frame (our world frame W) anchored at a geodetic origin.
class LocalEnuFrame {
public:
  // `origin` must be valid (see GeodeticPoint::Validate); invalid values are clamped to range.
  explicit LocalEnuFrame(const GeodeticPoint& origin);

  const GeodeticPoint& origin() const { return origin_; }
  // Rotation taking ECEF vectors into ENU: v_enu = R_EnuEcef() * v_ecef.
  const Eigen::Matrix3d& R_EnuEcef() const { return R_enu_ecef_; }

  Eigen::Vector3d EcefToEnu(const Eigen::Vector3d& p_ecef) const;
  Eigen::Vector3d EnuToEcef(const Eigen::Vector3d& p_enu) const;
  Eigen::Vector3d GeodeticToEnu(const GeodeticPoint& point) const;
  GeodeticPoint EnuToGeodetic(const Eigen::Vector3d& p_enu) const;

private:
  GeodeticPoint origin_;
  Eigen::Vector3d origin_ecef_;
  Eigen::Matrix3d R_enu_ecef_;
};

}  // namespace magpie::common
