// glove-view's calibration trackbars without a window
// (dag::glove::CalibrationTrackbars): bar positions <-> gain and offset, what
// moving each bar changes, --adjust settings, the caption.
#include "dag/glove/trackbars.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace dag {
namespace glove {
namespace {

// A calibration whose every number is different: gain 0.01 + k/1000, offset 60
// + k.
Calibration Loaded() {
  Calibration c;
  for (int k = 0; k < kSensors; ++k) {
    c.gain[k] = 0.01 + k / 1000.0;
    c.offset[k] = 60 + k;
  }
  c.cross[1] = 0.25;
  c.dip_coupling = 0.5;
  return c;
}

TEST(CalibrationTrackbars, AtTheStartTheBarsAreTheLoadedCalibration) {
  const CalibrationTrackbars bars(Loaded());
  EXPECT_EQ(bars.sensor(), 4);  // index_mcp, as glove-view opens
  EXPECT_EQ(bars.gain_position(), 100);
  EXPECT_EQ(bars.offset_position(), 50);
  const Calibration adjusted = bars.Adjusted();
  for (int k = 0; k < kSensors; ++k) {
    EXPECT_DOUBLE_EQ(adjusted.gain[k], 0.01 + k / 1000.0) << k;
    EXPECT_DOUBLE_EQ(adjusted.offset[k], 60 + k) << k;
  }
}

TEST(CalibrationTrackbars, SensorsWhoseBarsAreNotMovedKeepTheLoadedNumbers) {
  // Bit for bit, so that a calibration saved after moving one bar differs from
  // the loaded one in that sensor alone: gains of a real calibration
  // (tests/glove/data/truth_22.json) that `gain * 100 / 100.0` moved by an ulp.
  Calibration loaded = Loaded();
  const double gains[] = {0.011903, 0.011355, 0.010542, 0.005441, 0.012254};
  for (int k = 0; k < 5; ++k) loaded.gain[7 + k] = gains[k];
  CalibrationTrackbars bars(loaded);
  bars.SelectSensor(3);
  bars.SetGainPosition(105);
  const Calibration adjusted = bars.Adjusted();
  for (int k = 0; k < kSensors; ++k) {
    if (k == 3) continue;
    EXPECT_EQ(adjusted.gain[k], loaded.gain[k]) << k;
    EXPECT_EQ(adjusted.offset[k], loaded.offset[k]) << k;
  }
  EXPECT_DOUBLE_EQ(adjusted.gain[3], loaded.gain[3] * 1.05);
}

TEST(CalibrationTrackbars, EachBarChangesTheSensorShownAlone) {
  CalibrationTrackbars bars(Loaded());
  bars.SelectSensor(5);
  bars.SetGainPosition(120);   // 120 % of 0.015
  bars.SetOffsetPosition(40);  // 10 counts below 65
  Calibration adjusted = bars.Adjusted();
  EXPECT_DOUBLE_EQ(adjusted.gain[5], 0.018);
  EXPECT_DOUBLE_EQ(adjusted.offset[5], 55.0);
  for (int k = 0; k < kSensors; ++k) {
    if (k == 5) continue;
    EXPECT_DOUBLE_EQ(adjusted.gain[k], 0.01 + k / 1000.0) << k;
    EXPECT_DOUBLE_EQ(adjusted.offset[k], 60 + k) << k;
  }
  EXPECT_EQ(adjusted.cross[1], 0.25);
  EXPECT_EQ(adjusted.dip_coupling, 0.5);
  // Another sensor shows its own positions; sensor 5 keeps its settings.
  bars.SelectSensor(0);
  EXPECT_EQ(bars.gain_position(), 100);
  EXPECT_EQ(bars.offset_position(), 50);
  bars.SetOffsetPosition(100);  // +50
  adjusted = bars.Adjusted();
  EXPECT_DOUBLE_EQ(adjusted.offset[0], 110.0);
  EXPECT_DOUBLE_EQ(adjusted.gain[5], 0.018);
  bars.SelectSensor(5);
  EXPECT_EQ(bars.gain_position(), 120);
  EXPECT_EQ(bars.offset_position(), 40);
}

TEST(CalibrationTrackbars, PositionsAreClampedToTheBars) {
  CalibrationTrackbars bars(Loaded());
  bars.SelectSensor(40);
  EXPECT_EQ(bars.sensor(), 21);
  bars.SelectSensor(-3);
  EXPECT_EQ(bars.sensor(), 0);
  bars.SetGainPosition(0);  // OpenCV's bar starts at 0 before setTrackbarMin
  EXPECT_EQ(bars.gain_position(), 50);
  bars.SetGainPosition(400);
  EXPECT_EQ(bars.gain_position(), 150);
  bars.SetOffsetPosition(-1);
  EXPECT_EQ(bars.offset_position(), 0);
  bars.SetOffsetPosition(101);
  EXPECT_EQ(bars.offset_position(), 100);
}

TEST(CalibrationTrackbars, ReadingTheWindowsBars) {
  CalibrationTrackbars bars(Loaded());
  // Gain and offset moved while index_mcp is shown: no new sensor.
  EXPECT_FALSE(bars.Read(4, 90, 60));
  EXPECT_DOUBLE_EQ(bars.Adjusted().gain[4], 0.9 * 0.014);
  EXPECT_DOUBLE_EQ(bars.Adjusted().offset[4], 74.0);
  // The sensor bar moved to 7: the gain and offset bars still show sensor 4's
  // settings (they are its), and now are to show sensor 7's.
  EXPECT_TRUE(bars.Read(7, 90, 60));
  EXPECT_EQ(bars.sensor(), 7);
  EXPECT_EQ(bars.gain_position(), 100);
  EXPECT_EQ(bars.offset_position(), 50);
  EXPECT_DOUBLE_EQ(bars.Adjusted().gain[7], 0.017);
  EXPECT_DOUBLE_EQ(bars.Adjusted().gain[4], 0.9 * 0.014);
  // The window moved them there; the next read changes nothing.
  EXPECT_FALSE(bars.Read(7, 100, 50));
  EXPECT_DOUBLE_EQ(bars.Adjusted().gain[7], 0.017);
  EXPECT_DOUBLE_EQ(bars.Adjusted().offset[7], 67.0);
}

TEST(CalibrationTrackbars, AdjustSettingsMoveTheBars) {
  CalibrationTrackbars bars(Loaded());
  bars.Apply("index_pip:120:-5");
  EXPECT_EQ(bars.sensor(), 5);
  EXPECT_EQ(bars.gain_position(), 120);
  EXPECT_EQ(bars.offset_position(), 45);
  bars.Apply("21:50:+50");  // by index, the bars' ends
  EXPECT_EQ(bars.sensor(), 21);
  const Calibration adjusted = bars.Adjusted();
  EXPECT_DOUBLE_EQ(adjusted.gain[5], 0.018);
  EXPECT_DOUBLE_EQ(adjusted.offset[5], 60.0);
  EXPECT_DOUBLE_EQ(adjusted.gain[21], 0.5 * 0.031);
  EXPECT_DOUBLE_EQ(adjusted.offset[21], 131.0);
}

TEST(CalibrationTrackbars, BadAdjustSettingsSayWhatIsWrongAndChangeNothing) {
  CalibrationTrackbars bars(Loaded());
  const std::pair<const char*, const char*> cases[] = {
      {"index_pip", "'index_pip' is not SENSOR:GAIN:OFFSET"},
      {"index_pip:120", "'index_pip:120' is not SENSOR:GAIN:OFFSET"},
      {"indx_pip:120:0",
       "'indx_pip:120:0': no sensor 'indx_pip'; did you mean "
       "'index_pip'?"},
      {"22:120:0",
       "'22:120:0': no sensor '22' (a name, thumb_roll ... wrist_yaw, or "
       "0..21)"},
      {"index_pip:151:0",
       "'index_pip:151:0': the gain is a whole 50..150 (percent of "
       "the loaded one)"},
      {"index_pip:0x64:0",
       "'index_pip:0x64:0': the gain is a whole 50..150 (percent "
       "of the loaded one)"},
      {"index_pip:120:2.5",
       "'index_pip:120:2.5': the offset is a whole -50..50 "
       "(counts from the loaded one)"},
      {"index_pip:120:-51",
       "'index_pip:120:-51': the offset is a whole -50..50 "
       "(counts from the loaded one)"},
      {"index_pip:120: 5",
       "'index_pip:120: 5': the offset is a whole -50..50 "
       "(counts from the loaded one)"},
      {"index_pip:120:5:1",
       "'index_pip:120:5:1': the offset is a whole -50..50 "
       "(counts from the loaded one)"},
  };
  for (const auto& [setting, message] : cases) {
    try {
      bars.Apply(setting);
      ADD_FAILURE() << setting << " was taken";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), message);
    }
  }
  EXPECT_EQ(bars.sensor(), 4);
  for (int k = 0; k < kSensors; ++k) {
    bars.SelectSensor(k);
    EXPECT_EQ(bars.gain_position(), 100) << k;
    EXPECT_EQ(bars.offset_position(), 50) << k;
  }
}

TEST(CalibrationTrackbars, TheCaptionSaysWhatTheBarsMake) {
  CalibrationTrackbars bars(Loaded());
  EXPECT_EQ(bars.Caption(),
            "index_mcp  gain 100 % = 0.01400  offset +0 = 64.0");
  bars.Apply("thumb_ip:150:-20");
  EXPECT_EQ(bars.Caption(),
            "thumb_ip  gain 150 % = 0.01800  offset -20 = 42.0");
}

}  // namespace
}  // namespace glove
}  // namespace dag
