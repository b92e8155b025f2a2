// The interpreted DAG: the paper's own design as a second implementation of
// dag::Model. It loads the IR that `dagc ir` writes (spec/ir.md) at run time
// and evaluates it recursively -- a node asks its dependency, the dependency
// asks its parent nodes and scalars -- with every position, value and gradient
// cached for the evaluation. No rebuild is needed to use a new or changed
// model, and it is the baseline the generated code is measured against.
#ifndef DAG_INTERPRETED_MODEL_H_
#define DAG_INTERPRETED_MODEL_H_

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "dag/model.h"

namespace dag {
namespace internal {
struct IrDag;
class DagEvaluator;
}  // namespace internal

class InterpretedModel final : public Model {
 public:
  // Parses IR JSON text; `origin` names it in error messages. Throws
  // std::runtime_error naming the offending field for malformed IR.
  static std::unique_ptr<InterpretedModel> FromJson(
      const std::string& text, const std::string& origin = "<ir>");
  ~InterpretedModel() override;

  // Evaluation is serialised by a mutex (the cache is shared), so one model may
  // be used from several threads, one evaluation at a time.
  void Evaluate(const double* q, double* positions,
                double* jacobian) const override;
  // Evaluates only what the requested nodes need (the DAG is culled on demand).
  void EvaluateNodes(const std::vector<int>& nodes, const double* q,
                     double* positions, double* jacobian) const override;
  const JacobianPattern& jacobian_pattern() const override { return pattern_; }
  void EvaluateSparse(const double* q, double* positions,
                      double* jacobian_values) const override;

  // The .dag file the IR was written from.
  const std::string& source() const { return source_; }
  // All nodes (normal and ghost) and shared scalars of the DAG.
  int num_dag_nodes() const;
  int num_scalars() const;

 private:
  InterpretedModel(ModelDescription description, std::string source,
                   std::unique_ptr<internal::IrDag> dag);

  std::string source_;
  std::unique_ptr<internal::IrDag> dag_;
  std::unique_ptr<internal::DagEvaluator> evaluator_;  // guarded by mutex_
  JacobianPattern pattern_;
  mutable std::mutex mutex_;
};

// Reads an IR file (`dagc ir MODEL.dag -o FILE.json`). Throws
// std::runtime_error when it cannot be read or is malformed.
std::unique_ptr<InterpretedModel> LoadIr(const std::string& path);

}  // namespace dag

#endif  // DAG_INTERPRETED_MODEL_H_
