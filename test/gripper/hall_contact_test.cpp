// The gripper's pure logic, without DDS: Hall contact inference and pulse spacing.
#include "magpie/gripper/hall_contact.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "magpie/sim/gripper.hpp"

namespace magpie::gripper {
namespace {

constexpr uint8_t kOff = 0, kSwitchingOn = 1, kOn = 2, kSwitchingOff = 3;

TEST(HallContact, DefaultsAreTheSimulatorsInMilliTesla) {
  const sim::GripperOptions sim_options;
  const HallContactOptions o;
  EXPECT_DOUBLE_EQ(o.baseline_off_mT, sim_options.hall_baseline_off_t * 1e3);
  EXPECT_DOUBLE_EQ(o.baseline_on_mT, sim_options.hall_baseline_on_t * 1e3);
  EXPECT_DOUBLE_EQ(o.change_off_mT, sim_options.hall_delta_off_t * 1e3);
  EXPECT_DOUBLE_EQ(o.change_on_mT, sim_options.hall_delta_on_t * 1e3);
  EXPECT_TRUE(o.IsValid());
}

TEST(HallContact, MagnetOnContactLowersTheReading) {
  HallContact h;
  HallDecision d;
  ASSERT_TRUE(h.Update(kOn, {12.0f, 12.1f, 11.9f, 12.0f}, &d));
  EXPECT_EQ(d.hall_contacts, 0);
  EXPECT_FALSE(d.contact);
  // Half the expected change (-3 mT) is the threshold: 8.9 counts, 9.1 does not.
  ASSERT_TRUE(h.Update(kOn, {6.0f, 8.9f, 9.1f, 12.0f}, &d));
  EXPECT_EQ(d.hall_contacts, 2);
  EXPECT_TRUE(d.contact);  // min_contact_sensors = 2
  ASSERT_TRUE(h.Update(kOn, {6.0f, 12.0f, 12.0f, 12.0f}, &d));
  EXPECT_EQ(d.hall_contacts, 1);
  EXPECT_FALSE(d.contact);
  // A reading moved the wrong way (up) is no contact.
  ASSERT_TRUE(h.Update(kOn, {18.0f, 18.0f, 18.0f, 18.0f}, &d));
  EXPECT_EQ(d.hall_contacts, 0);
}

TEST(HallContact, MagnetOffContactRaisesTheReading) {
  HallContact h;
  HallDecision d;
  ASSERT_TRUE(h.Update(kOff, {0.5f, 0.55f, 0.45f, 0.6f}, &d));
  EXPECT_EQ(d.hall_contacts, 0);
  ASSERT_TRUE(h.Update(kOff, {0.8f, 0.8f, 0.7f, 0.5f}, &d));
  EXPECT_EQ(d.hall_contacts, 3);
  EXPECT_TRUE(d.contact);
  // The ON model's readings are not contact with the magnet OFF, and the reverse.
  ASSERT_TRUE(h.Update(kOff, {0.1f, 0.1f, 0.1f, 0.1f}, &d));
  EXPECT_EQ(d.hall_contacts, 0);
}

TEST(HallContact, SwitchingKeepsThePreviousDecision) {
  HallContact h;
  HallDecision d;
  ASSERT_TRUE(h.Update(kOn, {6.0f, 6.0f, 6.0f, 6.0f}, &d));
  ASSERT_EQ(d.hall_contacts, 4);
  // While switching off the flux passes through everything: the decision holds.
  for (float x : {10.0f, 5.0f, 2.0f, 0.9f}) {
    ASSERT_TRUE(h.Update(kSwitchingOff, {x, x, x, x}, &d));
    EXPECT_EQ(d.hall_contacts, 4);
    EXPECT_TRUE(d.contact);
  }
  ASSERT_TRUE(h.Update(kOff, {0.5f, 0.5f, 0.5f, 0.5f}, &d));
  EXPECT_FALSE(d.contact);
  ASSERT_TRUE(h.Update(kSwitchingOn, {8.0f, 8.0f, 8.0f, 8.0f}, &d));
  EXPECT_FALSE(d.contact);
  EXPECT_EQ(h.stats().held_switching, 5u);
}

TEST(HallContact, NanAndUnknownMagnetStatesAreRejectedAndCounted) {
  HallContact h;
  HallDecision d;
  ASSERT_TRUE(h.Update(kOn, {6.0f, 6.0f, 12.0f, 12.0f}, &d));
  EXPECT_FALSE(h.Update(kOn, {NAN, 12.0f, 12.0f, 12.0f}, &d));
  EXPECT_FALSE(h.Update(kOn, {12.0f, INFINITY, 12.0f, 12.0f}, &d));
  EXPECT_FALSE(h.Update(7, {12.0f, 12.0f, 12.0f, 12.0f}, &d));
  EXPECT_EQ(d.hall_contacts, 2);  // unchanged
  EXPECT_EQ(h.stats().rejected_nonfinite, 2u);
  EXPECT_EQ(h.stats().rejected_magnet, 1u);
  EXPECT_EQ(h.stats().accepted, 1u);
}

TEST(HallContact, InvalidOptionsNameTheField) {
  HallContactOptions o;
  o.change_on_mT = 0.0;
  EXPECT_NE(o.Validate().find("change_on_mT"), std::string::npos);
  o = HallContactOptions();
  o.min_contact_sensors = 5;
  EXPECT_NE(o.Validate().find("min_contact_sensors"), std::string::npos);
  o = HallContactOptions();
  o.baseline_on_mT = NAN;
  EXPECT_NE(o.Validate().find("baseline_on_mT"), std::string::npos);
  HallContact h(o);
  EXPECT_FALSE(h.ok());
  EXPECT_FALSE(h.Update(kOn, {12.0f, 12.0f, 12.0f, 12.0f}));
}

TEST(PulseQueue, SpacesPulsesAndDelaysWithoutLosing) {
  PulseQueue q(200, 4);
  uint8_t a = 0;
  q.Push(1, 100);
  ASSERT_TRUE(q.PopDue(100, &a));
  EXPECT_EQ(a, 1);
  q.Push(3, 150);
  q.Push(2, 160);
  EXPECT_EQ(q.NextDueNs(), 300);
  EXPECT_FALSE(q.PopDue(299, &a));
  ASSERT_TRUE(q.PopDue(300, &a));
  EXPECT_EQ(a, 3);
  EXPECT_EQ(q.NextDueNs(), 500);
  ASSERT_TRUE(q.PopDue(520, &a));  // late is fine; the next interval counts from 520
  EXPECT_EQ(a, 2);
  q.Push(1, 600);
  EXPECT_EQ(q.NextDueNs(), 720);
  ASSERT_TRUE(q.PopDue(720, &a));
  q.Push(1, 1000);  // long after the last pulse: due at once
  EXPECT_EQ(q.NextDueNs(), 1000);
  ASSERT_TRUE(q.PopDue(1000, &a));
  EXPECT_EQ(q.sent(), 5u);
  EXPECT_EQ(q.delayed(), 3u);
  EXPECT_EQ(q.dropped(), 0u);
  // Overflow drops the oldest waiting pulse.
  for (uint8_t i = 1; i <= 5; ++i) q.Push(i, 1010);
  EXPECT_EQ(q.size(), 4u);
  EXPECT_EQ(q.dropped(), 1u);
  ASSERT_TRUE(q.PopDue(1200, &a));
  EXPECT_EQ(a, 2);
}

}  // namespace
}  // namespace magpie::gripper
