#include "dag/glove/calibration.h"

#include "dag/output_file.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "dag/output_file.h"

namespace dag {
namespace glove {
namespace {

constexpr std::array<const char*, kSensors> kNames = {
    "thumb_roll",   "thumb_mcp",   "thumb_ip",    "thumb_abduction",
    "index_mcp",    "index_pip",   "index_dip",   "middle_mcp",
    "middle_pip",   "middle_dip",  "middle_index_abduction",
    "ring_mcp",     "ring_pip",    "ring_dip",    "ring_middle_abduction",
    "pinky_mcp",    "pinky_pip",   "pinky_dip",   "pinky_ring_abduction",
    "palm_arch",    "wrist_pitch", "wrist_yaw"};

constexpr std::array<int, kAbductionSensors> kAbduction = {3, 10, 14, 18};
constexpr std::array<std::array<int, 2>, kAbductionSensors> kBeside = {
    {{1, 4}, {4, 7}, {7, 11}, {11, 15}}};

std::string Indexed(const char* name, int i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

int Require(const Model& model, const std::string& name) {
  const int i = model.FindParam(name);
  if (i < 0) {
    throw std::invalid_argument("model '" + model.name() +
                                "' has no parameter '" + name +
                                "' (not a glove hand model)");
  }
  return i;
}

}  // namespace

const std::array<const char*, kSensors>& SensorNames() { return kNames; }

int FindSensor(std::string_view name) {
  for (int k = 0; k < kSensors; ++k) {
    if (name == kNames[k]) return k;
  }
  return -1;
}

SensorKind KindOfSensor(int sensor) {
  if (sensor == 0) return SensorKind::kThumbRoll;
  if (AbductionIndex(sensor) >= 0) return SensorKind::kAbduction;
  if (sensor == 19) return SensorKind::kPalmArch;
  if (sensor == 20 || sensor == 21) return SensorKind::kWrist;
  return SensorKind::kFlex;
}

bool IsDip(int sensor) {
  return sensor == 6 || sensor == 9 || sensor == 13 || sensor == 17;
}

int PipOfDip(int sensor) { return IsDip(sensor) ? sensor - 1 : -1; }

const std::array<int, kAbductionSensors>& AbductionSensors() {
  return kAbduction;
}

const std::array<std::array<int, 2>, kAbductionSensors>& AbductionBeside() {
  return kBeside;
}

int AbductionIndex(int sensor) {
  for (int j = 0; j < kAbductionSensors; ++j) {
    if (kAbduction[j] == sensor) return j;
  }
  return -1;
}

std::vector<int> GloveSensors(int count) {
  if (count != 18 && count != 22) {
    throw std::invalid_argument("a CyberGlove has 18 or 22 sensors, not " +
                                std::to_string(count));
  }
  std::vector<int> out;
  for (int k = 0; k < kSensors; ++k) {
    if (count == 22 || !IsDip(k)) out.push_back(k);
  }
  return out;
}

std::array<double, kSensors> Calibration::JointAngles(
    const std::array<double, kSensors>& raw) const {
  std::array<double, kSensors> a{};
  for (int k = 0; k < kSensors; ++k) a[k] = gain[k] * (raw[k] - offset[k]);
  if (sensors == 18) {
    for (int k = 0; k < kSensors; ++k) {
      if (IsDip(k)) a[k] = 0.0;  // no sensor: gain 0 whatever the file says
    }
  }
  const std::array<double, kSensors> own = a;
  for (int j = 0; j < kAbductionSensors; ++j) {
    a[kAbduction[j]] = own[kAbduction[j]] + cross[2 * j] * own[kBeside[j][0]] +
                       cross[2 * j + 1] * own[kBeside[j][1]];
  }
  for (int k = 0; k < kSensors; ++k) {
    if (IsDip(k)) a[k] = own[k] + dip_coupling * own[PipOfDip(k)];
  }
  return a;
}

std::array<double, kSensors> Calibration::RawFor(
    const std::array<double, kSensors>& angles) const {
  std::array<double, kSensors> raw{};
  for (int k = 0; k < kSensors; ++k) {
    if (sensors == 18 && IsDip(k)) {
      raw[k] = offset[k];
      continue;
    }
    double own = angles[k];
    const int j = AbductionIndex(k);
    if (j >= 0) {
      own -= cross[2 * j] * angles[kBeside[j][0]] +
             cross[2 * j + 1] * angles[kBeside[j][1]];
    }
    if (IsDip(k)) own -= dip_coupling * angles[PipOfDip(k)];
    if (gain[k] == 0.0) {
      throw std::domain_error("calibration gain of sensor " +
                              std::string(kNames[k]) + " is 0");
    }
    raw[k] = offset[k] + own / gain[k];
  }
  return raw;
}

Calibration ForGlove(Calibration calibration, int sensors) {
  GloveSensors(sensors);  // checks the count
  calibration.sensors = sensors;
  if (sensors == 18) {
    for (int k = 0; k < kSensors; ++k) {
      if (IsDip(k)) calibration.gain[k] = 0.0;
    }
    if (calibration.dip_coupling == 0.0) {
      calibration.dip_coupling = kDefaultDipCoupling;
    }
  }
  return calibration;
}

std::string CalibrationJson(const Calibration& c) {
  nlohmann::ordered_json j;
  j["sensors"] = c.sensors;
  nlohmann::ordered_json gain = nlohmann::ordered_json::array();
  nlohmann::ordered_json offset = nlohmann::ordered_json::array();
  for (int k : GloveSensors(c.sensors)) {
    gain.push_back(c.gain[k]);
    offset.push_back(c.offset[k]);
  }
  j["gain"] = gain;
  j["offset"] = offset;
  j["cross"] = c.cross;
  j["dip_coupling"] = c.dip_coupling;
  nlohmann::ordered_json names = nlohmann::ordered_json::array();
  for (int k : GloveSensors(c.sensors)) names.push_back(kNames[k]);
  j["sensor_names"] = names;
  return j.dump(2) + "\n";
}

Calibration ParseCalibration(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + ": not JSON: " + e.what());
  }
  auto fail = [&](const std::string& what) -> std::runtime_error {
    return std::runtime_error(where + ": " + what);
  };
  if (!j.is_object()) throw fail("expected an object");
  if (!j.contains("sensors") || !j["sensors"].is_number_integer()) {
    throw fail("'sensors' must be 18 or 22");
  }
  Calibration c;
  c.sensors = j["sensors"].get<int>();
  if (c.sensors != 18 && c.sensors != 22) throw fail("'sensors' must be 18 or 22");
  const std::vector<int> order = GloveSensors(c.sensors);
  for (const char* key : {"gain", "offset"}) {
    if (!j.contains(key) || !j[key].is_array() ||
        j[key].size() != order.size()) {
      throw fail(std::string("'") + key + "' must be an array of " +
                 std::to_string(order.size()) + " numbers");
    }
    for (size_t i = 0; i < order.size(); ++i) {
      if (!j[key][i].is_number() || !std::isfinite(j[key][i].get<double>())) {
        throw fail(std::string("'") + key + "'[" + std::to_string(i) +
                   "] is not a finite number");
      }
      (key[0] == 'g' ? c.gain : c.offset)[order[i]] = j[key][i].get<double>();
    }
  }
  if (j.contains("cross")) {
    if (!j["cross"].is_array() || j["cross"].size() != c.cross.size()) {
      throw fail("'cross' must be an array of " +
                 std::to_string(c.cross.size()) + " numbers");
    }
    for (size_t i = 0; i < c.cross.size(); ++i) {
      if (!j["cross"][i].is_number()) {
        throw fail("'cross'[" + std::to_string(i) + "] is not a number");
      }
      c.cross[i] = j["cross"][i].get<double>();
    }
  }
  if (j.contains("dip_coupling")) {
    if (!j["dip_coupling"].is_number()) throw fail("'dip_coupling' is not a number");
    c.dip_coupling = j["dip_coupling"].get<double>();
  }
  if (c.sensors == 18) {
    // No DIP sensors: their angles follow the PIPs.
    for (int k = 0; k < kSensors; ++k) {
      if (IsDip(k)) c.gain[k] = 0.0;
    }
  }
  return c;
}

Calibration ReadCalibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return ParseCalibration(s.str(), path);
}

