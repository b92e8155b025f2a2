#include "scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace dag::face {

PinholeCamera VideoCamera(int width, int height, double vertical_fov_deg) {
  PinholeCamera camera =
      PinholeCamera::FromFieldOfView(width, height, vertical_fov_deg);
  camera.SetPose(Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal().toDenseMatrix(),
                 Eigen::Vector3d::Zero());
  return camera;
}

PinholeCamera CropCamera(const PinholeCamera& camera, int x, int y, int width,
                         int height) {
  PinholeCamera crop(camera.fx(), camera.fy(), camera.cx() - x,
                     camera.cy() - y, std::max(width, 1), std::max(height, 1));
  crop.SetPose(camera.rotation(), camera.translation());
  return crop;
}

std::array<double, 4> QuaternionFromAngles(double yaw, double pitch,
                                           double roll) {
  const Eigen::Quaterniond q =
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX());
  return {q.w(), q.x(), q.y(), q.z()};
}

const Eigen::Vector2d* FrameRecord::Landmark(const std::string& name) const {
  for (const auto& [n, p] : landmarks) {
    if (n == name) return &p;
  }
  return nullptr;
}

double FrameRecord::Param(const std::string& name) const {
  for (const auto& [n, v] : params) {
    if (n == name) return v;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

namespace {

// Shortest text that reads back as the same double, trimmed to what pixels and
// parameters need (1e-6 is far below the tracker's accuracy).
double Round6(double v) { return std::round(v * 1e6) / 1e6; }

}  // namespace

std::string ToJsonLine(const FrameRecord& record) {
  nlohmann::ordered_json j;
  j["frame"] = record.frame;
  j["status"] = record.tracking ? "tracking" : "lost";
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [name, value] : record.params) params[name] = Round6(value);
  j["params"] = params;
  if (!record.landmarks.empty()) {
    nlohmann::ordered_json landmarks = nlohmann::ordered_json::object();
    for (const auto& [name, p] : record.landmarks) {
      landmarks[name] = {Round6(p.x()), Round6(p.y())};
    }
    j["landmarks"] = landmarks;
  }
  if (record.face_box) {
    const auto& b = *record.face_box;
    j["face_box"] = {Round6(b[0]), Round6(b[1]), Round6(b[2]), Round6(b[3])};
  }
  return j.dump();
}

FrameRecord ParseJsonLine(const std::string& line) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("not JSON: ") + e.what());
  }
  FrameRecord r;
  try {
    r.frame = j.at("frame").get<int>();
    const std::string status = j.at("status").get<std::string>();
    if (status != "tracking" && status != "lost") {
      throw std::runtime_error("status is '" + status +
                               "', not \"tracking\" or \"lost\"");
    }
    r.tracking = status == "tracking";
    if (j.contains("params")) {
      for (const auto& [name, value] : j["params"].items()) {
        r.params.emplace_back(name, value.get<double>());
      }
    }
    if (j.contains("landmarks")) {
      for (const auto& [name, value] : j["landmarks"].items()) {
        r.landmarks.emplace_back(
            name, Eigen::Vector2d(value.at(0).get<double>(),
                                  value.at(1).get<double>()));
      }
    }
    if (j.contains("face_box")) {
      const auto& b = j["face_box"];
      r.face_box = std::array<double, 4>{b.at(0).get<double>(),
                                         b.at(1).get<double>(),
                                         b.at(2).get<double>(),
                                         b.at(3).get<double>()};
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("bad record: ") + e.what());
  }
  return r;
}

std::vector<FrameRecord> ReadJsonLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<FrameRecord> records;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    try {
      records.push_back(ParseJsonLine(line));
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(path + ":" + std::to_string(number) + ": " +
                               e.what());
    }
  }
  return records;
}

std::vector<int> TrackedLandmarkNodes(const Model& model) {
  std::vector<int> nodes;
  for (const char* name : kTrackedLandmarks) {
    const int l = model.FindLandmark(name);
    if (l < 0) {
      throw std::invalid_argument("model '" + model.name() +
                                  "' has no landmark '" + name + "'");
    }
    nodes.push_back(model.landmarks()[l].node);
  }
  return nodes;
}

std::vector<Eigen::Vector2d> ProjectNodes(const PinholeCamera& camera,
                                          const double* positions,
                                          const std::vector<int>& nodes) {
  std::vector<Eigen::Vector2d> pixels;
  pixels.reserve(nodes.size());
  for (int n : nodes) {
    Eigen::Vector2d p(std::numeric_limits<double>::quiet_NaN(),
                      std::numeric_limits<double>::quiet_NaN());
    camera.Project(Eigen::Vector3d(positions[3 * n], positions[3 * n + 1],
                                   positions[3 * n + 2]),
                   &p);
    pixels.push_back(p);
  }
  return pixels;
}

void DescribeFace(const Model& model, const PinholeCamera& camera,
                  const std::vector<double>& q, const double* positions,
                  FrameRecord* record) {
  record->params.clear();
  for (int i = 0; i < model.num_params(); ++i) {
    record->params.emplace_back(model.param(i).name, q[i]);
  }
  record->landmarks.clear();
  const std::vector<int> nodes = TrackedLandmarkNodes(model);
  const std::vector<Eigen::Vector2d> pixels =
      ProjectNodes(camera, positions, nodes);
  for (size_t k = 0; k < nodes.size(); ++k) {
    if (pixels[k].allFinite()) {
      record->landmarks.emplace_back(kTrackedLandmarks[k], pixels[k]);
    }
  }
  double x0 = HUGE_VAL, y0 = HUGE_VAL, x1 = -HUGE_VAL, y1 = -HUGE_VAL;
  for (int n = 0; n < model.num_nodes(); ++n) {
    Eigen::Vector2d p;
    if (!camera.Project(Eigen::Vector3d(positions[3 * n], positions[3 * n + 1],
                                        positions[3 * n + 2]),
                        &p)) {
      continue;
    }
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  if (x1 >= x0) {
    record->face_box = std::array<double, 4>{x0, y0, x1 - x0, y1 - y0};
  } else {
    record->face_box.reset();
  }
}

}  // namespace dag::face
