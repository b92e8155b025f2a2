// The calibration and the simulated wearer on the compiled hand model, without
// a serial line: the conversion formula against the model, the wearer's
// contacts, and a calibration from simulated samples against the truth.
#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <set>
#include <memory>
#include <string>

#include "dag/glove/calibrate.h"
#include "dag/glove/calibration.h"
#include "dag/glove/poses.h"
#include "dag/glove/wearer.h"
#include "dag/registry.h"

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;

std::unique_ptr<Model> Hand() { return LoadModel("hand"); }

Calibration Truth(int sensors) {
  return ReadCalibration(std::string(DAG_GLOVE_TEST_DATA) + "/truth_" +
                         std::to_string(sensors) + ".json");
}

std::vector<Pose> Protocol() { return ReadPoses(DAG_GLOVE_POSES); }

// The model at a calibration and raw values, against the model at the
// identity calibration with raw = the joint angles of Calibration::JointAngles:
// the same hand, so the two formulas agree.
TEST(Calibration, JointAnglesAreTheModels) {
  const std::unique_ptr<Model> hand = Hand();
  const HandParams params(*hand);
  for (int sensors : {22, 18}) {
    const Calibration truth = Truth(sensors);
    std::array<double, kSensors> raw{};
    for (int k = 0; k < kSensors; ++k) raw[k] = 40 + 7 * k;
    std::vector<double> q = hand->DefaultParams();
    params.SetCalibration(truth, &q);
    params.SetRaw(raw, &q);
    const Evaluation a = hand->EvaluateAt(q, false);

    Calibration identity;
    identity.gain.fill(1.0);
    std::vector<double> qi = hand->DefaultParams();
    params.SetCalibration(identity, &qi);
    params.SetRaw(truth.JointAngles(raw), &qi);
    const Evaluation b = hand->EvaluateAt(qi, false);
    ASSERT_EQ(a.positions.size(), b.positions.size());
    for (size_t i = 0; i < a.positions.size(); ++i) {
      EXPECT_NEAR(a.positions[i], b.positions[i], 1e-9) << "coordinate " << i;
    }
    // And the inverse.
    const std::array<double, kSensors> back = truth.RawFor(truth.JointAngles(raw));
    for (int k = 0; k < kSensors; ++k) {
      if (sensors == 18 && IsDip(k)) continue;
      EXPECT_NEAR(back[k], raw[k], 1e-9) << SensorNames()[k];
    }
  }
}

TEST(Calibration, JsonRoundTripAndErrors) {
  const Calibration truth = Truth(18);
  const Calibration again = ParseCalibration(CalibrationJson(truth), "x.json");
  EXPECT_EQ(again.sensors, 18);
  for (int k = 0; k < kSensors; ++k) {
    EXPECT_DOUBLE_EQ(again.gain[k], truth.gain[k]);
    EXPECT_DOUBLE_EQ(again.offset[k], truth.offset[k]);
  }
  EXPECT_DOUBLE_EQ(again.dip_coupling, truth.dip_coupling);
  try {
    ParseCalibration(R"({"sensors": 22, "gain": [1, 2], "offset": []})", "c.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "c.json: 'gain' must be an array of 22 numbers");
  }
}

TEST(Poses, ProtocolFileAndErrors) {
  const std::vector<Pose> poses = Protocol();
  ASSERT_NE(FindPose(poses, "flat"), nullptr);
  EXPECT_EQ(FindPose(poses, "flat")->angles.size(), 22u);
  // A fist around the bar wraps the thumb over the fingers: it cannot lie
  // straight along an index finger that is bent 90 degrees, so the fist leaves
  // the thumb free (the wearer holds it wrapped, hold_deg).
  const Pose* fist = FindPose(poses, "fist");
  ASSERT_NE(fist, nullptr);
  for (const char* thumb : {"thumb_roll", "thumb_mcp", "thumb_ip", "thumb_abduction"}) {
    EXPECT_EQ(fist->angles.count(FindSensor(thumb)), 0u) << thumb;
    EXPECT_GT(fist->hold.at(FindSensor(thumb)), 5 * kDegree) << thumb;
  }
  ASSERT_NE(FindPose(poses, "pinch_index"), nullptr);
  EXPECT_TRUE(FindPose(poses, "pinch_index")->is_contact());
  try {
    ParsePoses(R"({"poses": [{"name": "a", "instruction": "x", "tolerance_deg": 1,
                              "angles_deg": {"index_mpc": 3}}]})",
               "p.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(),
                 "p.json: poses[0] (a): unknown joint 'index_mpc'; did you mean "
                 "'index_mcp'?");
  }
}

