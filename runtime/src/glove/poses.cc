#include "dag/glove/poses.h"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dag/eval_json.h"
#include "dag/glove/calibration.h"

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;

std::string Suggestion(const std::string& name) {
  const std::vector<std::string> names(SensorNames().begin(), SensorNames().end());
  const std::string near = internal::Closest(name, names);
  return near.empty() ? "" : "; did you mean '" + near + "'?";
}

}  // namespace

std::vector<Pose> ParsePoses(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("poses") || !j["poses"].is_array() ||
      j["poses"].empty()) {
    throw std::runtime_error(where + ": expected {\"poses\": [...]} with at least one pose");
  }
  std::vector<Pose> poses;
  std::set<std::string> names;
  for (size_t i = 0; i < j["poses"].size(); ++i) {
    const nlohmann::json& p = j["poses"][i];
    std::string at = where + ": poses[" + std::to_string(i) + "]";
    if (!p.is_object() || !p.contains("name") || !p["name"].is_string()) {
      throw std::runtime_error(at + ": a pose needs a \"name\"");
    }
    Pose pose;
    pose.name = p["name"].get<std::string>();
    at += " (" + pose.name + ")";
    if (pose.name.empty() || pose.name.find_first_of(" \t\n:") != std::string::npos) {
      throw std::runtime_error(at + ": a pose name is one word");
    }
    if (!names.insert(pose.name).second) {
      throw std::runtime_error(at + ": a second pose of that name");
    }
    if (!p.contains("instruction") || !p["instruction"].is_string()) {
      throw std::runtime_error(at + ": a pose needs an \"instruction\"");
    }
    pose.instruction = p["instruction"].get<std::string>();
    auto read_angles = [&](const char* key, std::map<int, double>* out) {
      if (!p.contains(key)) return;
      if (!p[key].is_object()) {
        throw std::runtime_error(at + ": \"" + key + "\" must map joints to degrees");
      }
      for (const auto& [joint, value] : p[key].items()) {
        const int k = FindSensor(joint);
        if (k < 0) {
          throw std::runtime_error(at + ": unknown joint '" + joint + "'" +
                                   Suggestion(joint));
        }
        if (!value.is_number() || !std::isfinite(value.get<double>())) {
          throw std::runtime_error(at + ": " + key + "." + joint +
                                   " is not a number of degrees");
        }
        (*out)[k] = value.get<double>() * kDegree;
      }
    };
    read_angles("angles_deg", &pose.angles);
    read_angles("hold_deg", &pose.hold);
    for (const auto& [k, v] : pose.angles) {
      (void)v;
      if (pose.hold.count(k)) {
        throw std::runtime_error(at + ": joint '" + SensorNames()[k] +
                                 "' is both known and held");
      }
    }
    if (p.contains("contact")) {
      if (!p["contact"].is_array() || p["contact"].size() != 2 ||
          !p["contact"][0].is_string() || !p["contact"][1].is_string()) {
        throw std::runtime_error(at + ": \"contact\" must be two landmark names");
      }
      pose.contact_a = p["contact"][0].get<std::string>();
      pose.contact_b = p["contact"][1].get<std::string>();
      if (pose.contact_a.empty() || pose.contact_b.empty() ||
          pose.contact_a == pose.contact_b) {
        throw std::runtime_error(at + ": \"contact\" must be two different landmarks");
      }
      if (!pose.angles.empty()) {
        throw std::runtime_error(at + ": a contact pose has no known angles");
      }
    } else {
      if (pose.angles.empty()) {
        throw std::runtime_error(at + ": a pose needs \"angles_deg\" or \"contact\"");
      }
      if (!p.contains("tolerance_deg") || !p["tolerance_deg"].is_number() ||
          !(p["tolerance_deg"].get<double>() > 0.0)) {
        throw std::runtime_error(at + ": a known-angle pose needs a positive \"tolerance_deg\"");
      }
      pose.tolerance = p["tolerance_deg"].get<double>() * kDegree;
    }
    poses.push_back(std::move(pose));
  }
  return poses;
}

std::string BundledPosesPath() {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n <= 0) {
    throw std::runtime_error(
        "cannot tell where this program is (/proc/self/exe) to find its "
        "calibration poses; give --poses POSES.json");
  }
  std::string dir(exe, static_cast<size_t>(n));
  dir.erase(dir.find_last_of('/') + 1);
  const std::string path = dir + DAG_GLOVE_POSES_FROM_BIN;
  if (::access(path.c_str(), R_OK) != 0) {
    throw std::runtime_error("no calibration poses beside the program: " + path +
                             " is not there; give --poses POSES.json");
  }
  return path;
}

std::vector<Pose> ReadPoses(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return ParsePoses(s.str(), path);
}

const Pose* FindPose(const std::vector<Pose>& poses, const std::string& name) {
  for (const Pose& p : poses) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

}  // namespace glove
}  // namespace dag
