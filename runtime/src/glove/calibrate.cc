#include "dag/glove/calibrate.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "dag/ceres_model.h"
#include "dag/glove/protocol.h"

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;

// Where each static parameter sits in the static block (the cache's layout:
// the static parameters in declaration order).
struct StaticLayout {
  std::vector<int> params;     // block offset -> model parameter
  std::vector<int> offset_of;  // model parameter -> block offset, or -1

  explicit StaticLayout(const Model& model)
      : params(model.ParamsOfKind(ParamKind::kStatic)),
        offset_of(model.num_params(), -1) {
    for (size_t i = 0; i < params.size(); ++i) offset_of[params[i]] = static_cast<int>(i);
  }
  int size() const { return static_cast<int>(params.size()); }
};

// (angle_k - target) / tolerance for a sample, with the angle of the hand
// model's conversion (Calibration::JointAngles) and its derivatives with
// respect to the static block.
class KnownAngleResidual : public ceres::CostFunction {
 public:
  KnownAngleResidual(int sensor, const std::array<double, kSensors>& raw,
                     double target, double tolerance, bool has_dips,
                     const HandParams& params, const StaticLayout& layout)
      : sensor_(sensor),
        raw_(raw),
        target_(target),
        tolerance_(tolerance),
        has_dips_(has_dips),
        params_(params),
        layout_(layout) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(layout.size());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* x = parameters[0];
    double* J = jacobians != nullptr ? jacobians[0] : nullptr;
    if (J != nullptr) std::fill(J, J + layout_.size(), 0.0);
    auto at = [&](int param) { return layout_.offset_of[param]; };
    // Adds w * own angle of sensor k (and its derivatives); returns it.
    auto own = [&](int k, double w) {
      const double g = x[at(params_.gain(k))];
      const double o = x[at(params_.offset(k))];
      if (J != nullptr) {
        J[at(params_.gain(k))] += w * (raw_[k] - o) / tolerance_;
        J[at(params_.offset(k))] += -w * g / tolerance_;
      }
      return g * (raw_[k] - o);
    };
    double angle = own(sensor_, 1.0);
    const int j = AbductionIndex(sensor_);
    if (j >= 0) {
      for (int side = 0; side < 2; ++side) {
        const int c = at(params_.cross(2 * j + side));
        const int beside = AbductionBeside()[j][side];
        const double coefficient = x[c];
        const double a = own(beside, coefficient);
        angle += coefficient * a;
        if (J != nullptr) J[c] += a / tolerance_;
      }
    }
    if (IsDip(sensor_) && has_dips_) {
      const int c = at(params_.dip_coupling());
      const double coefficient = x[c];
      const double a = own(PipOfDip(sensor_), coefficient);
      angle += coefficient * a;
      if (J != nullptr) J[c] += a / tolerance_;
    }
    residuals[0] = (angle - target_) / tolerance_;
    return std::isfinite(residuals[0]);
  }

 private:
  int sensor_;
  std::array<double, kSensors> raw_;
  double target_;
  double tolerance_;
  bool has_dips_;
  const HandParams& params_;
  const StaticLayout& layout_;
};

int LandmarkNode(const Model& model, const std::string& name) {
  const int i = model.FindLandmark(name);
  if (i < 0) {
    throw std::invalid_argument("the hand model '" + model.name() +
                                "' has no landmark '" + name + "'");
  }
  return model.landmarks()[i].node;
}

// The nodes a contact cache evaluates: a level of detail holding both
// landmarks if there is one (its own culled evaluation), else the two.
std::vector<int> ContactNodes(const Model& model, int a, int b) {
  for (const Lod& lod : model.lods()) {
    const bool has_a = std::find(lod.nodes.begin(), lod.nodes.end(), a) != lod.nodes.end();
    const bool has_b = std::find(lod.nodes.begin(), lod.nodes.end(), b) != lod.nodes.end();
    if (has_a && has_b) return lod.nodes;
  }
  return {a, b};
}

