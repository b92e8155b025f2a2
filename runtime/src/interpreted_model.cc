#include "dag/interpreted_model.h"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "ir_dag.h"

namespace dag {

std::unique_ptr<InterpretedModel> InterpretedModel::FromJson(
    const std::string& text, const std::string& origin) {
  internal::ParsedIr ir = internal::ParseIr(text, origin);
  try {
    return std::unique_ptr<InterpretedModel>(new InterpretedModel(
        std::move(ir.description), std::move(ir.source),
        std::make_unique<internal::IrDag>(std::move(ir.dag))));
  } catch (const std::invalid_argument& e) {  // the model description's checks
    throw std::runtime_error(origin + ": " + e.what());
  } catch (const std::runtime_error& e) {  // a cycle
    throw std::runtime_error(origin + ": " + e.what());
  }
}

InterpretedModel::InterpretedModel(ModelDescription description,
                                   std::string source,
                                   std::unique_ptr<internal::IrDag> dag)
    : Model(std::move(description)),
      source_(std::move(source)),
      dag_(std::move(dag)),
      evaluator_(std::make_unique<internal::DagEvaluator>(*dag_)) {
  pattern_.row_start.push_back(0);
  for (int output : dag_->outputs) {
    for (int axis = 0; axis < 3; ++axis) {
      const auto [cols, count] = evaluator_->node_columns(output, axis);
      pattern_.cols.insert(pattern_.cols.end(), cols, cols + count);
      pattern_.row_start.push_back(static_cast<int>(pattern_.cols.size()));
    }
  }
}

InterpretedModel::~InterpretedModel() = default;

int InterpretedModel::num_dag_nodes() const {
  return static_cast<int>(dag_->nodes.size());
}
int InterpretedModel::num_scalars() const {
  return static_cast<int>(dag_->scalars.size());
}

void InterpretedModel::Evaluate(const double* q, double* positions,
                                double* jacobian) const {
  std::vector<int> all(num_nodes());
  for (int i = 0; i < num_nodes(); ++i) all[i] = i;
  EvaluateNodes(all, q, positions, jacobian);
}

void InterpretedModel::EvaluateNodes(const std::vector<int>& nodes,
                                     const double* q, double* positions,
                                     double* jacobian) const {
  std::vector<int> dag_nodes;
  dag_nodes.reserve(nodes.size());
  for (int node : nodes) {
    if (node < 0 || node >= num_nodes()) {
      throw std::out_of_range("model '" + name() + "' has no normal node " +
                              std::to_string(node));
    }
    dag_nodes.push_back(dag_->outputs[node]);
  }
  const size_t P = static_cast<size_t>(num_params());
  std::lock_guard<std::mutex> lock(mutex_);
  evaluator_->Evaluate(q, dag_nodes, jacobian != nullptr);
  for (size_t k = 0; k < dag_nodes.size(); ++k) {
    const double* p = evaluator_->position(dag_nodes[k]);
    for (int axis = 0; axis < 3; ++axis) {
      positions[3 * k + axis] = p[axis];
      if (jacobian == nullptr) continue;
      const double* row = evaluator_->jacobian_row(dag_nodes[k], axis);
      std::copy(row, row + P, jacobian + (3 * k + axis) * P);
    }
  }
}

void InterpretedModel::EvaluateSparse(const double* q, double* positions,
                                      double* jacobian_values) const {
  std::vector<int> all(dag_->outputs);
  std::lock_guard<std::mutex> lock(mutex_);
  evaluator_->Evaluate(q, all, true);
  size_t v = 0;
  for (size_t k = 0; k < all.size(); ++k) {
    const double* p = evaluator_->position(all[k]);
    for (int axis = 0; axis < 3; ++axis) {
      const auto [cols, count] = evaluator_->node_columns(all[k], axis);
      positions[3 * k + axis] = p[axis];
      const double* row = evaluator_->jacobian_row(all[k], axis);
      for (int c = 0; c < count; ++c) jacobian_values[v++] = row[cols[c]];
    }
  }
}

std::unique_ptr<InterpretedModel> LoadIr(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the IR file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": cannot read the IR file");
  return InterpretedModel::FromJson(text.str(), path);
}

}  // namespace dag
