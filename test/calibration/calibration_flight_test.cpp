// A calibration flight end to end (bringup/scenarios/calibration_flight.yaml, shortened): the
// full stack flies over the surveyed discs with its camera mounted 3 degrees and 5 cm off the
// nominal, magpie_record's recorder writes the flight to MCAP, the calibration reads only that
// file and recovers the rotation; the position as well as the state estimate's mean error over
// the flight allows (with the simulator's true poses: to a millimetre). The negative control:
// the nominal mount reprojects the surveyed discs tens of pixels off.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include "magpie/eval/calibration_flight.hpp"

namespace magpie::eval {
namespace {

TEST(CalibrationFlight, RecoversTheInjectedMountFromARecordedFlight) {
  sim::MissionRunOptions o;
  o.scenario_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/calibration_flight.yaml";
  o.progress_period_s = 0.0;
  o.time_limit_s = 150.0;
  o.work_dir = std::string(MAGPIE_BINARY_DIR) + "/tmp_calibration_flight_" + std::to_string(getpid());
  CalibrationFlight f;
  std::string error;
  ASSERT_TRUE(FlyCalibrationFlight(o, calibration::CalibrationOptions(), &f, &error)) << error;
  EXPECT_EQ(f.mission.collisions, 0);
  EXPECT_EQ(f.mission.crashes, 0);
  EXPECT_GT(f.estimate.result.solve.sightings, 500);
  // Negative control: the nominal mount is 3 degrees off, tens of pixels.
  EXPECT_GT(f.estimate.result.rms_initial_px, 20.0);
  EXPECT_LT(f.estimate.result.solve.rms_after_px, 5.0);
  EXPECT_LT(f.estimate.rotation_error_deg, 0.2);
  // The position: the state estimate's mean error over the sightings goes into it one to one.
  EXPECT_LT(f.estimate.translation_error_m, 0.05);
  EXPECT_LT((f.estimate.translation_error_B_m + f.pose_error_mean_m).norm(), 0.01)
      << "the error is the state estimate's mean error";
  // With the simulator's true poses: the detector's pixels are that good.
  EXPECT_LT(f.ideal.rotation_error_deg, 0.02);
  EXPECT_LT(f.ideal.translation_error_m, 0.003);
  std::printf("rotation %.3f deg, position %.2f cm (estimate's mean error %.2f cm); true poses: %.4f deg, %.3f cm\n",
              f.estimate.rotation_error_deg, f.estimate.translation_error_m * 100, f.pose_error_mean_m.norm() * 100,
              f.ideal.rotation_error_deg, f.ideal.translation_error_m * 100);
  std::filesystem::remove_all(o.work_dir);
}

}  // namespace
}  // namespace magpie::eval
