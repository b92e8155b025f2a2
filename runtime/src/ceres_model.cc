#include "dag/ceres_model.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

namespace dag {
namespace {

std::vector<int> AllNodes(const Model& model) {
  std::vector<int> nodes(model.num_nodes());
  for (int i = 0; i < model.num_nodes(); ++i) nodes[i] = i;
  return nodes;
}

// Room for a point's 3 x P Jacobian rows, or nullptr when no Jacobian is
// wanted: one buffer per thread, since Ceres evaluates every residual block
// many times per solve (allocated on a thread's first use only).
double* PointJacobianBuffer(int P, double** jacobians) {
  if (jacobians == nullptr) return nullptr;
  thread_local std::vector<double> buffer;
  buffer.resize(3 * static_cast<size_t>(P));
  return buffer.data();
}

// Writes scale * left * jq into the per-block Jacobians that Ceres asked for:
// jq is a point's 3 x P Jacobian (row-major, q's columns), left a rows x 3
// matrix (row-major; nullptr: the identity, rows == 3). Every parameter is in
// exactly one block at one offset, so every entry of each block is written.
void SplitIntoBlocks(const ModelEvaluationCache& cache, const double* left,
                     const double* jq, int rows, double scale,
                     double** jacobians) {
  if (jacobians == nullptr) return;
  const int P = cache.model().num_params();
  for (int j = 0; j < P; ++j) {
    const int b = cache.BlockOfParam(j);
    double* block = jacobians[b];
    if (block == nullptr) continue;
    const int size = cache.block_sizes()[b];
    const int offset = cache.OffsetOfParam(j);
    for (int r = 0; r < rows; ++r) {
      const double v = left == nullptr
                           ? jq[r * P + j]
                           : left[3 * r] * jq[j] + left[3 * r + 1] * jq[P + j] +
                                 left[3 * r + 2] * jq[2 * P + j];
      block[r * size + offset] = scale * v;
    }
  }
}

// An evaluation of one cache's nodes by one thread, at parameter values the
// cache does not hold (GradientChecker, Problem::Evaluate without the
// callback). Kept per thread, so that residual blocks on several threads
// never write shared memory; its buffers grow once.
struct ThreadEvaluation {
  std::uint64_t cache_id = 0;  // ModelEvaluationCache::id_; 0: none yet
  bool has_jacobian = false;
  std::vector<double> q;
  std::vector<double> positions;
  std::vector<double> jacobian;
};

ThreadEvaluation& ThisThreadEvaluation() {
  thread_local ThreadEvaluation evaluation;
  return evaluation;
}

std::atomic<std::uint64_t> next_cache_id{1};

void CheckPointInCache(const ModelEvaluationCache& cache,
                       const SurfacePoint& point, const char* who) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(point.weights[k])) {
      throw std::invalid_argument(
          std::string(who) + ": the surface point's weights must be finite");
    }
  }
  if (!cache.Contains(point)) {
    throw std::invalid_argument(std::string(who) +
                                ": the point's nodes are not all among the "
                                "nodes the cache evaluates");
  }
}

void CheckNodeInCache(const ModelEvaluationCache& cache, int node,
                      const char* who) {
  if (cache.SlotOfNode(node) < 0) {
    throw std::invalid_argument(std::string(who) + ": node " +
                                std::to_string(node) +
                                " is not among the nodes the cache evaluates");
  }
}

}  // namespace

ModelEvaluationCache::ModelEvaluationCache(const Model& model,
                                           const std::vector<double>& q)
    : ModelEvaluationCache(model, q, AllNodes(model)) {}

