// The one interface every deformable model implements: a compiled model through
// dag::GeneratedModel<T>, an IR file through dag::InterpretedModel.
// Applications talk only to dag::Model, so one model can be swapped for another
// without changing the application (the paper's first advantage of the DAG).
#ifndef DAG_MODEL_H_
#define DAG_MODEL_H_

#include <array>
#include <cmath>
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

 protected:
  // Checks the description (indices in range, bounds ordered, names unique);
  // throws std::invalid_argument naming the offending entry.
  explicit Model(ModelDescription description);

 private:
  ModelDescription description_;
};

// True when all n values are finite.
bool AllFinite(const double* values, int n);

}  // namespace dag

#endif  // DAG_MODEL_H_
