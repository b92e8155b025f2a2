#include "dag/glove/trackbars.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <utility>
#include <vector>

#include "dag/eval_json.h"
#include "dag/number.h"

namespace dag {
namespace glove {

CalibrationTrackbars::CalibrationTrackbars(Calibration loaded, int sensor)
    : loaded_(std::move(loaded)), sensor_(0) {
  gain_percent_.fill(100);
  offset_position_.fill(kOffsetCentre);
  SelectSensor(sensor);
}

void CalibrationTrackbars::SelectSensor(int sensor) {
  sensor_ = std::clamp(sensor, 0, kSensorMax);
}

void CalibrationTrackbars::SetGainPosition(int percent) {
  gain_percent_[sensor_] = std::clamp(percent, kGainMin, kGainMax);
}

void CalibrationTrackbars::SetOffsetPosition(int position) {
  offset_position_[sensor_] = std::clamp(position, 0, kOffsetMax);
}

bool CalibrationTrackbars::Read(int sensor_bar, int gain_bar, int offset_bar) {
  SetGainPosition(gain_bar);
  SetOffsetPosition(offset_bar);
  const int shown = sensor_;
  SelectSensor(sensor_bar);
  return sensor_ != shown;
}

void CalibrationTrackbars::Apply(const std::string& setting) {
  const std::string quoted = "'" + setting + "'";
  const size_t first = setting.find(':');
  const size_t second =
      first == std::string::npos ? first : setting.find(':', first + 1);
  if (second == std::string::npos) {
    throw std::invalid_argument(quoted + " is not SENSOR:GAIN:OFFSET");
  }
  const std::string name = setting.substr(0, first);
  long long sensor = FindSensor(name), gain = 0, offset = 0;
  if (sensor < 0 && !ParseWholeNumber(name, 0, kSensorMax, &sensor)) {
    const std::vector<std::string> names(SensorNames().begin(),
                                         SensorNames().end());
    const std::string near = internal::Closest(name, names);
    throw std::invalid_argument(
        quoted + ": no sensor '" + name + "'" +
        (near.empty() ? " (a name, thumb_roll ... wrist_yaw, or 0..21)"
                      : "; did you mean '" + near + "'?"));
  }
  if (!ParseWholeNumber(setting.substr(first + 1, second - first - 1), kGainMin,
                        kGainMax, &gain)) {
    throw std::invalid_argument(
        quoted + ": the gain is a whole 50..150 (percent of the loaded one)");
  }
  if (!ParseWholeNumber(setting.substr(second + 1), -kOffsetCentre,
                        kOffsetMax - kOffsetCentre, &offset)) {
    throw std::invalid_argument(
        quoted +
        ": the offset is a whole -50..50 (counts from the loaded one)");
  }
  SelectSensor(static_cast<int>(sensor));
  SetGainPosition(static_cast<int>(gain));
  SetOffsetPosition(static_cast<int>(offset) + kOffsetCentre);
}

Calibration CalibrationTrackbars::Adjusted() const {
  Calibration adjusted = loaded_;
  for (int k = 0; k < kSensors; ++k) {
    // the ratio first: at 100 % it is 1 and the gain keeps its bits
    adjusted.gain[k] = loaded_.gain[k] * (gain_percent_[k] / 100.0);
    adjusted.offset[k] =
        loaded_.offset[k] + (offset_position_[k] - kOffsetCentre);
  }
  return adjusted;
}

std::string CalibrationTrackbars::Caption() const {
  const Calibration adjusted = Adjusted();
  char text[160];
  std::snprintf(
      text, sizeof(text), "%s  gain %d %% = %.5f  offset %+d = %.1f",
      SensorNames()[sensor_], gain_percent_[sensor_], adjusted.gain[sensor_],
      offset_position_[sensor_] - kOffsetCentre, adjusted.offset[sensor_]);
  return text;
}

}  // namespace glove
}  // namespace dag
