#include "dag/model.h"

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>

namespace dag {

const char* ParamKindName(ParamKind kind) {
  switch (kind) {
    case ParamKind::kStatic:
      return "static";
    case ParamKind::kGlobal:
      return "global";
    case ParamKind::kLocal:
      return "local";
  }
  return "?";
}

ParamKind ParseParamKind(std::string_view name) {
  if (name == "static") return ParamKind::kStatic;
  if (name == "global") return ParamKind::kGlobal;
  if (name == "local") return ParamKind::kLocal;
  throw std::invalid_argument("unknown parameter kind '" + std::string(name) +
                              "' (expected static, global or local)");
}

namespace {

void CheckNode(const std::string& model, const std::string& what, int node,
               int num_nodes) {
  if (node < 0 || node >= num_nodes) {
    throw std::invalid_argument("model '" + model + "': " + what +
                                " refers to node " + std::to_string(node) +
                                ", but the model has " +
                                std::to_string(num_nodes) + " normal nodes");
  }
}

}  // namespace

Model::Model(ModelDescription description)
    : description_(std::move(description)) {
  const ModelDescription& d = description_;
  const int n = static_cast<int>(d.node_names.size());
  std::unordered_set<std::string> seen;
  for (size_t i = 0; i < d.params.size(); ++i) {
    const ParamInfo& p = d.params[i];
    if (!seen.insert(p.name).second) {
      throw std::invalid_argument("model '" + d.name + "': parameter '" +
                                  p.name + "' declared twice");
    }
    if (std::isnan(p.lower) || std::isnan(p.upper) || p.lower > p.upper) {
      throw std::invalid_argument("model '" + d.name + "': parameter '" +
                                  p.name +
                                  "' has bounds that are not an interval");
    }
  }
  for (size_t t = 0; t < d.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      CheckNode(d.name, "triangle " + std::to_string(t), d.triangles[t][k], n);
    }
  }
  for (const Landmark& l : d.landmarks) {
    CheckNode(d.name, "landmark '" + l.name + "'", l.node, n);
  }
  for (const Lod& lod : d.lods) {
    for (int node : lod.nodes)
      CheckNode(d.name, "lod '" + lod.name + "'", node, n);
  }
  static_params_ = ParamsOfKind(ParamKind::kStatic);
}