std::array<double, kSensors> RawOf(const std::vector<uint8_t>& record,
                                   const Calibration& calibration) {
  std::array<double, kSensors> raw = calibration.offset;
  const std::vector<int> order = GloveSensors(calibration.sensors);
  for (size_t i = 0; i < order.size(); ++i) raw[order[i]] = record[i];
  return raw;
}

// The records of a pose without the outliers (far from the median).
std::vector<std::vector<uint8_t>> Inliers(
    const std::vector<std::vector<uint8_t>>& records, int limit, int* dropped) {
  *dropped = 0;
  if (records.empty()) return {};
  const size_t n = records[0].size();
  std::vector<int> median(n);
  for (size_t k = 0; k < n; ++k) {
    std::vector<int> v;
    v.reserve(records.size());
    for (const auto& r : records) v.push_back(r[k]);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    median[k] = v[v.size() / 2];
  }
  std::vector<std::vector<uint8_t>> out;
  for (const auto& r : records) {
    bool ok = true;
    for (size_t k = 0; k < n && ok; ++k) {
      // Far from the median (garbled on the line), or at the end of the
      // sensor's range (the joint went beyond what the sensor reads).
      ok = std::abs(r[k] - median[k]) <= limit && r[k] > kMinRaw && r[k] < kMaxRaw;
    }
    if (ok) {
      out.push_back(r);
    } else {
      ++*dropped;
    }
  }
  return out;
}

double Distance(const double* p) {
  return std::sqrt((p[0] - p[3]) * (p[0] - p[3]) + (p[1] - p[4]) * (p[1] - p[4]) +
                   (p[2] - p[5]) * (p[2] - p[5]));
}

