#include "dag/glove/wearer.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;
constexpr int kThumbSensors = 4;  // roll, MCP, IP, abduction: what a contact moves

int LandmarkNode(const Model& model, const std::string& name) {
  const int i = model.FindLandmark(name);
  if (i < 0) {
    throw std::invalid_argument("the hand model '" + model.name() +
                                "' has no landmark '" + name + "'");
  }
  return model.landmarks()[i].node;
}

}  // namespace

Wearer::Wearer(const Model& hand, std::vector<Pose> poses, Calibration truth,
               Options options)
    : hand_(hand),
      params_(hand),
      poses_(std::move(poses)),
      truth_(truth),
      options_(options),
      rng_(options.seed),
      q_(hand.DefaultParams()) {
  if (poses_.empty()) throw std::invalid_argument("a protocol without poses");
  for (const Pose& p : poses_) {
    if (p.is_contact()) {
      LandmarkNode(hand_, p.contact_a);
      LandmarkNode(hand_, p.contact_b);
    }
  }
  // The model at the identity calibration: its raw values are joint angles.
  Calibration identity;
  identity.gain.fill(1.0);
  params_.SetCalibration(identity, &q_);
  const Pose* start = FindPose(poses_, "flat");
  TakePose(start ? start->name : poses_.front().name, 0.0);
  from_ = target_;
  last_ = target_;
}

void Wearer::TakePose(const std::string& name, double t) {
  const Pose* pose = FindPose(poses_, name);
  if (pose == nullptr) {
    std::string known;
    for (const Pose& p : poses_) known += (known.empty() ? "" : ", ") + p.name;
    throw std::invalid_argument("unknown pose '" + name + "' (the protocol has " +
                                known + ")");
  }
  from_ = current_ ? Angles(t) : std::array<double, kSensors>{};
  std::normal_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < kSensors; ++k) {
    const auto known = pose->angles.find(k);
    const auto held = pose->hold.find(k);
    if (known != pose->angles.end()) {
      target_[k] = known->second + pose->tolerance * unit(rng_);
    } else {
      const double relaxed = held != pose->hold.end() ? held->second : 0.0;
      target_[k] = relaxed + options_.free_deg * kDegree * unit(rng_);
    }
  }
  current_ = pose;
  pose_ = pose->name;
  since_ = t;
  CoupleDips(&target_);
  if (pose->is_contact()) {
    thumb_start_ = target_;
    SolveContact(*pose, &target_);
    thumb_start_ = target_;
  }
}

std::array<double, kSensors> Wearer::Angles(double t) {
  const double dt = std::max(0.0, t - last_t_);
  last_t_ = std::max(last_t_, t);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double decay = std::exp(-dt / options_.sway_seconds);
  const double spread =
      options_.sway_deg * kDegree * std::sqrt(1.0 - decay * decay);
  for (double& s : sway_) s = s * decay + spread * unit(rng_);

  const double along =
      options_.transition_seconds > 0.0
          ? std::clamp((t - since_) / options_.transition_seconds, 0.0, 1.0)
          : 1.0;
  std::array<double, kSensors> a{};
  for (int k = 0; k < kSensors; ++k) {
    // A joint the pose holds against its reference (the table, the jig, the
    // bar) sways no more than the reference lets it.
    double scale = 1.0;
    if (current_ != nullptr && current_->angles.count(k)) {
      scale = std::min(1.0, current_->tolerance / (options_.sway_deg * kDegree));
    }
    a[k] = from_[k] + along * (target_[k] - from_[k]) + scale * sway_[k];
  }
  CoupleDips(&a);
  if (current_ != nullptr && current_->is_contact() && along >= 1.0) {
    // The fingers sway; the thumb follows so that the pads stay together.
    SolveContact(*current_, &a);
  }
  last_ = a;
  return a;
}

void Wearer::CoupleDips(std::array<double, kSensors>* angles) const {
  // The 18-sensor glove's wearer: the DIPs follow the PIPs (which is why the
  // glove can do without their sensors).
  if (truth_.sensors != 18) return;
  for (int k = 0; k < kSensors; ++k) {
    if (IsDip(k)) (*angles)[k] = truth_.dip_coupling * (*angles)[PipOfDip(k)];
  }
}

void Wearer::Raw(double t, std::vector<uint8_t>* raw) {
  const std::array<double, kSensors> counts = truth_.RawFor(Angles(t));
  std::normal_distribution<double> noise(0.0, options_.noise_counts);
  const std::vector<int> order = GloveSensors(truth_.sensors);
  raw->resize(order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    const double v = std::round(counts[order[i]] + noise(rng_));
    (*raw)[i] = static_cast<uint8_t>(std::clamp(v, 1.0, 254.0));
  }
}

void Wearer::Contact(const Pose& pose, const std::array<double, kSensors>& angles,
                     double* positions, double* jacobian) const {
  std::vector<double> q = q_;
  params_.SetRaw(angles, &q);
  const std::vector<int> nodes = {LandmarkNode(hand_, pose.contact_a),
                                  LandmarkNode(hand_, pose.contact_b)};
  hand_.EvaluateNodes(nodes, q.data(), positions, jacobian);
}

double Wearer::ContactDistance(const Pose& pose,
                               const std::array<double, kSensors>& angles) const {
  double p[6];
  Contact(pose, angles, p, nullptr);
  return std::sqrt((p[0] - p[3]) * (p[0] - p[3]) + (p[1] - p[4]) * (p[1] - p[4]) +
                   (p[2] - p[5]) * (p[2] - p[5]));
}

void Wearer::SolveContact(const Pose& pose, std::array<double, kSensors>* angles) {
  // Redundancy resolution: a Gauss-Newton step that closes the gap (minimum
  // norm) plus a pull, in the gap's null space, towards the thumb posture the
  // wearer is holding (the thumb has four joints for three coordinates).
  const int P = hand_.num_params();
  std::vector<double> jac(6 * P);
  double p[6];
  Eigen::Vector4d prior, theta;
  for (int i = 0; i < kThumbSensors; ++i) {
    prior[i] = (*angles)[i];
    theta[i] = current_ == &pose && last_t_ > since_ ? last_[i] : thumb_start_[i];
  }
  for (int iteration = 0; iteration < 60; ++iteration) {
    for (int i = 0; i < kThumbSensors; ++i) (*angles)[i] = theta[i];
    Contact(pose, *angles, p, jac.data());
    Eigen::Vector3d r(p[0] - p[3], p[1] - p[4], p[2] - p[5]);
    Eigen::Matrix<double, 3, 4> J;
    for (int row = 0; row < 3; ++row) {
      for (int i = 0; i < kThumbSensors; ++i) {
        const int col = params_.raw(i);
        J(row, i) = jac[row * P + col] - jac[(3 + row) * P + col];
      }
    }
    const Eigen::Matrix3d JJt = J * J.transpose() + 1e-9 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, 4, 3> pinv = J.transpose() * JJt.inverse();
    const Eigen::Matrix4d null = Eigen::Matrix4d::Identity() - pinv * J;
    // Close the gap first; pull towards the posture once the pads touch.
    const double pull = r.norm() < 0.01 ? 0.5 : 0.05;
    Eigen::Vector4d step = -pinv * r + pull * null * (prior - theta);
    if (step.norm() > 0.2) step *= 0.2 / step.norm();  // radians: stay in the linear range
    theta += step;
    if (r.norm() < 1e-5 && step.norm() < 1e-7) break;
  }
  for (int i = 0; i < kThumbSensors; ++i) (*angles)[i] = theta[i];
}

}  // namespace glove
}  // namespace dag
