// The one interface every deformable model implements: a compiled model through
// dag::GeneratedModel<T>, an IR file through dag::InterpretedModel.
// Applications talk only to dag::Model, so one model can be swapped for another
// without changing the application (the paper's first advantage of the DAG).
#ifndef DAG_MODEL_H_
#define DAG_MODEL_H_

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace dag {

// The paper's three kinds of parameters: static (fixed for one object, e.g. a
// person's face shape), global (the whole model, e.g. pose) and local (a
// region, e.g. jaw opening).
enum class ParamKind { kStatic = 0, kGlobal = 1, kLocal = 2 };
inline constexpr int kNumParamKinds = 3;

// "static", "global", "local".
const char* ParamKindName(ParamKind kind);
// Inverse of ParamKindName; throws std::invalid_argument for anything else.
ParamKind ParseParamKind(std::string_view name);

struct ParamInfo {
  std::string name;  // "brow", "rot[2]" (arrays expanded)
  ParamKind kind = ParamKind::kGlobal;
  double default_value = 0.0;
  double lower = -HUGE_VAL;  // -inf when no bound was declared
  double upper = HUGE_VAL;   // +inf when no bound was declared
  std::string description;

  bool has_lower() const { return std::isfinite(lower); }
  bool has_upper() const { return std::isfinite(upper); }
};

// Node indices are positions in the model's normal-node (output) order.
using Triangle = std::array<int, 3>;

struct Landmark {
  std::string name;
  int node = -1;
};

// A level of detail: a named subset of normal nodes.
struct Lod {
  std::string name;
  std::vector<int> nodes;
};

// The structural non-zeros of the (3N x P) Jacobian in CSR form: row r holds
// columns cols[row_start[r] .. row_start[r + 1]).
struct JacobianPattern {
  std::vector<int> row_start;  // 3 * num_nodes + 1 entries
  std::vector<int> cols;
  int nonzeros() const { return static_cast<int>(cols.size()); }
};

// Everything about a model except how to evaluate it.
struct ModelDescription {
  std::string name;
  std::vector<ParamInfo> params;        // q in declaration order
  std::vector<std::string> node_names;  // normal nodes in output order
  std::vector<Triangle> triangles;
  std::vector<Landmark> landmarks;
  std::vector<Lod> lods;
};

// Positions and Jacobian of a set of nodes, owned (see Model::EvaluateAt).
struct Evaluation {
  std::vector<double> positions;  // 3 per node
  std::vector<double>
      jacobian;  // (3 * nodes) x num_params, row-major; may be empty
};

class Model;

// What a model computes from its static parameters alone (the person's shape),
// made once by Model::Prepare and then read by every Model::EvaluatePrepared
// call (tracking: pose and expression change every frame, the shape does not).
// Opaque: each implementation keeps what it needs (the generated struct's
// Prepared, or the static values themselves). Made by Model::NewPreparedState
// for one model; used with another model it is a std::invalid_argument. Not
// copyable; read-only during EvaluatePrepared, so several threads may share
// one.
class PreparedState {
 public:
  virtual ~PreparedState() = default;
  PreparedState(const PreparedState&) = delete;
  PreparedState& operator=(const PreparedState&) = delete;

  const Model& model() const { return *model_; }
  // False until Prepare has filled it.
  bool prepared() const { return prepared_; }
  // The values of the static parameters Prepare saw, in the order of
  // Model::ParamsOfKind(ParamKind::kStatic).
  const std::vector<double>& static_values() const { return static_values_; }

 protected:
  explicit PreparedState(const Model& model) : model_(&model) {}

 private:
  friend class Model;
  const Model* model_;
  bool prepared_ = false;
  std::vector<double> static_values_;
};

class Model {
 public:
  virtual ~Model() = default;
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  const std::string& name() const { return description_.name; }
  const ModelDescription& description() const { return description_; }

  int num_params() const {
    return static_cast<int>(description_.params.size());
  }
  const std::vector<ParamInfo>& params() const { return description_.params; }
  const ParamInfo& param(int i) const { return description_.params.at(i); }

  int num_nodes() const {
    return static_cast<int>(description_.node_names.size());
  }
  const std::vector<std::string>& node_names() const {
    return description_.node_names;
  }
  const std::vector<Triangle>& triangles() const {
    return description_.triangles;
  }
  const std::vector<Landmark>& landmarks() const {
    return description_.landmarks;
  }
  const std::vector<Lod>& lods() const { return description_.lods; }

  // Index lookups; -1 when there is no such name.
  int FindParam(std::string_view name) const;
  int FindNode(std::string_view name) const;
  int FindLandmark(std::string_view name) const;
  int FindLod(std::string_view name) const;

  std::vector<double> DefaultParams() const;
  // Indices into q of the parameters of one kind, in declaration order.
  std::vector<int> ParamsOfKind(ParamKind kind) const;

  // Positions of all normal nodes (3 * num_nodes(), x y z per node) and, unless
  // `jacobian` is null, the Jacobian: (3 * num_nodes()) x num_params(),
  // row-major, row 3 * node + axis. Non-finite results (e.g. a zero pose
  // quaternion) are not hidden: check with AllFinite before handing them on.
  virtual void Evaluate(const double* q, double* positions,
                        double* jacobian) const = 0;

  // The same for the nodes of level of detail `lod` only; row 3 * k + axis is
  // the k-th node of lods()[lod]. Throws std::out_of_range for a bad lod.
  virtual void EvaluateLod(int lod, const double* q, double* positions,
                           double* jacobian) const;

  // The same for any subset of normal nodes (e.g. the visible ones), rows in
  // the order of `nodes`. An empty subset writes nothing. Throws
  // std::out_of_range for a node index outside [0, num_nodes()). The base
  // version evaluates the whole model and gathers; implementations that can
  // cull the DAG override it.
  virtual void EvaluateNodes(const std::vector<int>& nodes, const double* q,
                             double* positions, double* jacobian) const;

  // The Jacobian's fixed sparsity pattern and an evaluation that fills only its
  // values (jacobian_pattern().nonzeros() doubles).
  virtual const JacobianPattern& jacobian_pattern() const = 0;
  virtual void EvaluateSparse(const double* q, double* positions,
                              double* jacobian_values) const = 0;

  // Convenience: evaluate all nodes at q (q.size() must be num_params()).
  Evaluation EvaluateAt(const std::vector<double>& q,
                        bool with_jacobian = true) const;

  // Staged evaluation (tracking). What depends only on the static parameters
  // is computed once by Prepare; EvaluatePrepared then computes the rest for
  // each new value of the global and local parameters:
  //
  //   std::unique_ptr<dag::PreparedState> state = model->NewPreparedState();
  //   model->Prepare(q.data(), state.get());   // reads only static q[i]
  //   for (...) {                              // every frame
  //     update_pose_and_expression(&q);
  //     model->EvaluatePrepared(*state, q.data(), positions, jacobian);
  //   }
  //
  // Prepare reads only the static entries of q. EvaluatePrepared reads only
  // the global and local ones and writes exactly what Evaluate writes for the
  // static values Prepare saw, including the Jacobian's static columns
  // (`jacobian` may be null). EvaluatePreparedNodes and EvaluatePreparedLod
  // are the same for EvaluateNodes and EvaluateLod. Re-run Prepare when a
  // static parameter changes. A compiled model runs its own Prepare /
  // EvaluatePrepared; other models keep the static values and evaluate in
  // full. The three EvaluatePrepared functions throw std::invalid_argument
  // for a state made by another model or not prepared yet, and the errors of
  // their unstaged counterparts.
  std::unique_ptr<PreparedState> NewPreparedState() const;
  // Throws std::invalid_argument for a state made by another model.
  void Prepare(const double* q, PreparedState* state) const;
  void EvaluatePrepared(const PreparedState& state, const double* q,
                        double* positions, double* jacobian) const;
  void EvaluatePreparedNodes(const PreparedState& state,
                             const std::vector<int>& nodes, const double* q,
                             double* positions, double* jacobian) const;
  void EvaluatePreparedLod(const PreparedState& state, int lod,
                           const double* q, double* positions,
                           double* jacobian) const;

 protected:
  // Checks the description (indices in range, bounds ordered, names unique);
  // throws std::invalid_argument naming the offending entry.
  explicit Model(ModelDescription description);

  // The staged evaluation's implementation, called after the checks (the
  // state is this model's and, but for DoPrepare, prepared; the nodes and the
  // lod are not checked yet). The defaults keep the static values in a plain
  // PreparedState and evaluate the whole q -- the state's static values, the
  // caller's global and local ones -- with Evaluate, EvaluateNodes and
  // EvaluateLod. An implementation that overrides one of them overrides
  // MakePreparedState and DoPrepare too.
  virtual std::unique_ptr<PreparedState> MakePreparedState() const;
  // Fills `state` (made by MakePreparedState) from the static entries of q;
  // state->static_values() are already set.
  virtual void DoPrepare(const double* q, PreparedState* state) const;
  virtual void DoEvaluatePrepared(const PreparedState& state, const double* q,
                                  double* positions, double* jacobian) const;
  virtual void DoEvaluatePreparedNodes(const PreparedState& state,
                                       const std::vector<int>& nodes,
                                       const double* q, double* positions,
                                       double* jacobian) const;
  virtual void DoEvaluatePreparedLod(const PreparedState& state, int lod,
                                     const double* q, double* positions,
                                     double* jacobian) const;

  // q with its static entries replaced by the state's, in a buffer of this
  // thread that is valid until the next call on this thread.
  const double* MergeStaticValues(const PreparedState& state,
                                  const double* q) const;
  // Throws std::out_of_range for a node index outside [0, num_nodes()).
  void CheckNodeIndices(const std::vector<int>& nodes) const;
  // Evaluates every node with evaluate_all(all_positions, all_jacobian) into
  // buffers of this thread and copies the rows of `nodes` (checked first) into
  // positions and jacobian (null: no Jacobian): EvaluateNodes for models that
  // cannot cull.
  template <typename EvaluateAll>
  void EvaluateAllAndGather(const std::vector<int>& nodes, double* positions,
                            double* jacobian,
                            const EvaluateAll& evaluate_all) const;

 private:
  void CheckState(const PreparedState& state, bool must_be_prepared,
                  const char* who) const;
  void GatherRows(const std::vector<int>& nodes, const double* all_positions,
                  const double* all_jacobian, double* positions,
                  double* jacobian) const;
  // Per-thread buffers for the whole model's positions and Jacobian.
  static std::vector<double>& ThreadPositions();
  static std::vector<double>& ThreadJacobian();

  ModelDescription description_;
  std::vector<int> static_params_;
};

// True when all n values are finite.
bool AllFinite(const double* values, int n);

template <typename EvaluateAll>
void Model::EvaluateAllAndGather(const std::vector<int>& nodes,
                                 double* positions, double* jacobian,
                                 const EvaluateAll& evaluate_all) const {
  CheckNodeIndices(nodes);
  if (nodes.empty()) return;
  std::vector<double>& all_positions = ThreadPositions();
  std::vector<double>& all_jacobian = ThreadJacobian();
  all_positions.resize(3 * static_cast<size_t>(num_nodes()));
  if (jacobian != nullptr) {
    all_jacobian.resize(3 * static_cast<size_t>(num_nodes()) * num_params());
  }
  evaluate_all(all_positions.data(),
               jacobian != nullptr ? all_jacobian.data() : nullptr);
  GatherRows(nodes, all_positions.data(), all_jacobian.data(), positions,
             jacobian);
}

}  // namespace dag

#endif  // DAG_MODEL_H_
