// Calibrating the glove: one Ceres solve for the gains, offsets and cross
// terms of the hand model (models/hand) from samples of the poses of the
// protocol (dag/glove/poses.h).
//
// A known-angle pose gives, per sample and named joint, the residual (angle -
// known angle) / (tolerance * sqrt(samples of the pose)): a holding is off the
// instruction by one offset for all its samples, so the holding counts as one
// measurement. A contact pose gives, per sample, the residual
// (landmark a - landmark b) / contact_sigma through the hand's kinematics: one
// dag::ModelEvaluationCache per sample, all sharing the block of static
// parameters (ShareBlock), evaluated once per solver point through
// dag::EvaluationCallbacks, with a dag::NodePairResidual reading the model's
// Jacobian with respect to the calibration. The raw values and the pose are
// held constant; the solve moves the static block only.
//
// A parameter the protocol does not constrain is held at its initial value:
// a gain needs known angles of its sensor at two values (10 degrees apart or
// more) or a contact pose whose landmarks it moves; an offset one known angle
// or such a contact; a cross term its abduction sensor fitted and a known
// neighbouring flex that is not 0, or such a contact; dip_coupling is always
// held (spec/glove.md: a 22-sensor glove reads its DIPs, an 18-sensor glove
// cannot see the coupling).
#ifndef DAG_GLOVE_CALIBRATE_H_
#define DAG_GLOVE_CALIBRATE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/poses.h"
#include "dag/model.h"

namespace dag {
namespace glove {

// The records of one pose, in the glove's record order.
struct PoseSamples {
  const Pose* pose = nullptr;
  std::vector<std::vector<uint8_t>> records;
};

struct CalibrateOptions {
  int contact_stride = 1;         // every n-th sample of a contact pose
  double contact_sigma_mm = 1.0;  // how well two touching pads are together
  // Samples with a value this far from the pose's median are dropped (a
  // record garbled on the line that still had the right length), and so are
  // samples with a sensor at the end of its range (1 or 254: the joint is
  // beyond what the sensor reads).
  int outlier_counts = 12;
  int max_iterations = 200;
};

// What the solve did with one pose: residual RMS before and after (degrees
// for a known-angle pose, millimetres for a contact pose).
struct PoseFit {
  std::string name;
  bool contact = false;
  int samples = 0;  // used, after dropping outliers
  int dropped = 0;
  double rms_before = 0.0;
  double rms_after = 0.0;
};

struct CalibrationResult {
  Calibration calibration;
  std::vector<PoseFit> poses;
  // Model parameter indices of the static parameters fitted and held.
  std::vector<int> fitted;
  std::vector<int> held;
  std::string solver_report;  // ceres::Solver::Summary::BriefReport()
  int iterations = 0;
  bool converged = false;
  double seconds = 0.0;
};

// Throws std::invalid_argument for samples of the wrong length, a contact
// landmark the model lacks, or no samples at all.
CalibrationResult Calibrate(const Model& hand,
                            const std::vector<PoseSamples>& samples,
                            const Calibration& initial,
                            const CalibrateOptions& options);

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_CALIBRATE_H_