ModelEvaluationCache::ModelEvaluationCache(const Model& model,
                                           const std::vector<double>& q,
                                           std::vector<int> nodes)
    : model_(model) {
  const int P = model.num_params();
  if (static_cast<int>(q.size()) != P) {
    throw std::invalid_argument("ModelEvaluationCache: model '" + model.name() +
                                "' takes " + std::to_string(P) +
                                " parameters, got " + std::to_string(q.size()));
  }
  param_block_.assign(P, -1);
  param_offset_.assign(P, -1);
  for (int kind = 0; kind < kNumParamKinds; ++kind) {
    const std::vector<int> params =
        model.ParamsOfKind(static_cast<ParamKind>(kind));
    storage_[kind].resize(params.size());
    for (size_t k = 0; k < params.size(); ++k) {
      param_offset_[params[k]] = static_cast<int>(k);
      storage_[kind][k] = q[params[k]];
    }
  }
  for (int kind = 0; kind < kNumParamKinds; ++kind) {
    if (storage_[kind].empty()) continue;
    for (int j : model.ParamsOfKind(static_cast<ParamKind>(kind)))
      param_block_[j] = num_blocks();
    block_pointers_.push_back(storage_[kind].data());
    block_sizes_.push_back(static_cast<int>(storage_[kind].size()));
    block_kinds_.push_back(static_cast<ParamKind>(kind));
  }
  static_params_ = model.ParamsOfKind(ParamKind::kStatic);
  if (!static_params_.empty()) prepared_ = model.NewPreparedState();
  cached_q_.resize(P);
  SetNodes(std::move(nodes));
}

void ModelEvaluationCache::Renew() {
  id_ = next_cache_id.fetch_add(1);
  valid_ = false;
  has_jacobian_ = false;
}

double* ModelEvaluationCache::block(ParamKind kind) {
  for (int b = 0; b < num_blocks(); ++b) {
    if (block_kinds_[b] == kind) return block_pointers_[b];
  }
  return nullptr;
}

void ModelEvaluationCache::ShareBlock(ParamKind kind, double* storage) {
  if (storage == nullptr) {
    throw std::invalid_argument("ModelEvaluationCache::ShareBlock: no storage");
  }
  for (int b = 0; b < num_blocks(); ++b) {
    if (block_kinds_[b] != kind) continue;
    block_pointers_[b] = storage;
    Renew();
    return;
  }
  throw std::invalid_argument("ModelEvaluationCache::ShareBlock: model '" +
                              model_.name() + "' has no " +
                              ParamKindName(kind) + " parameter");
}

std::vector<double> ModelEvaluationCache::Params() const {
  std::vector<double> q(model_.num_params());
  for (int j = 0; j < model_.num_params(); ++j) {
    q[j] = block_pointers_[param_block_[j]][param_offset_[j]];
  }
  return q;
}

void ModelEvaluationCache::SetParams(const std::vector<double>& q) {
  if (static_cast<int>(q.size()) != model_.num_params()) {
    throw std::invalid_argument(
        "ModelEvaluationCache::SetParams: wrong number of parameters");
  }
  for (int j = 0; j < model_.num_params(); ++j) {
    block_pointers_[param_block_[j]][param_offset_[j]] = q[j];
  }
}

int ModelEvaluationCache::SlotOfNode(int node) const {
  if (node < 0 || node >= static_cast<int>(slot_of_node_.size())) return -1;
  return slot_of_node_[node];
}

void ModelEvaluationCache::SetNodes(std::vector<int> nodes) {
  // Checked into a new table first: a bad node leaves the cache as it was.
  std::vector<int> slot_of_node(model_.num_nodes(), -1);
  for (size_t k = 0; k < nodes.size(); ++k) {
    const int node = nodes[k];
    if (node < 0 || node >= model_.num_nodes()) {
      throw std::invalid_argument("ModelEvaluationCache: model '" +
                                  model_.name() + "' has no normal node " +
                                  std::to_string(node));
    }
    if (slot_of_node[node] >= 0) {
      throw std::invalid_argument("ModelEvaluationCache: node " +
                                  std::to_string(node) + " listed twice");
    }
    slot_of_node[node] = static_cast<int>(k);
  }
  int lod = -1;
  for (size_t l = 0; l < model_.lods().size(); ++l) {
    if (!nodes.empty() && model_.lods()[l].nodes == nodes)
      lod = static_cast<int>(l);
  }
  const size_t P = static_cast<size_t>(model_.num_params());
  positions_.resize(3 * nodes.size());
  if (!jacobian_.empty()) jacobian_.resize(3 * nodes.size() * P);
  slot_of_node_ = std::move(slot_of_node);
  nodes_ = std::move(nodes);
  lod_ = lod;
  Renew();
}

