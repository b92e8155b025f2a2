// glove-view's picture (dag::glove::HandView) on the compiled hand model: the
// joint angles it shows are the calibration's, and the hand it draws moves with
// the record and the calibration.
#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/trackbars.h"
#include "dag/glove/view.h"
#include "dag/registry.h"

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;

Calibration Truth() {
  return ReadCalibration(std::string(DAG_GLOVE_TEST_DATA) + "/truth_22.json");
}

// The record of a 22-sensor glove at the given joint angles (degrees, by sensor).
std::vector<uint8_t> RecordAt(const Calibration& c, const std::array<double, kSensors>& deg) {
  std::array<double, kSensors> angles{};
  for (int k = 0; k < kSensors; ++k) angles[k] = deg[k] * kDegree;
  const std::array<double, kSensors> raw = c.RawFor(angles);
  std::vector<uint8_t> record(kSensors);
  for (int k = 0; k < kSensors; ++k) record[k] = static_cast<uint8_t>(std::lround(raw[k]));
  return record;
}

// A record of every sensor at another value: 50, 55, ..., 155.
std::vector<uint8_t> RampRecord() {
  std::vector<uint8_t> record(kSensors);
  for (int k = 0; k < kSensors; ++k) record[k] = static_cast<uint8_t>(50 + 5 * k);
  return record;
}

// The pixels of the hand's part of the picture that are not background, and the
// rows they span.
struct Coverage {
  int pixels = 0;
  int top = -1;
  int bottom = -1;
  int rows() const { return bottom - top + 1; }
};

Coverage HandPixels(const cv::Mat& picture, int width) {
  const cv::Vec3b background = picture.at<cv::Vec3b>(picture.rows - 1, 0);
  Coverage c;
  for (int y = 0; y < picture.rows; ++y) {
    for (int x = 0; x < width; ++x) {
      if (picture.at<cv::Vec3b>(y, x) == background) continue;
      ++c.pixels;
      if (c.top < 0) c.top = y;
      c.bottom = y;
    }
  }
  return c;
}

TEST(HandView, AnglesAreTheCalibrations) {
  const std::unique_ptr<Model> hand = LoadModel("hand");
  const Calibration truth = Truth();
  HandView view(*hand, truth, ViewOptions());
  const std::vector<uint8_t> record = RampRecord();
  view.SetRecord(record);
  std::array<double, kSensors> raw{};
  for (int k = 0; k < kSensors; ++k) raw[k] = record[k];
  const std::array<double, kSensors> expected = truth.JointAngles(raw);
  for (int k = 0; k < kSensors; ++k) {
    EXPECT_DOUBLE_EQ(view.angles()[k], expected[k]) << SensorNames()[k];
  }
  // A trackbar's change of one gain changes that sensor's angle alone.
  Calibration adjusted = truth;
  adjusted.gain[5] *= 1.2;
  view.set_calibration(adjusted);
  for (int k = 0; k < kSensors; ++k) {
    if (k == 5) {
      EXPECT_NEAR(view.angles()[k], 1.2 * expected[k], 1e-12);
    } else {
      EXPECT_DOUBLE_EQ(view.angles()[k], expected[k]) << SensorNames()[k];
    }
  }
}

