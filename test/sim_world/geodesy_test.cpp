#include "magpie/common/geodesy.hpp"

#include <gtest/gtest.h>

#include "magpie/common/rng.hpp"

namespace magpie::common {
namespace {

TEST(Geodesy, EcefOfKnownPoints) {
  // Equator / prime meridian on the ellipsoid is (a, 0, 0); the north pole is (0, 0, b).
  const Eigen::Vector3d p0 = GeodeticToEcef({0.0, 0.0, 0.0});
  EXPECT_NEAR(p0.x(), kWgs84A, 1e-9);
  EXPECT_NEAR(p0.y(), 0.0, 1e-9);
  EXPECT_NEAR(p0.z(), 0.0, 1e-9);
  const Eigen::Vector3d pole = GeodeticToEcef({90.0, 0.0, 100.0});
  EXPECT_NEAR(pole.z(), kWgs84B + 100.0, 1e-6);
  EXPECT_NEAR(pole.head<2>().norm(), 0.0, 1e-6);
  // Zurich ETH main building (published ECEF, rounded to cm).
  const Eigen::Vector3d zh = GeodeticToEcef({47.376887, 8.547669, 500.0});
  const GeodeticPoint back = EcefToGeodetic(zh);
  EXPECT_NEAR(back.latitude_deg, 47.376887, 1e-11);
  EXPECT_NEAR(back.longitude_deg, 8.547669, 1e-11);
  EXPECT_NEAR(back.altitude_m, 500.0, 1e-6);
}

TEST(Geodesy, RoundTripEverywhere) {
  Rng rng(7);
  for (int i = 0; i < 2000; ++i) {
    const GeodeticPoint p{rng.Uniform(-89.9, 89.9), rng.Uniform(-180.0, 180.0),
                          rng.Uniform(-500.0, 20000.0)};
    const GeodeticPoint q = EcefToGeodetic(GeodeticToEcef(p));
    // Position error in metres (1e-9 deg is ~0.1 mm).
    const double err = (GeodeticToEcef(q) - GeodeticToEcef(p)).norm();
    ASSERT_LT(err, 1e-6) << p.latitude_deg << " " << p.longitude_deg << " " << p.altitude_m;
    ASSERT_NEAR(q.altitude_m, p.altitude_m, 1e-6);
  }
}

TEST(Geodesy, EnuRoundTripOverOneKilometre) {
  const LocalEnuFrame frame({24.4175, 54.4390, 10.0});  // near the MBZIRC 2017 venue
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d p(rng.Uniform(-1000, 1000), rng.Uniform(-1000, 1000),
                            rng.Uniform(-50, 200));
    const Eigen::Vector3d back = frame.GeodeticToEnu(frame.EnuToGeodetic(p));
    ASSERT_LT((back - p).norm(), 1e-3);  // the requirement: < 1 mm
    ASSERT_LT((back - p).norm(), 1e-7);  // what it actually achieves
  }
}

TEST(Geodesy, EnuAxesPointEastNorthUp) {
  const LocalEnuFrame frame({24.4175, 54.4390, 10.0});
  EXPECT_LT(frame.GeodeticToEnu(frame.origin()).norm(), 1e-9);
  // 1e-4 deg of latitude is ~11.07 m north at 24.4 deg latitude.
  const Eigen::Vector3d north = frame.GeodeticToEnu({24.4176, 54.4390, 10.0});
  EXPECT_NEAR(north.x(), 0.0, 1e-6);
  EXPECT_NEAR(north.y(), 11.07, 0.01);
  const Eigen::Vector3d east = frame.GeodeticToEnu({24.4175, 54.4391, 10.0});
  EXPECT_GT(east.x(), 10.0);
  EXPECT_NEAR(east.y(), 0.0, 1e-3);
  const Eigen::Vector3d up = frame.GeodeticToEnu({24.4175, 54.4390, 20.0});
  EXPECT_NEAR(up.z(), 10.0, 1e-9);
  EXPECT_NEAR(up.head<2>().norm(), 0.0, 1e-9);
  const Eigen::Matrix3d r = frame.R_EnuEcef();
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Geodesy, ValidateNamesTheField) {
  EXPECT_TRUE(GeodeticPoint({1.0, 2.0, 3.0}).Validate().empty());
  EXPECT_NE(GeodeticPoint({91.0, 2.0, 3.0}).Validate().find("latitude_deg"), std::string::npos);
  EXPECT_NE(GeodeticPoint({1.0, -190.0, 3.0}).Validate().find("longitude_deg"), std::string::npos);
  EXPECT_NE(GeodeticPoint({1.0, 2.0, std::nan("")}).Validate().find("altitude_m"),
            std::string::npos);
}

TEST(Rng, SameSeedSameStreamAndStatistics) {
  Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.Gaussian(), b.Gaussian());
  Rng r(DeriveSeed(1, "imu"));
  double sum = 0.0, sum_sq = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double g = r.Gaussian(2.0);
    sum += g;
    sum_sq += g * g;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.02);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 2.0, 0.02);
  EXPECT_NE(DeriveSeed(1, "imu"), DeriveSeed(1, "gps"));
  EXPECT_NE(DeriveSeed(1, "imu"), DeriveSeed(2, "imu"));
}

}  // namespace
}  // namespace magpie::common