bool ModelEvaluationCache::SameParams(const double* q,
                                      double const* const* parameters) const {
  const int P = model_.num_params();
  for (int j = 0; j < P; ++j) {
    if (parameters[param_block_[j]][param_offset_[j]] != q[j]) return false;
  }
  return true;
}

bool ModelEvaluationCache::PreparedFor(const double* q) const {
  if (prepared_ == nullptr || !prepared_->prepared()) return false;
  const std::vector<double>& values = prepared_->static_values();
  for (size_t k = 0; k < static_params_.size(); ++k) {
    if (q[static_params_[k]] != values[k]) return false;
  }
  return true;
}

void ModelEvaluationCache::EvaluateNodesAt(const double* q, double* positions,
                                           double* jacobian) const {
  if (nodes_.empty()) return;
  if (PreparedFor(q)) {
    if (lod_ >= 0) {
      model_.EvaluatePreparedLod(*prepared_, lod_, q, positions, jacobian);
    } else {
      model_.EvaluatePreparedNodes(*prepared_, nodes_, q, positions, jacobian);
    }
  } else if (lod_ >= 0) {
    model_.EvaluateLod(lod_, q, positions, jacobian);
  } else {
    model_.EvaluateNodes(nodes_, q, positions, jacobian);
  }
  ++evaluations_;
}

void ModelEvaluationCache::PrepareForEvaluation(bool evaluate_jacobians,
                                                bool /*new_evaluation_point*/) {
  // The values decide rather than Ceres' flag alone: the blocks may have been
  // set elsewhere (SetParams, GradientChecker, Problem::Evaluate) since the
  // last call.
  const double* const* parameters = block_pointers_.data();
  if (valid_ && SameParams(cached_q_.data(), parameters) &&
      (has_jacobian_ || !evaluate_jacobians)) {
    return;
  }
  for (int j = 0; j < model_.num_params(); ++j)
    cached_q_[j] = parameters[param_block_[j]][param_offset_[j]];
  valid_ = false;  // until the evaluation has succeeded
  const double* q = cached_q_.data();
  if (evaluate_jacobians && prepared_ != nullptr && !PreparedFor(q)) {
    model_.Prepare(q, prepared_.get());
    ++preparations_;
  }
  if (evaluate_jacobians) {
    jacobian_.resize(3 * nodes_.size() *
                     static_cast<size_t>(model_.num_params()));
  }
  EvaluateNodesAt(q, positions_.data(),
                  evaluate_jacobians ? jacobian_.data() : nullptr);
  valid_ = true;
  has_jacobian_ = evaluate_jacobians;
}

void ModelEvaluationCache::Lookup(double const* const* parameters, int slot,
                                  bool with_jacobian, const double** position,
                                  const double** jacobian) const {
  const size_t P = static_cast<size_t>(model_.num_params());
  const size_t row = 3 * static_cast<size_t>(slot);
  if (valid_ && (has_jacobian_ || !with_jacobian) &&
      SameParams(cached_q_.data(), parameters)) {
    *position = positions_.data() + row;
    *jacobian = with_jacobian ? jacobian_.data() + row * P : nullptr;
    return;
  }
  ThreadEvaluation& mine = ThisThreadEvaluation();
  if (mine.cache_id != id_ || (with_jacobian && !mine.has_jacobian) ||
      !SameParams(mine.q.data(), parameters)) {
    mine.cache_id = 0;  // until the evaluation has succeeded
    mine.q.resize(P);
    for (size_t j = 0; j < P; ++j)
      mine.q[j] = parameters[param_block_[j]][param_offset_[j]];
    mine.positions.resize(3 * nodes_.size());
    mine.jacobian.resize(with_jacobian ? 3 * nodes_.size() * P : 0);
    EvaluateNodesAt(mine.q.data(), mine.positions.data(),
                    with_jacobian ? mine.jacobian.data() : nullptr);
    mine.cache_id = id_;
    mine.has_jacobian = with_jacobian;
  }
  *position = mine.positions.data() + row;
  *jacobian = with_jacobian ? mine.jacobian.data() + row * P : nullptr;
}