void WriteCalibration(const Calibration& calibration, const std::string& path) {
  // Written as every program's outputs are (dag/output_file.h): whole or
  // not at all.
  WriteOutputFile(path, CalibrationJson(calibration));
}

HandParams::HandParams(const Model& model) {
  for (int k = 0; k < kSensors; ++k) {
    raw_[k] = Require(model, Indexed("raw", k));
    gain_[k] = Require(model, Indexed("gain", k));
    offset_[k] = Require(model, Indexed("offset", k));
  }
  for (int j = 0; j < 2 * kAbductionSensors; ++j) {
    cross_[j] = Require(model, Indexed("cross", j));
  }
  dip_coupling_ = Require(model, "dip_coupling");
}

Calibration HandParams::DefaultCalibration(const std::vector<double>& defaults,
                                           int sensors) const {
  Calibration c = GetCalibration(defaults, 22);
  return ForGlove(c, sensors);
}

void HandParams::SetCalibration(const Calibration& c,
                                std::vector<double>* q) const {
  for (int k = 0; k < kSensors; ++k) {
    (*q)[gain_[k]] = c.gain[k];
    (*q)[offset_[k]] = c.offset[k];
  }
  for (int j = 0; j < 2 * kAbductionSensors; ++j) (*q)[cross_[j]] = c.cross[j];
  (*q)[dip_coupling_] = c.dip_coupling;
}

Calibration HandParams::GetCalibration(const std::vector<double>& q,
                                       int sensors) const {
  Calibration c;
  c.sensors = sensors;
  for (int k = 0; k < kSensors; ++k) {
    c.gain[k] = q[gain_[k]];
    c.offset[k] = q[offset_[k]];
  }
  for (int j = 0; j < 2 * kAbductionSensors; ++j) c.cross[j] = q[cross_[j]];
  c.dip_coupling = q[dip_coupling_];
  return c;
}

void HandParams::SetRaw(const std::array<double, kSensors>& raw,
                        std::vector<double>* q) const {
  for (int k = 0; k < kSensors; ++k) (*q)[raw_[k]] = raw[k];
}

void HandParams::SetRecord(const std::vector<uint8_t>& record,
                           const Calibration& calibration,
                           std::vector<double>* q) const {
  const std::vector<int> order = GloveSensors(calibration.sensors);
  if (record.size() != order.size()) {
    throw std::invalid_argument("a record of " + std::to_string(record.size()) +
                                " values for a glove of " +
                                std::to_string(order.size()) + " sensors");
  }
  for (int k = 0; k < kSensors; ++k) (*q)[raw_[k]] = calibration.offset[k];
  for (size_t i = 0; i < order.size(); ++i) (*q)[raw_[order[i]]] = record[i];
}

}  // namespace glove
}  // namespace dag
