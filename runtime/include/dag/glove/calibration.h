// The glove's sensors and their calibration: raw counts to joint angles.
//
// The sensor order is the 22-sensor glove's (design/cyberglove.md); an 18-sensor
// glove sends the same sensors without the four DIPs, and its DIP angles follow
// the PIP by dip_coupling. The conversion is the hand model's (models/hand):
//   angle[k] = gain[k] * (raw[k] - offset[k])                      (radians)
//   + cross[2j] * angle[a] + cross[2j+1] * angle[b]  for abduction sensor j,
//                                                    a and b the MCPs beside it
//   + dip_coupling * angle[pip]                      for a DIP
// JointAngles computes it here too (a test holds the two to each other), so
// that the simulator can invert it and a calibration can fit it without the
// model's positions.
#ifndef DAG_GLOVE_CALIBRATION_H_
#define DAG_GLOVE_CALIBRATION_H_

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "dag/model.h"

namespace dag {
namespace glove {

inline constexpr int kSensors = 22;
inline constexpr int kAbductionSensors = 4;

// "thumb_roll", ..., "wrist_yaw", in sensor order.
const std::array<const char*, kSensors>& SensorNames();
// The sensor of a name, or -1.
int FindSensor(std::string_view name);

enum class SensorKind { kFlex, kAbduction, kThumbRoll, kPalmArch, kWrist };
SensorKind KindOfSensor(int sensor);
// The four DIP sensors (6, 9, 13, 17) that an 18-sensor glove lacks.
bool IsDip(int sensor);
// The PIP sensor a DIP follows, or -1 for a sensor that is not a DIP.
int PipOfDip(int sensor);
// The abduction sensors (3, 10, 14, 18) and the two MCP sensors beside each.
const std::array<int, kAbductionSensors>& AbductionSensors();
const std::array<std::array<int, 2>, kAbductionSensors>& AbductionBeside();
// Index of an abduction sensor among AbductionSensors(), or -1.
int AbductionIndex(int sensor);

// The glove's sensors in record order, as sensor indices: 0..21 for 22, the
// same without the DIPs for 18. Throws std::invalid_argument for another count.
std::vector<int> GloveSensors(int count);

struct Calibration {
  int sensors = 22;  // of the glove: 18 or 22
  std::array<double, kSensors> gain{};
  std::array<double, kSensors> offset{};
  std::array<double, 2 * kAbductionSensors> cross{};
  double dip_coupling = 0.0;

  // Joint angles (radians, all 22 joints) for raw values in sensor order (22
  // entries; for an 18-sensor glove the DIP entries are ignored).
  std::array<double, kSensors> JointAngles(
      const std::array<double, kSensors>& raw) const;
  // The inverse: raw values (not rounded) that give these joint angles, the
  // DIPs of an 18-sensor glove set to their offset. Throws std::domain_error
  // for a zero gain of a sensor the glove has.
  std::array<double, kSensors> RawFor(
      const std::array<double, kSensors>& angles) const;
};

// CALIB.json (design/interfaces.md): {"sensors": 22, "gain": [...],
// "offset": [...], "cross": [...], "dip_coupling": x}, gain and offset in the
// glove's record order (18 or 22 entries); cross and dip_coupling optional
// (default 0). Errors name the file and the key.
Calibration ReadCalibration(const std::string& path);
void WriteCalibration(const Calibration& calibration, const std::string& path);
std::string CalibrationJson(const Calibration& calibration);
Calibration ParseCalibration(const std::string& json, const std::string& where);

// Where the hand model keeps the glove's parameters: raw[k], gain[k],
// offset[k], cross[j], dip_coupling (and the pose rot[4], t[3]). Throws
// std::invalid_argument naming what is missing.
class HandParams {
 public:
  explicit HandParams(const Model& model);

  int raw(int k) const { return raw_[k]; }
  int gain(int k) const { return gain_[k]; }
  int offset(int k) const { return offset_[k]; }
  int cross(int j) const { return cross_[j]; }
  int dip_coupling() const { return dip_coupling_; }

  // The model's default calibration (its parameter defaults).
  Calibration DefaultCalibration(const std::vector<double>& defaults,
                                 int sensors) const;
  void SetCalibration(const Calibration& calibration,
                      std::vector<double>* q) const;
  Calibration GetCalibration(const std::vector<double>& q, int sensors) const;
  // raw: one value per sensor, 22 of them (sensor order).
  void SetRaw(const std::array<double, kSensors>& raw,
              std::vector<double>* q) const;
  // The glove's values in record order (18 or 22), with the missing DIPs of
  // an 18-sensor glove at their calibration's offset (any value does: their
  // gain is 0).
  void SetRecord(const std::vector<uint8_t>& record,
                 const Calibration& calibration, std::vector<double>* q) const;

 private:
  std::array<int, kSensors> raw_{};
  std::array<int, kSensors> gain_{};
  std::array<int, kSensors> offset_{};
  std::array<int, 2 * kAbductionSensors> cross_{};
  int dip_coupling_ = -1;
};

// The calibration an 18-sensor glove starts from: the model's, with the DIP
// gains 0 and the DIPs following the PIPs by 2/3 (the anatomical coupling).
inline constexpr double kDefaultDipCoupling = 2.0 / 3.0;
Calibration ForGlove(Calibration calibration, int sensors);

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_CALIBRATION_H_