bool ModelEvaluationCache::NodeAt(double const* const* parameters, int node,
                                  double* position, double* jacobian) const {
  const int slot = SlotOfNode(node);
  if (slot < 0) return false;
  const int P = model_.num_params();
  const double* p = nullptr;
  const double* j = nullptr;
  Lookup(parameters, slot, jacobian != nullptr, &p, &j);
  std::copy(p, p + 3, position);
  if (!AllFinite(position, 3)) return false;
  if (jacobian != nullptr) {
    std::copy(j, j + 3 * P, jacobian);
    if (!AllFinite(jacobian, 3 * P)) return false;
  }
  return true;
}

bool ModelEvaluationCache::Contains(const SurfacePoint& point) const {
  for (int k = 0; k < 3; ++k) {
    if (point.weights[k] != 0.0 && SlotOfNode(point.nodes[k]) < 0) return false;
  }
  return true;
}

bool ModelEvaluationCache::PointAt(double const* const* parameters,
                                   const SurfacePoint& point, double* position,
                                   double* jacobian) const {
  const int P = model_.num_params();
  std::fill(position, position + 3, 0.0);
  if (jacobian != nullptr) std::fill(jacobian, jacobian + 3 * P, 0.0);
  for (int k = 0; k < 3; ++k) {
    const double w = point.weights[k];
    if (w == 0.0) continue;
    const int slot = SlotOfNode(point.nodes[k]);
    if (slot < 0) return false;
    const double* p = nullptr;
    const double* j = nullptr;
    Lookup(parameters, slot, jacobian != nullptr, &p, &j);
    if (!AllFinite(p, 3)) return false;
    for (int a = 0; a < 3; ++a) position[a] += w * p[a];
    if (jacobian == nullptr) continue;
    if (!AllFinite(j, 3 * P)) return false;
    for (int e = 0; e < 3 * P; ++e) jacobian[e] += w * j[e];
  }
  return true;
}

void ModelEvaluationCache::AddParameterBlocks(ceres::Problem* problem) {
  for (int b = 0; b < num_blocks(); ++b)
    problem->AddParameterBlock(block_pointers_[b], block_sizes_[b]);
}

void ModelEvaluationCache::HoldKindConstant(ceres::Problem* problem,
                                            ParamKind kind) {
  for (int b = 0; b < num_blocks(); ++b) {
    if (block_kinds_[b] != kind) continue;
    if (!problem->HasParameterBlock(block_pointers_[b])) {
      problem->AddParameterBlock(block_pointers_[b], block_sizes_[b]);
    }
    problem->SetParameterBlockConstant(block_pointers_[b]);
  }
}

void EvaluationCallbacks::PrepareForEvaluation(bool evaluate_jacobians,
                                               bool new_evaluation_point) {
  for (ceres::EvaluationCallback* callback : callbacks_) {
    callback->PrepareForEvaluation(evaluate_jacobians, new_evaluation_point);
  }
}

void ModelEvaluationCache::HoldParamsConstant(ceres::Problem* problem,
                                              const std::vector<int>& params) {
  std::vector<std::vector<int>> held(num_blocks());
  for (int j : params) {
    if (j < 0 || j >= model_.num_params()) {
      throw std::invalid_argument("HoldParamsConstant: no parameter " +
                                  std::to_string(j));
    }
    held[param_block_[j]].push_back(param_offset_[j]);
  }
  for (int b = 0; b < num_blocks(); ++b) {
    std::vector<int>& offsets = held[b];
    if (offsets.empty()) continue;
    std::sort(offsets.begin(), offsets.end());
    offsets.erase(std::unique(offsets.begin(), offsets.end()), offsets.end());
    if (!problem->HasParameterBlock(block_pointers_[b])) {
      problem->AddParameterBlock(block_pointers_[b], block_sizes_[b]);
    }
    if (static_cast<int>(offsets.size()) == block_sizes_[b]) {
      problem->SetParameterBlockConstant(block_pointers_[b]);
    } else {
      problem->SetManifold(block_pointers_[b],
                           new ceres::SubsetManifold(block_sizes_[b], offsets));
    }
  }
}