int Model::FindParam(std::string_view name) const {
  for (size_t i = 0; i < description_.params.size(); ++i) {
    if (description_.params[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int Model::FindNode(std::string_view name) const {
  for (size_t i = 0; i < description_.node_names.size(); ++i) {
    if (description_.node_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int Model::FindLandmark(std::string_view name) const {
  for (size_t i = 0; i < description_.landmarks.size(); ++i) {
    if (description_.landmarks[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int Model::FindLod(std::string_view name) const {
  for (size_t i = 0; i < description_.lods.size(); ++i) {
    if (description_.lods[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<double> Model::DefaultParams() const {
  std::vector<double> q;
  q.reserve(description_.params.size());
  for (const ParamInfo& p : description_.params) q.push_back(p.default_value);
  return q;
}

std::vector<int> Model::ParamsOfKind(ParamKind kind) const {
  std::vector<int> out;
  for (size_t i = 0; i < description_.params.size(); ++i) {
    if (description_.params[i].kind == kind) out.push_back(static_cast<int>(i));
  }
  return out;
}

void Model::EvaluateLod(int lod, const double* q, double* positions,
                        double* jacobian) const {
  if (lod < 0 || lod >= static_cast<int>(description_.lods.size())) {
    throw std::out_of_range("model '" + name() + "' has no level of detail " +
                            std::to_string(lod));
  }
  EvaluateNodes(description_.lods[lod].nodes, q, positions, jacobian);
}

void Model::EvaluateNodes(const std::vector<int>& nodes, const double* q,
                          double* positions, double* jacobian) const {
  EvaluateAllAndGather(nodes, positions, jacobian,
                       [&](double* all_positions, double* all_jacobian) {
                         Evaluate(q, all_positions, all_jacobian);
                       });
}

void Model::CheckNodeIndices(const std::vector<int>& nodes) const {
  const int n = num_nodes();
  for (int node : nodes) {
    if (node < 0 || node >= n) {
      throw std::out_of_range("model '" + name() + "' has no normal node " +
                              std::to_string(node));
    }
  }
}

void Model::GatherRows(const std::vector<int>& nodes,
                       const double* all_positions, const double* all_jacobian,
                       double* positions, double* jacobian) const {
  const size_t p = static_cast<size_t>(num_params());
  for (size_t k = 0; k < nodes.size(); ++k) {
    const size_t node = static_cast<size_t>(nodes[k]);
    std::copy(all_positions + 3 * node, all_positions + 3 * node + 3,
              positions + 3 * k);
    if (jacobian != nullptr) {
      const double* src = all_jacobian + 3 * node * p;
      std::copy(src, src + 3 * p, jacobian + 3 * k * p);
    }
  }
}

// One buffer per thread: the tracker evaluates a subset every solver
// iteration.
std::vector<double>& Model::ThreadPositions() {
  thread_local std::vector<double> buffer;
  return buffer;
}

std::vector<double>& Model::ThreadJacobian() {
  thread_local std::vector<double> buffer;
  return buffer;
}

std::unique_ptr<PreparedState> Model::NewPreparedState() const {
  std::unique_ptr<PreparedState> state = MakePreparedState();
  if (state == nullptr || state->model_ != this) {
    throw std::logic_error("model '" + name() +
                           "': MakePreparedState made no state of its own");
  }
  return state;
}

void Model::CheckState(const PreparedState& state, bool must_be_prepared,
                       const char* who) const {
  if (state.model_ != this) {
    throw std::invalid_argument(std::string(who) + ": model '" + name() +
                                "' got a state made by model '" +
                                state.model_->name() + "'");
  }
  if (must_be_prepared && !state.prepared_) {
    throw std::invalid_argument(std::string(who) + ": model '" + name() +
                                "': the state is not prepared (call Prepare)");
  }
}

void Model::Prepare(const double* q, PreparedState* state) const {
  if (state == nullptr) {
    throw std::invalid_argument("Prepare: model '" + name() + "': no state");
  }
  CheckState(*state, false, "Prepare");
  state->prepared_ = false;  // until DoPrepare has succeeded
  state->static_values_.resize(static_params_.size());
  for (size_t k = 0; k < static_params_.size(); ++k) {
    state->static_values_[k] = q[static_params_[k]];
  }
  DoPrepare(q, state);
  state->prepared_ = true;
}

void Model::EvaluatePrepared(const PreparedState& state, const double* q,
                             double* positions, double* jacobian) const {
  CheckState(state, true, "EvaluatePrepared");
  DoEvaluatePrepared(state, q, positions, jacobian);
}

void Model::EvaluatePreparedNodes(const PreparedState& state,
                                  const std::vector<int>& nodes,
                                  const double* q, double* positions,
                                  double* jacobian) const {
  CheckState(state, true, "EvaluatePreparedNodes");
  DoEvaluatePreparedNodes(state, nodes, q, positions, jacobian);
}

void Model::EvaluatePreparedLod(const PreparedState& state, int lod,
                                const double* q, double* positions,
                                double* jacobian) const {
  CheckState(state, true, "EvaluatePreparedLod");
  DoEvaluatePreparedLod(state, lod, q, positions, jacobian);
}

namespace {

// The base PreparedState has a protected constructor: the default state.
class StaticValuesState final : public PreparedState {
 public:
  explicit StaticValuesState(const Model& model) : PreparedState(model) {}
};

}  // namespace

std::unique_ptr<PreparedState> Model::MakePreparedState() const {
  return std::make_unique<StaticValuesState>(*this);
}

void Model::DoPrepare(const double* /*q*/, PreparedState* /*state*/) const {}

const double* Model::MergeStaticValues(const PreparedState& state,
                                       const double* q) const {
  thread_local std::vector<double> merged;
  const size_t p = static_cast<size_t>(num_params());
  if (q != merged.data()) {
    merged.resize(p);
    std::copy(q, q + p, merged.begin());
  }
  for (size_t k = 0; k < static_params_.size(); ++k) {
    merged[static_params_[k]] = state.static_values()[k];
  }
  return merged.data();
}

void Model::DoEvaluatePrepared(const PreparedState& state, const double* q,
                               double* positions, double* jacobian) const {
  Evaluate(MergeStaticValues(state, q), positions, jacobian);
}

void Model::DoEvaluatePreparedNodes(const PreparedState& state,
                                    const std::vector<int>& nodes,
                                    const double* q, double* positions,
                                    double* jacobian) const {
  EvaluateNodes(nodes, MergeStaticValues(state, q), positions, jacobian);
}

void Model::DoEvaluatePreparedLod(const PreparedState& state, int lod,
                                  const double* q, double* positions,
                                  double* jacobian) const {
  EvaluateLod(lod, MergeStaticValues(state, q), positions, jacobian);
}

Evaluation Model::EvaluateAt(const std::vector<double>& q,
                             bool with_jacobian) const {
  if (static_cast<int>(q.size()) != num_params()) {
    throw std::invalid_argument("model '" + name() + "' takes " +
                                std::to_string(num_params()) +
                                " parameters, got " + std::to_string(q.size()));
  }
  Evaluation e;
  e.positions.resize(3 * static_cast<size_t>(num_nodes()));
  if (with_jacobian) {
    e.jacobian.resize(3 * static_cast<size_t>(num_nodes()) * num_params());
  }
  Evaluate(q.data(), e.positions.data(),
           with_jacobian ? e.jacobian.data() : nullptr);
  return e;
}

bool AllFinite(const double* values, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) return false;
  }
  return true;
}

}  // namespace dag