TEST(Wearer, ContactPosesTouch) {
  const std::unique_ptr<Model> hand = Hand();
  Wearer wearer(*hand, Protocol(), Truth(22), Wearer::Options());
  double t = 0.0;
  for (const Pose& pose : wearer.poses()) {
    if (!pose.is_contact()) continue;
    wearer.TakePose(pose.name, t);
    const double start = t;
    for (int i = 0; i < 50; ++i) {
      t += 0.01;
      const std::array<double, kSensors> a = wearer.Angles(t);
      if (t - start > Wearer::Options().transition_seconds) {
        EXPECT_LT(wearer.ContactDistance(pose, a), 0.01) << pose.name;
      }
    }
    t += 0.5;
  }
}

TEST(Wearer, KnownPosesAreHeldNearTheirAngles) {
  const std::unique_ptr<Model> hand = Hand();
  Wearer wearer(*hand, Protocol(), Truth(22), Wearer::Options());
  const Pose& fist = *FindPose(wearer.poses(), "fist");
  wearer.TakePose("fist", 1.0);
  const std::array<double, kSensors> a = wearer.Angles(2.0);
  for (const auto& [k, target] : fist.angles) {
    EXPECT_NEAR(a[k], target, 5 * fist.tolerance + 2 * kDegree) << SensorNames()[k];
  }
}

// A calibration from simulated samples (the protocol's poses, 150 samples each
// at 100 Hz, through the truth and sensor noise) recovers the truth.
void CalibrateAndCheck(int sensors, uint32_t seed) {
  const std::unique_ptr<Model> hand = Hand();
  const HandParams params(*hand);
  const std::vector<Pose> poses = Protocol();
  const Calibration truth = Truth(sensors);
  Wearer::Options options;
  options.seed = seed;
  Wearer wearer(*hand, poses, truth, options);
  std::vector<PoseSamples> samples;
  double t = 0.0;
  for (const Pose& pose : wearer.poses()) {
    wearer.TakePose(pose.name, t);
    t += 0.5;
    PoseSamples s;
    s.pose = FindPose(poses, pose.name);
    for (int i = 0; i < 200; ++i, t += 0.01) {
      std::vector<uint8_t> raw;
      wearer.Raw(t, &raw);
      s.records.push_back(raw);
    }
    samples.push_back(s);
  }
  const Calibration initial = params.DefaultCalibration(hand->DefaultParams(), sensors);
  const CalibrationResult result = Calibrate(*hand, samples, initial, CalibrateOptions());
  EXPECT_TRUE(result.converged) << result.solver_report;
  std::set<std::string> held;
  for (int p : result.held) held.insert(hand->param(p).name);
  std::set<std::string> expected = {"dip_coupling"};
  if (sensors == 18) {
    for (int k : {6, 9, 13, 17}) {
      expected.insert("gain[" + std::to_string(k) + "]");
      expected.insert("offset[" + std::to_string(k) + "]");
    }
  }
  EXPECT_EQ(held, expected);
  const Calibration& got = result.calibration;
  for (int k = 0; k < kSensors; ++k) {
    if (sensors == 18 && IsDip(k)) continue;
    const double gain_error = (got.gain[k] - truth.gain[k]) / truth.gain[k];
    EXPECT_LT(std::abs(gain_error), 0.015) << SensorNames()[k] << " seed " << seed;
    EXPECT_LT(std::abs(got.offset[k] - truth.offset[k]), 0.5)
        << SensorNames()[k] << " seed " << seed;
    std::printf("  %-24s  gain %+6.2f %%  offset %+5.2f\n", SensorNames()[k],
                100 * gain_error, got.offset[k] - truth.offset[k]);
    if (KindOfSensor(k) == SensorKind::kFlex) {
      // The joint angle over 0..90 degrees.
      for (double degrees = 0.0; degrees <= 90.0; degrees += 5.0) {
        const double raw = truth.offset[k] + degrees * kDegree / truth.gain[k];
        const double angle = got.gain[k] * (raw - got.offset[k]);
        EXPECT_NEAR(angle / kDegree, degrees, 1.5) << SensorNames()[k];
      }
    }
  }
}

TEST(Calibrate, RecoversTheTruth22) {
  for (uint32_t seed : {1u, 2u}) CalibrateAndCheck(22, seed);
}
TEST(Calibrate, RecoversTheTruth18) { CalibrateAndCheck(18, 3); }

}  // namespace
}  // namespace glove
}  // namespace dag
