// Ceres integration: cost functions with analytic Jacobians straight from a
// dag::Model.
//
// The parameter vector q is split into one Ceres parameter block per kind
// (static, global, local; kinds without parameters get no block), so a tracker
// can hold the static shape constant while it solves pose and expression. A
// ModelEvaluationCache owns the blocks and evaluates the model once per solver
// evaluation point (it is the problem's ceres::EvaluationCallback); the
// per-point residual blocks only read their node's position and Jacobian from
// it.
//
//   dag::ModelEvaluationCache cache(model, q, visible_nodes);
//   ceres::Problem::Options problem_options;
//   problem_options.evaluation_callback = &cache;
//   ceres::Problem problem(problem_options);
//   cache.AddParameterBlocks(&problem);
//   cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
//   for (int node : visible_nodes) {
//     problem.AddResidualBlock(
//         new dag::ProjectionResidual(&cache, node, camera, uv[node]),
//         nullptr, cache.blocks());
//   }
//   dag::SetBoundsFromModel(&problem, cache);
//   ceres::Solve(options, &problem, &summary);
//   std::vector<double> q_solved = cache.Params();
#ifndef DAG_CERES_MODEL_H_
#define DAG_CERES_MODEL_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "dag/camera.h"
#include "dag/mesh.h"
#include "dag/model.h"

namespace dag {

class ModelEvaluationCache : public ceres::EvaluationCallback {
 public:
  // Evaluates `nodes` (normal-node indices; the residuals may read only these)
  // of `model`, starting from q. The model must outlive the cache. Throws
  // std::invalid_argument for a q of the wrong size or a node out of range.
  ModelEvaluationCache(const Model& model, const std::vector<double>& q,
                       std::vector<int> nodes);
  // All normal nodes.
  ModelEvaluationCache(const Model& model, const std::vector<double>& q);
  ModelEvaluationCache(const ModelEvaluationCache&) = delete;
  ModelEvaluationCache& operator=(const ModelEvaluationCache&) = delete;

  const Model& model() const { return model_; }

  // The parameter blocks, in kind order, for Problem::AddResidualBlock.
  const std::vector<double*>& blocks() const { return block_pointers_; }
  const std::vector<int>& block_sizes() const { return block_sizes_; }
  int num_blocks() const { return static_cast<int>(block_pointers_.size()); }
  // Makes the block of `kind` live at `storage` (as many doubles as the model
  // has parameters of that kind; its values are kept), so that the caches of
  // several samples share it in one problem -- e.g. the calibration
  // coefficients fitted over many glove poses, each pose a cache of its own.
  // Call before the blocks go into a problem. Throws std::invalid_argument when
  // the model has no parameter of that kind.
  void ShareBlock(ParamKind kind, double* storage);
  // The block of one kind, or nullptr when the model has no parameter of that
  // kind.
  double* block(ParamKind kind);
  ParamKind block_kind(int block) const { return block_kinds_[block]; }
  // Where parameter j of q lives: block index and offset in it.
  int BlockOfParam(int param) const { return param_block_[param]; }
  int OffsetOfParam(int param) const { return param_offset_[param]; }

  // q gathered from the blocks (after Solve: the solution), and the reverse.
  std::vector<double> Params() const;
  void SetParams(const std::vector<double>& q);

  // The evaluated nodes, and the slot of a normal node among them (-1 if
  // absent). When the nodes are exactly a level of detail of the model, the
  // cache evaluates through Model::EvaluateLod.
  const std::vector<int>& nodes() const { return nodes_; }
  int SlotOfNode(int node) const;
  // Changes the evaluated subset (e.g. the visible nodes of a new frame).
  // Throws std::invalid_argument for a node out of range or listed twice, and
  // then leaves the cache as it was.
  void SetNodes(std::vector<int> nodes);

  // ceres::EvaluationCallback: evaluates the model at the blocks' values once
  // per new point (positions only unless Ceres asks for Jacobians).
  //
  // A model with static parameters is evaluated in two stages
  // (Model::Prepare, then Model::EvaluatePrepared*): the cache prepares when
  // it evaluates a Jacobian at static values other than those it last
  // prepared for, and evaluates in one stage positions at such values. So with
  // the static block held constant (HoldKindConstant(problem, kStatic), a
  // tracker's solve) the model is prepared once, on the first evaluation, and
  // every later evaluation skips what depends on the shape alone.
  void PrepareForEvaluation(bool evaluate_jacobians,
                            bool new_evaluation_point) override;