PointResidual3D::PointResidual3D(ModelEvaluationCache* cache,
                                 const SurfacePoint& point,
                                 const Eigen::Vector3d& target, double weight)
    : cache_(cache), point_(point), target_(target), weight_(weight) {
  CheckPointInCache(*cache, point, "PointResidual3D");
  if (!target.allFinite() || !std::isfinite(weight)) {
    throw std::invalid_argument(
        "PointResidual3D: the target and weight must be finite");
  }
  set_num_residuals(3);
  *mutable_parameter_block_sizes() = cache->block_sizes();
}

bool PointResidual3D::Evaluate(double const* const* parameters,
                               double* residuals, double** jacobians) const {
  const int P = cache_->model().num_params();
  double position[3];
  double* const jq = PointJacobianBuffer(P, jacobians);
  if (!cache_->PointAt(parameters, point_, position, jq)) return false;
  for (int a = 0; a < 3; ++a)
    residuals[a] = weight_ * (position[a] - target_[a]);
  SplitIntoBlocks(*cache_, nullptr, jq, 3, weight_, jacobians);
  return true;
}

NodePairResidual::NodePairResidual(ModelEvaluationCache* cache, int node_a,
                                   int node_b, const Eigen::Vector3d& offset,
                                   double weight)
    : cache_(cache),
      node_a_(node_a),
      node_b_(node_b),
      offset_(offset),
      weight_(weight) {
  CheckNodeInCache(*cache, node_a, "NodePairResidual");
  CheckNodeInCache(*cache, node_b, "NodePairResidual");
  if (!offset.allFinite() || !std::isfinite(weight)) {
    throw std::invalid_argument(
        "NodePairResidual: the offset and weight must be finite");
  }
  set_num_residuals(3);
  *mutable_parameter_block_sizes() = cache->block_sizes();
}

bool NodePairResidual::Evaluate(double const* const* parameters,
                                double* residuals, double** jacobians) const {
  // p_a - p_b as the surface point a - b (weights 1 and -1).
  const SurfacePoint difference{{{node_a_, node_b_, node_a_}},
                                {{1.0, -1.0, 0.0}}};
  const int P = cache_->model().num_params();
  double d[3];
  double* const jd = PointJacobianBuffer(P, jacobians);
  if (!cache_->PointAt(parameters, difference, d, jd)) return false;
  for (int k = 0; k < 3; ++k) residuals[k] = weight_ * (d[k] - offset_[k]);
  SplitIntoBlocks(*cache_, nullptr, jd, 3, weight_, jacobians);
  return true;
}

ProjectionResidual::ProjectionResidual(ModelEvaluationCache* cache,
                                       const SurfacePoint& point,
                                       const PinholeCamera& camera,
                                       const Eigen::Vector2d& observed,
                                       double weight)
    : cache_(cache),
      point_(point),
      camera_(camera),
      observed_(observed),
      weight_(weight) {
  CheckPointInCache(*cache, point, "ProjectionResidual");
  if (!observed.allFinite() || !std::isfinite(weight)) {
    throw std::invalid_argument(
        "ProjectionResidual: the observation and weight must be finite");
  }
  set_num_residuals(2);
  *mutable_parameter_block_sizes() = cache->block_sizes();
}

bool ProjectionResidual::Evaluate(double const* const* parameters,
                                  double* residuals, double** jacobians) const {
  const int P = cache_->model().num_params();
  double position[3];
  double* const jq = PointJacobianBuffer(P, jacobians);
  if (!cache_->PointAt(parameters, point_, position, jq)) return false;
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> d_pixel;
  if (!camera_.Project(Eigen::Vector3d(position[0], position[1], position[2]),
                       &pixel, jacobians ? &d_pixel : nullptr)) {
    return false;  // behind the camera: no defined projection
  }
  residuals[0] = weight_ * (pixel.x() - observed_.x());
  residuals[1] = weight_ * (pixel.y() - observed_.y());
  if (jacobians == nullptr) return true;
  // d r / d q = weight * (d pixel / d p) (d p / d q)
  const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> left = d_pixel;
  SplitIntoBlocks(*cache_, left.data(), jq, 2, weight_, jacobians);
  return true;
}

