// The simulated wearer of glove-sim: a hand that holds the poses of the
// calibration protocol the way a person does -- each holding a little off the
// instruction (by about the pose's tolerance for the joints it names, by a few
// degrees for the joints it leaves free), swaying slowly about it, moving from
// one pose to the next in a moment -- and, in a contact pose, with the thumb
// placed by the hand model's kinematics so that the two landmarks really touch.
// Its joint angles pass through a true calibration and sensor noise into the
// bytes the glove sends.
#ifndef DAG_GLOVE_WEARER_H_
#define DAG_GLOVE_WEARER_H_

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/poses.h"
#include "dag/model.h"

namespace dag {
namespace glove {

class Wearer {
 public:
  struct Options {
    uint32_t seed = 1;
    double free_deg = 3.0;           // how far off a free joint is held
    double sway_deg = 0.3;           // the sway about a holding (rms); a joint
                                     // held against a reference: at most the
                                     // pose's tolerance
    double sway_seconds = 0.1;       // its time constant
    double transition_seconds = 0.2; // moving from one pose to the next
    double noise_counts = 0.4;       // sensor noise (rms), before rounding
  };

  // `hand` is the hand model (models/hand); it must outlive the wearer. The
  // truth's sensor count is the glove's. Throws std::invalid_argument when a
  // contact pose names a landmark the model lacks.
  Wearer(const Model& hand, std::vector<Pose> poses, Calibration truth,
         Options options);

  // Starts moving into the pose at time t (seconds). Throws
  // std::invalid_argument for a pose the protocol does not have.
  void TakePose(const std::string& name, double t);
  const std::string& pose() const { return pose_; }
  const std::vector<Pose>& poses() const { return poses_; }
  const Calibration& truth() const { return truth_; }

  // The hand's true joint angles at time t (radians, sensor order), t not
  // decreasing from call to call.
  std::array<double, kSensors> Angles(double t);
  // The sensor bytes at time t, in the glove's record order.
  void Raw(double t, std::vector<uint8_t>* raw);
  // The joint angles of the last call of Angles or Raw.
  const std::array<double, kSensors>& last_angles() const { return last_; }

  // The distance of the contact pose's two landmarks at these angles (mm).
  double ContactDistance(const Pose& pose,
                         const std::array<double, kSensors>& angles) const;

 private:
  void CoupleDips(std::array<double, kSensors>* angles) const;
  // The thumb (sensors 0..3) placed so that the pose's landmarks touch,
  // starting from and staying near `angles`'s thumb.
  void SolveContact(const Pose& pose, std::array<double, kSensors>* angles);
  // Landmark positions (a then b) and their 3 x P Jacobians at these angles.
  void Contact(const Pose& pose, const std::array<double, kSensors>& angles,
               double* positions, double* jacobian) const;

  const Model& hand_;
  HandParams params_;
  std::vector<Pose> poses_;
  Calibration truth_;
  Options options_;
  std::mt19937 rng_;
  std::vector<double> q_;  // the model at the identity calibration: raw = angle

  std::string pose_;
  const Pose* current_ = nullptr;
  std::array<double, kSensors> from_{};    // angles when the pose was taken
  std::array<double, kSensors> target_{};  // the holding's angles
  double since_ = 0.0;
  std::array<double, kSensors> sway_{};
  double last_t_ = 0.0;
  std::array<double, kSensors> last_{};
  std::array<double, kSensors> thumb_start_{};  // warm start of the contact
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_WEARER_H_