  // Adds the blocks to the problem (so that constancy, manifolds and bounds can
  // be set before any residual exists).
  void AddParameterBlocks(ceres::Problem* problem);
  // Holds every parameter of one kind constant (e.g. the static shape in
  // tracking).
  void HoldKindConstant(ceres::Problem* problem, ParamKind kind);
  // Holds individual parameters constant (a ceres::SubsetManifold on their
  // blocks; a block whose parameters are all held becomes constant). Replaces
  // any manifold set on those blocks before.
  void HoldParamsConstant(ceres::Problem* problem,
                          const std::vector<int>& params);

  // For cost functions: the position (3) and Jacobian (3 x P, row-major, q's
  // column order; may be null) of a normal node at the parameter values in
  // `parameters` (one pointer per block, as Ceres passes them). Uses the cached
  // evaluation when the values are those it was made at, evaluates otherwise
  // (so GradientChecker and Problem::Evaluate without the callback also get the
  // right answer), into buffers of the calling thread. Returns false when the
  // node is not evaluated or its position or Jacobian is not finite.
  //
  // Thread-safe without a lock: Ceres evaluates residual blocks on
  // num_threads threads at once, all reading the one cached evaluation; at
  // the cached values nothing is allocated. Not to be called while the cache
  // itself changes (PrepareForEvaluation, SetParams, SetNodes, ShareBlock),
  // which Ceres never does.
  bool NodeAt(double const* const* parameters, int node, double* position,
              double* jacobian) const;
  // The same for a point on the surface (a weighted sum of nodes).
  bool PointAt(double const* const* parameters, const SurfacePoint& point,
               double* position, double* jacobian) const;
  // True when every node the point has a non-zero weight on is evaluated.
  bool Contains(const SurfacePoint& point) const;

  // How many times the model was evaluated (to check that it is once per
  // point), and how many of those began with a Model::Prepare.
  int evaluations() const { return evaluations_.load(); }
  int preparations() const { return preparations_; }

 private:
  // The position and Jacobian rows (null unless with_jacobian) of the node in
  // `slot` at `parameters`: the cached evaluation's, or this thread's.
  void Lookup(double const* const* parameters, int slot, bool with_jacobian,
              const double** position, const double** jacobian) const;
  // True when q (num_params values) equals the blocks' values in `parameters`.
  bool SameParams(const double* q, double const* const* parameters) const;
  // True when the prepared state holds the static values of q.
  bool PreparedFor(const double* q) const;
  // Evaluates nodes_ at q into positions (3 per node) and jacobian (null, or
  // 3 x P per node), through the prepared state when it holds q's static
  // values.
  void EvaluateNodesAt(const double* q, double* positions,
                       double* jacobian) const;
  // A new identity of what the cache evaluates (nodes, blocks), so that no
  // thread's own evaluation of an earlier one is taken for it.
  void Renew();

  const Model& model_;
  std::vector<int> nodes_;
  int lod_ = -1;                   // the level of detail nodes_ is, or -1
  std::vector<int> slot_of_node_;  // per normal node
  std::array<std::vector<double>, kNumParamKinds> storage_;
  std::vector<double*> block_pointers_;
  std::vector<int> block_sizes_;
  std::vector<ParamKind> block_kinds_;
  std::vector<int> param_block_;
  std::vector<int> param_offset_;
  std::vector<int> static_params_;  // indices into q

  // Written by PrepareForEvaluation (and the setters) only, read by the
  // residuals on any number of threads.
  std::uint64_t id_ = 0;       // see Renew
  bool valid_ = false;         // positions_ belong to cached_q_
  bool has_jacobian_ = false;  // and so does jacobian_
  std::vector<double> cached_q_;
  std::vector<double> positions_;  // 3 per evaluated node
  std::vector<double> jacobian_;   // 3 x P per evaluated node
  std::unique_ptr<PreparedState> prepared_;  // null without static parameters
  mutable std::atomic<int> evaluations_{0};
  int preparations_ = 0;
};

// Ceres takes one evaluation callback per problem; this one forwards to several
// (one cache per sample). It does not own them.
class EvaluationCallbacks : public ceres::EvaluationCallback {
 public:
  void Add(ceres::EvaluationCallback* callback) {
    callbacks_.push_back(callback);
  }
  void PrepareForEvaluation(bool evaluate_jacobians,
                            bool new_evaluation_point) override;