ParameterPrior::ParameterPrior(const ModelEvaluationCache& cache,
                               std::vector<int> params,
                               std::vector<double> means,
                               std::vector<double> sigmas)
    : params_(std::move(params)),
      means_(std::move(means)),
      sigmas_(std::move(sigmas)) {
  if (params_.empty() || params_.size() != means_.size() ||
      params_.size() != sigmas_.size()) {
    throw std::invalid_argument(
        "ParameterPrior: needs one mean and one sigma per parameter");
  }
  for (size_t k = 0; k < params_.size(); ++k) {
    if (params_[k] < 0 || params_[k] >= cache.model().num_params()) {
      throw std::invalid_argument("ParameterPrior: no parameter " +
                                  std::to_string(params_[k]));
    }
    if (!std::isfinite(means_[k]) || !(sigmas_[k] > 0.0) ||
        !std::isfinite(sigmas_[k])) {
      throw std::invalid_argument(
          "ParameterPrior: parameter '" + cache.model().param(params_[k]).name +
          "' needs a finite mean and a positive, finite sigma");
    }
    blocks_.push_back(cache.BlockOfParam(params_[k]));
    offsets_.push_back(cache.OffsetOfParam(params_[k]));
  }
  set_num_residuals(static_cast<int>(params_.size()));
  *mutable_parameter_block_sizes() = cache.block_sizes();
}

bool ParameterPrior::Evaluate(double const* const* parameters,
                              double* residuals, double** jacobians) const {
  const int n = static_cast<int>(params_.size());
  for (int k = 0; k < n; ++k) {
    residuals[k] =
        (parameters[blocks_[k]][offsets_[k]] - means_[k]) / sigmas_[k];
  }
  if (jacobians == nullptr) return true;
  const std::vector<int32_t>& sizes = parameter_block_sizes();
  for (size_t b = 0; b < sizes.size(); ++b) {
    if (jacobians[b] != nullptr)
      std::fill(jacobians[b], jacobians[b] + n * sizes[b], 0.0);
  }
  for (int k = 0; k < n; ++k) {
    if (jacobians[blocks_[k]] != nullptr) {
      jacobians[blocks_[k]][k * sizes[blocks_[k]] + offsets_[k]] =
          1.0 / sigmas_[k];
    }
  }
  return true;
}

ceres::ResidualBlockId AddPriorFromModel(ceres::Problem* problem,
                                         ModelEvaluationCache* cache,
                                         ParamKind kind,
                                         double relative_sigma,
                                         const std::map<int, double>& absolute_sigmas) {
  std::vector<int> params;
  std::vector<double> means, sigmas;
  for (int j : cache->model().ParamsOfKind(kind)) {
    const ParamInfo& p = cache->model().param(j);
    if (!p.has_lower() || !p.has_upper() || !(p.upper > p.lower)) continue;
    params.push_back(j);
    means.push_back(p.default_value);
    const auto absolute = absolute_sigmas.find(j);
    sigmas.push_back(absolute != absolute_sigmas.end() ? absolute->second
                                                       : relative_sigma * (p.upper - p.lower));
  }
  if (params.empty()) return nullptr;
  return problem->AddResidualBlock(
      new ParameterPrior(*cache, params, means, sigmas), nullptr,
      cache->blocks());
}

void SetBoundsFromModel(ceres::Problem* problem,
                        const ModelEvaluationCache& cache) {
  for (int j = 0; j < cache.model().num_params(); ++j) {
    const ParamInfo& p = cache.model().param(j);
    double* block = cache.blocks()[cache.BlockOfParam(j)];
    if (p.has_lower())
      problem->SetParameterLowerBound(block, cache.OffsetOfParam(j), p.lower);
    if (p.has_upper())
      problem->SetParameterUpperBound(block, cache.OffsetOfParam(j), p.upper);
  }
}

}  // namespace dag
