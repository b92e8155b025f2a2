// glove-view's calibration trackbars (the paper's Figure 6) without a window:
// the bars pick a sensor and then scale its gain and move its offset about the
// loaded calibration; this holds what they say for every sensor and the
// calibration they make. glove-view moves them from the window's trackbars and
// from --adjust; the tests move them directly.
#ifndef DAG_GLOVE_TRACKBARS_H_
#define DAG_GLOVE_TRACKBARS_H_

#include <array>
#include <string>

#include "dag/glove/calibration.h"

namespace dag {
namespace glove {

class CalibrationTrackbars {
 public:
  // The bars' ranges. `gain %`: the sensor's gain in percent of the loaded one.
  // `offset +-50`: 0..100, the offset's counts from the loaded one plus 50 (at
  // 50 the offset is the loaded one).
  static constexpr int kGainMin = 50;
  static constexpr int kGainMax = 150;
  static constexpr int kOffsetMax = 100;
  static constexpr int kOffsetCentre = 50;
  static constexpr int kSensorMax = kSensors - 1;

  explicit CalibrationTrackbars(Calibration loaded, int sensor = 4);

  // The bar `sensor`: which sensor the other two show (0..kSensorMax).
  int sensor() const { return sensor_; }
  void SelectSensor(int sensor);  // clamped to 0..kSensorMax
  // The bars `gain %` and `offset +-50` for the sensor shown. Moving them
  // changes that sensor alone; positions outside a bar's range are clamped.
  int gain_position() const { return gain_percent_[sensor_]; }
  int offset_position() const { return offset_position_[sensor_]; }
  void SetGainPosition(int percent);
  void SetOffsetPosition(int position);

  // The window's bars as they are now: the gain and offset bars set the
  // sensor shown until now, then the sensor bar picks the sensor to show.
  // Returns true when that is another sensor: the window is to move the gain
  // and offset bars to its positions (gain_position(), offset_position()).
  bool Read(int sensor_bar, int gain_bar, int offset_bar);

  // "SENSOR:GAIN:OFFSET" (glove-view --adjust): selects the sensor (its name,
  // thumb_roll ... wrist_yaw, or its index 0..21) and sets its gain in percent
  // (50..150) and its offset in counts from the loaded one (-50..50), whole
  // numbers, as moving the bars there would. Throws std::invalid_argument
  // saying what is wrong ("'indx_mcp:120:0': no sensor 'indx_mcp'; did you
  // mean 'index_mcp'?"); nothing changes then.
  void Apply(const std::string& setting);

  const Calibration& loaded() const { return loaded_; }
  // The loaded calibration with every sensor's bars applied: gain[k] * percent
  // / 100, offset[k] + (position - 50). The cross terms and dip_coupling are
  // the loaded ones.
  Calibration Adjusted() const;

  // One line on the sensor shown: its name, the bars and the gain and offset
  // they make ("index_mcp  gain 120 % = 0.01620  offset -5 = 95.0").
  std::string Caption() const;

 private:
  Calibration loaded_;
  int sensor_;
  std::array<int, kSensors> gain_percent_;
  std::array<int, kSensors> offset_position_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_TRACKBARS_H_