 private:
  std::vector<ceres::EvaluationCallback*> callbacks_;
};

// r = weight * (p - target): a 3-D point residual, p a node or a surface point.
class PointResidual3D : public ceres::CostFunction {
 public:
  // Throws std::invalid_argument when the point's nodes are not among the
  // cache's nodes or anything is non-finite.
  PointResidual3D(ModelEvaluationCache* cache, const SurfacePoint& point,
                  const Eigen::Vector3d& target, double weight = 1.0);
  PointResidual3D(ModelEvaluationCache* cache, int node,
                  const Eigen::Vector3d& target, double weight = 1.0)
      : PointResidual3D(cache, SurfacePoint::Node(node), target, weight) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  ModelEvaluationCache* cache_;
  SurfacePoint point_;
  Eigen::Vector3d target_;
  double weight_;
};

// r = weight * ((p_a - p_b) - offset): two nodes of one model a given vector
// apart, e.g. fingertips touching (offset zero) in a calibration pose.
class NodePairResidual : public ceres::CostFunction {
 public:
  // Throws std::invalid_argument when a node is not among the cache's nodes or
  // anything is non-finite.
  NodePairResidual(ModelEvaluationCache* cache, int node_a, int node_b,
                   const Eigen::Vector3d& offset = Eigen::Vector3d::Zero(),
                   double weight = 1.0);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  ModelEvaluationCache* cache_;
  int node_a_;
  int node_b_;
  Eigen::Vector3d offset_;
  double weight_;
};

// r = weight * (project(camera, p) - observed): a 2-D reprojection residual of
// a node or a surface point (e.g. a KLT feature attached with
// PickSurfacePoints), the Jacobian by the chain rule through the projection. A
// point behind the camera makes Evaluate return false (Ceres then rejects the
// step), never an infinite residual.
class ProjectionResidual : public ceres::CostFunction {
 public:
  ProjectionResidual(ModelEvaluationCache* cache, const SurfacePoint& point,
                     const PinholeCamera& camera,
                     const Eigen::Vector2d& observed, double weight = 1.0);
  ProjectionResidual(ModelEvaluationCache* cache, int node,
                     const PinholeCamera& camera,
                     const Eigen::Vector2d& observed, double weight = 1.0)
      : ProjectionResidual(cache, SurfacePoint::Node(node), camera, observed,
                           weight) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  ModelEvaluationCache* cache_;
  SurfacePoint point_;
  PinholeCamera camera_;
  Eigen::Vector2d observed_;
  double weight_;
};

// r_k = (q[params[k]] - means[k]) / sigmas[k]: a Gaussian prior on parameters.
// Its parameter blocks are the cache's blocks (like the point residuals).
class ParameterPrior : public ceres::CostFunction {
 public:
  // Throws std::invalid_argument for mismatched sizes, an unknown parameter or
  // a sigma that is not positive and finite.
  ParameterPrior(const ModelEvaluationCache& cache, std::vector<int> params,
                 std::vector<double> means, std::vector<double> sigmas);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::vector<int> params_;
  std::vector<int> blocks_;
  std::vector<int> offsets_;
  std::vector<double> means_;
  std::vector<double> sigmas_;
};

// A prior from the model's declarations: for every parameter of `kind` with
// both bounds declared, mean = its default, sigma = relative_sigma * (upper -
// lower), or the sigma `absolute_sigmas` gives for it (by parameter index; it
// changes only a parameter that qualifies). Returns the residual block, or
// nullptr when no parameter qualifies.
ceres::ResidualBlockId AddPriorFromModel(ceres::Problem* problem,
                                         ModelEvaluationCache* cache,
                                         ParamKind kind, double relative_sigma,
                                         const std::map<int, double>& absolute_sigmas = {});

// The model's declared bounds as Ceres bounds on the cache's blocks (parameters
// without bounds stay unbounded). The blocks must be in the problem.
void SetBoundsFromModel(ceres::Problem* problem,
                        const ModelEvaluationCache& cache);

}  // namespace dag

#endif  // DAG_CERES_MODEL_H_