// Residual RMS of a pose at a calibration: degrees or millimetres.
double PoseRms(const Model& hand, const HandParams& params, const Pose& pose,
               const std::vector<std::vector<uint8_t>>& records,
               const Calibration& c) {
  double sum = 0.0;
  int n = 0;
  if (pose.is_contact()) {
    const std::vector<int> nodes = {LandmarkNode(hand, pose.contact_a),
                                    LandmarkNode(hand, pose.contact_b)};
    std::vector<double> q = hand.DefaultParams();
    params.SetCalibration(c, &q);
    double p[6];
    for (const auto& record : records) {
      params.SetRecord(record, c, &q);
      hand.EvaluateNodes(nodes, q.data(), p, nullptr);
      const double d = Distance(p);
      sum += d * d;
      ++n;
    }
  } else {
    for (const auto& record : records) {
      const std::array<double, kSensors> angles = c.JointAngles(RawOf(record, c));
      for (const auto& [k, target] : pose.angles) {
        if (c.sensors == 18 && IsDip(k)) continue;
        const double e = (angles[k] - target) / kDegree;
        sum += e * e;
        ++n;
      }
    }
  }
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

CalibrationResult Calibrate(const Model& hand, const std::vector<PoseSamples>& samples,
                            const Calibration& initial,
                            const CalibrateOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const HandParams params(hand);
  const StaticLayout layout(hand);
  const int glove = initial.sensors;
  const size_t record_size = GloveSensors(glove).size();
  const bool has_dips = glove == 22;

  // The samples each pose keeps.
  std::vector<std::vector<std::vector<uint8_t>>> kept(samples.size());
  CalibrationResult result;
  int total = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (samples[i].pose == nullptr) throw std::invalid_argument("samples without a pose");
    for (const auto& r : samples[i].records) {
      if (r.size() != record_size) {
        throw std::invalid_argument("a record of " + std::to_string(r.size()) +
                                    " values in pose " + samples[i].pose->name +
                                    " (the glove has " + std::to_string(record_size) +
                                    " sensors)");
      }
    }
    PoseFit fit;
    fit.name = samples[i].pose->name;
    fit.contact = samples[i].pose->is_contact();
    kept[i] = Inliers(samples[i].records, options.outlier_counts, &fit.dropped);
    fit.samples = static_cast<int>(kept[i].size());
    fit.rms_before = PoseRms(hand, params, *samples[i].pose, kept[i], initial);
    total += fit.samples;
    result.poses.push_back(fit);
  }
  if (total == 0) throw std::invalid_argument("no samples to calibrate from");

  // The static block, shared by every cache and residual.
  std::vector<double> q0 = hand.DefaultParams();
  params.SetCalibration(initial, &q0);
  std::vector<double> block(layout.size());
  for (int i = 0; i < layout.size(); ++i) block[i] = q0[layout.params[i]];

  // What the protocol constrains (see the header).
  std::map<int, std::set<double>> known;  // sensor -> known angles
  for (size_t i = 0; i < samples.size(); ++i) {
    const Pose& pose = *samples[i].pose;
    if (kept[i].empty() || pose.is_contact()) continue;
    for (const auto& [k, a] : pose.angles) {
      if (glove == 18 && IsDip(k)) continue;
      known[k].insert(a);
    }
  }
  // Static parameters that change the distance of a contact pair (at the
  // initial calibration, where the pads are apart). The distance, not the
  // difference: a rigid motion of both pads -- the wrist, the pose -- turns
  // the difference but does not constrain anything once the pads touch.
  std::set<int> moves;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Pose& pose = *samples[i].pose;
    if (kept[i].empty() || !pose.is_contact()) continue;
    const std::vector<int> nodes = {LandmarkNode(hand, pose.contact_a),
                                    LandmarkNode(hand, pose.contact_b)};
    std::vector<double> q = q0;
    params.SetRecord(kept[i][kept[i].size() / 2], initial, &q);
    const int P = hand.num_params();
    std::vector<double> p(6), J(6 * P);
    hand.EvaluateNodes(nodes, q.data(), p.data(), J.data());
    const double d = Distance(p.data());
    if (d < 1e-6) continue;  // already touching: no direction to test
    for (int c : layout.params) {
      double g = 0.0;
      for (int row = 0; row < 3; ++row) {
        g += (p[row] - p[3 + row]) * (J[row * P + c] - J[(3 + row) * P + c]) / d;
      }
      // Relative to what the parameter could do to a pad (its whole column).
      double scale = 0.0;
      for (int row = 0; row < 6; ++row) scale += std::abs(J[row * P + c]);
      if (std::abs(g) > 1e-6 * std::max(scale, 1e-300)) moves.insert(c);
    }
  }
  std::set<int> fitted;
  for (int k = 0; k < kSensors; ++k) {
    if (glove == 18 && IsDip(k)) continue;
    const auto it = known.find(k);
    const bool two = it != known.end() &&
                     *it->second.rbegin() - *it->second.begin() >= 10.0 * kDegree;
    if (two || moves.count(params.gain(k))) fitted.insert(params.gain(k));
    if (it != known.end() || moves.count(params.offset(k))) fitted.insert(params.offset(k));
  }
  for (int j = 0; j < kAbductionSensors; ++j) {
    const int abduction = AbductionSensors()[j];
    for (int side = 0; side < 2; ++side) {
      const int c = params.cross(2 * j + side);
      bool seen = moves.count(c) > 0;
      const int beside = AbductionBeside()[j][side];
      for (size_t i = 0; i < samples.size() && !seen; ++i) {
        const Pose& pose = *samples[i].pose;
        if (kept[i].empty() || pose.is_contact() || !pose.angles.count(abduction)) continue;
        const auto b = pose.angles.find(beside);
        seen = b != pose.angles.end() && std::abs(b->second) > kDegree;
      }
      if (seen && fitted.count(params.gain(abduction))) fitted.insert(c);
    }
  }

  // The problem. The caches and their callback outlive it.
  std::vector<std::unique_ptr<ModelEvaluationCache>> caches;
  EvaluationCallbacks callbacks;
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &callbacks;
  ceres::Problem problem(problem_options);
  problem.AddParameterBlock(block.data(), layout.size());
  // Robust against a sample the outlier test let through; owned by the problem.
  ceres::LossFunction* loss = new ceres::HuberLoss(3.0);
  for (size_t i = 0; i < samples.size(); ++i) {
    const Pose& pose = *samples[i].pose;
    if (pose.is_contact()) {
      const int a = LandmarkNode(hand, pose.contact_a);
      const int b = LandmarkNode(hand, pose.contact_b);
      const std::vector<int> nodes = ContactNodes(hand, a, b);
      for (size_t s = 0; s < kept[i].size(); s += std::max(1, options.contact_stride)) {
        std::vector<double> q = q0;
        params.SetRecord(kept[i][s], initial, &q);
        auto cache = std::make_unique<ModelEvaluationCache>(hand, q, nodes);
        cache->ShareBlock(ParamKind::kStatic, block.data());
        cache->AddParameterBlocks(&problem);
        cache->HoldKindConstant(&problem, ParamKind::kGlobal);
        problem.AddResidualBlock(
            new NodePairResidual(cache.get(), a, b, Eigen::Vector3d::Zero(),
                                 1.0 / options.contact_sigma_mm),
            loss, cache->blocks());
        callbacks.Add(cache.get());
        caches.push_back(std::move(cache));
      }
    } else {
      // The samples of one holding share its offset from the instruction
      // (the tolerance), so together they weigh as one measurement of it;
      // a contact holds exactly, so each of its samples counts.
      const double holding = std::sqrt(static_cast<double>(kept[i].size()));
      for (const auto& record : kept[i]) {
        const std::array<double, kSensors> raw = RawOf(record, initial);
        for (const auto& [k, target] : pose.angles) {
          if (glove == 18 && IsDip(k)) continue;
          problem.AddResidualBlock(
              new KnownAngleResidual(k, raw, target, pose.tolerance * holding,
                                     has_dips, params, layout),
              loss, block.data());
        }
      }
    }
  }
  std::vector<int> held_offsets;
  for (int i = 0; i < layout.size(); ++i) {
    if (fitted.count(layout.params[i])) {
      result.fitted.push_back(layout.params[i]);
    } else {
      result.held.push_back(layout.params[i]);
      held_offsets.push_back(i);
    }
  }
  if (result.fitted.empty()) throw std::invalid_argument("the samples constrain no parameter");
  if (!held_offsets.empty()) {
    problem.SetManifold(block.data(), new ceres::SubsetManifold(layout.size(), held_offsets));
  }
  // A calibration is a correction of the initial one, not a new glove: gains
  // keep their sign and stay within a factor of two of it, offsets within 64
  // counts. (Without bounds a thumb whose IP flexes little can fold the other
  // way -- MCP more, IP backwards -- and still bring the pads together.)
  for (int k = 0; k < kSensors; ++k) {
    const int g = layout.offset_of[params.gain(k)];
    const int o = layout.offset_of[params.offset(k)];
    if (fitted.count(params.gain(k)) && block[g] != 0.0) {
      problem.SetParameterLowerBound(block.data(), g, std::min(0.5 * block[g], 2.0 * block[g]));
      problem.SetParameterUpperBound(block.data(), g, std::max(0.5 * block[g], 2.0 * block[g]));
    }
    if (fitted.count(params.offset(k))) {
      problem.SetParameterLowerBound(block.data(), o, block[o] - 64.0);
      problem.SetParameterUpperBound(block.data(), o, block[o] + 64.0);
    }
  }

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.solver_report = summary.BriefReport();
  result.iterations = static_cast<int>(summary.iterations.size());
  result.converged = summary.termination_type == ceres::CONVERGENCE;

  std::vector<double> q = q0;
  for (int i = 0; i < layout.size(); ++i) q[layout.params[i]] = block[i];
  result.calibration = params.GetCalibration(q, glove);
  for (size_t i = 0; i < samples.size(); ++i) {
    result.poses[i].rms_after =
        PoseRms(hand, params, *samples[i].pose, kept[i], result.calibration);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace glove
}  // namespace dag
