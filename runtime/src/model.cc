#include "dag/model.h"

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
  const int n = num_nodes();
  const int p = num_params();
  for (int node : nodes) {
    if (node < 0 || node >= n) {
      throw std::out_of_range("model '" + name() + "' has no normal node " +
                              std::to_string(node));
    }
  }
  if (nodes.empty()) return;
  // One buffer per thread: the tracker evaluates a subset every solver
  // iteration.
  thread_local std::vector<double> all_positions;
  thread_local std::vector<double> all_jacobian;
  all_positions.resize(3 * static_cast<size_t>(n));
  if (jacobian != nullptr) all_jacobian.resize(3 * static_cast<size_t>(n) * p);
  Evaluate(q, all_positions.data(), jacobian ? all_jacobian.data() : nullptr);
  for (size_t k = 0; k < nodes.size(); ++k) {
    const size_t node = static_cast<size_t>(nodes[k]);
    for (int axis = 0; axis < 3; ++axis) {
      positions[3 * k + axis] = all_positions[3 * node + axis];
      if (jacobian != nullptr) {
        const double* src = all_jacobian.data() + (3 * node + axis) * p;
        double* dst = jacobian + (3 * k + axis) * p;
        for (int j = 0; j < p; ++j) dst[j] = src[j];
      }
    }
  }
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