// The panel's text, as glove-view's trackbars change a gain and an offset.
TEST(HandView, ThePanelSaysTheJointAngles) {
  const std::unique_ptr<Model> hand = LoadModel("hand");
  const Calibration truth = Truth();
  HandView view(*hand, truth, ViewOptions());
  const std::vector<uint8_t> record = RampRecord();
  view.SetRecord(record);
  std::vector<std::string> lines = view.PanelLines();
  ASSERT_EQ(lines.size(), 1u + kSensors);
  EXPECT_EQ(lines[0], "joint angles (deg)");
  for (int k = 0; k < kSensors; ++k) {
    EXPECT_EQ(lines[1 + k].rfind(std::string(SensorNames()[k]) + " ", 0), 0u) << lines[1 + k];
    EXPECT_EQ(lines[1 + k].size(), 29u) << lines[1 + k];
  }
  // index_mcp (truth_22.json: gain 0.008965, offset 60.27) at raw 70: 0.08723 rad.
  EXPECT_EQ(lines[1 + 4], "index_mcp" + std::string(17, ' ') + "5.0");
  // The bars at 120 % of its gain: 6.0 degrees; then at 100 % and its offset 10
  // counts up (70.27, above the raw 70): -0.14 degrees.
  CalibrationTrackbars bars(truth);
  bars.Apply("index_mcp:120:0");
  view.set_calibration(bars.Adjusted());
  EXPECT_EQ(view.PanelLines()[1 + 4], "index_mcp" + std::string(17, ' ') + "6.0");
  bars.Apply("index_mcp:100:+10");
  view.set_calibration(bars.Adjusted());
  EXPECT_EQ(view.PanelLines()[1 + 4], "index_mcp" + std::string(16, ' ') + "-0.1");
  // That line changed, and those of the abduction sensors beside index_mcp (3
  // and 10), whose angles take in its angle through the cross terms; no other.
  const std::vector<std::string> now = view.PanelLines();
  for (int k = 0; k < kSensors; ++k) {
    if (k == 4 || k == 3 || k == 10) {
      EXPECT_NE(now[1 + k], lines[1 + k]) << SensorNames()[k];
    } else {
      EXPECT_EQ(now[1 + k], lines[1 + k]) << SensorNames()[k];
    }
  }
}

TEST(HandView, DrawsTheHandAsItMoves) {
  const std::unique_ptr<Model> hand = LoadModel("hand");
  const Calibration truth = Truth();
  ViewOptions options;
  HandView view(*hand, truth, options);
  std::array<double, kSensors> flat{};
  view.SetRecord(RecordAt(truth, flat));
  const cv::Mat flat_picture = view.Draw().clone();
  ASSERT_EQ(flat_picture.rows, options.height);
  ASSERT_GT(flat_picture.cols, options.width);  // the panel of joint angles beside it
  // The hand (below the title line) fills a good part of its picture, inside it.
  const Coverage flat_cover = HandPixels(flat_picture(cv::Rect(0, 40, options.width,
                                                               options.height - 40)),
                                         options.width);
  EXPECT_GT(flat_cover.pixels, options.width * options.height / 10);
  EXPECT_LT(flat_cover.pixels, options.width * options.height * 7 / 10);
  EXPECT_GT(flat_cover.top, 0);
  EXPECT_LT(flat_cover.bottom, options.height - 41);

  // A fist: every finger's MCP at 85 degrees, PIP at 90, DIP at 60.
  std::array<double, kSensors> fist = flat;
  for (int k : {4, 7, 11, 15}) fist[k] = 85;
  for (int k : {5, 8, 12, 16}) fist[k] = 90;
  for (int k : {6, 9, 13, 17}) fist[k] = 60;
  view.SetRecord(RecordAt(truth, fist));
  const cv::Mat fist_picture = view.Draw().clone();
  const Coverage fist_cover = HandPixels(fist_picture(cv::Rect(0, 40, options.width,
                                                               options.height - 40)),
                                         options.width);
  // The fingers curled: the hand is shorter (its fingertips, 100 mm beyond the
  // knuckles of a 195 mm hand, now at the knuckles) and covers less.
  EXPECT_LT(fist_cover.rows(), 0.85 * flat_cover.rows());
  EXPECT_EQ(fist_cover.bottom, flat_cover.bottom);  // the forearm has not moved
  EXPECT_LT(fist_cover.pixels, flat_cover.pixels);
  EXPECT_GT(fist_cover.pixels, flat_cover.pixels / 3);
  // The same record draws the same picture.
  view.SetRecord(RecordAt(truth, fist));
  EXPECT_EQ(cv::norm(view.Draw(), fist_picture, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace glove
}  // namespace dag
