// The calibration protocol: models/hand/calibration_poses.json.
//
// A known-angle pose names joints and their angles (degrees in the file); a
// contact pose names two landmarks of the hand that touch. `hold` is how a
// wearer holds the joints a pose leaves free (the simulated wearer's posture;
// a calibration does not use it).
#ifndef DAG_GLOVE_POSES_H_
#define DAG_GLOVE_POSES_H_

#include <map>
#include <string>
#include <vector>

namespace dag {
namespace glove {

struct Pose {
  std::string name;
  std::string instruction;
  double tolerance = 0.0;            // radians: how well a wearer holds it
  std::map<int, double> angles;      // sensor -> radians (known-angle poses)
  std::map<int, double> hold;        // sensor -> radians (the free joints)
  std::string contact_a, contact_b;  // landmarks (contact poses)

  bool is_contact() const { return !contact_a.empty(); }
};

// Throws std::runtime_error naming the file and the entry ("poses.json:
// poses[2] (fist): unknown joint 'index_mpc'; did you mean 'index_mcp'?").
std::vector<Pose> ReadPoses(const std::string& path);
std::vector<Pose> ParsePoses(const std::string& json, const std::string& where);
// The protocol the glove programs bring (their --poses default):
// share/dagc/hand/calibration_poses.json beside the running program's bin
// directory -- where `cmake --install` puts both, wherever the prefix is moved,
// and where the build tree copies it (build/share/...). Throws
// std::runtime_error saying where it looked when the file is not there.
std::string BundledPosesPath();
// The pose of that name, or nullptr.
const Pose* FindPose(const std::vector<Pose>& poses, const std::string& name);

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_POSES_H_
