// Internal: the IR of spec/ir.md in memory, its parser, and the evaluator of
// the interpreted DAG (nodes asking their dependencies, dependencies asking
// their parents, every value and gradient cached for one evaluation).
#ifndef DAG_SRC_IR_DAG_H_
#define DAG_SRC_IR_DAG_H_

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dag/model.h"
#include "dep_kinds.h"

namespace dag {
namespace internal {

enum class ScalarOp : std::uint8_t {
  kConst,
  kParam,
  kComp,
  // unary
  kNeg,
  kSin,
  kCos,
  kTan,
  kAsin,
  kAcos,
  kAtan,
  kExp,
  kLog,
  kSqrt,
  kAbs,
  // binary
  kAdd,
  kSub,
  kMul,
  kDiv,
  kPow,
  kMod,
  kMin,
  kMax,
  kAtan2,
};

inline bool IsUnary(ScalarOp op) {
  return op >= ScalarOp::kNeg && op <= ScalarOp::kAbs;
}
inline bool IsBinary(ScalarOp op) { return op >= ScalarOp::kAdd; }

struct ScalarDef {
  ScalarOp op = ScalarOp::kConst;
  int a = -1;  // param: parameter index; comp: node; operators: first operand
  int b = -1;  // comp: axis; binary operators: second operand
  double value = 0.0;  // const
};

// A node with its dependency. The dependency's operands (dep_kinds.h: its
// kind's fields in operand order) are ranges of IrDag's operand lists: node
// operands index IrDag::nodes, scalar operands IrDag::scalars.
struct NodeDef {
  std::string name;
  bool normal = false;
  int line = 0;
  DepKind kind = DepKind::kFixed;
  int first_node = 0;  // into IrDag::node_operands
  int num_nodes = 0;
  int first_scalar = 0;  // into IrDag::scalar_operands
  int num_scalars = 0;
  int first_number = 0;  // into IrDag::numbers
  int num_numbers = 0;
};

struct IrDag {
  int num_params = 0;
  std::vector<ScalarDef> scalars;
  std::vector<NodeDef> nodes;
  std::vector<int>
      outputs;  // normal nodes (indices into nodes) in output order
  // Every node's operands, node by node.
  std::vector<int> node_operands;
  std::vector<int> scalar_operands;
  std::vector<double> numbers;

  const int* NodeOperands(const NodeDef& n) const {
    return node_operands.data() + n.first_node;
  }
  const int* ScalarOperands(const NodeDef& n) const {
    return scalar_operands.data() + n.first_scalar;
  }
  const double* Numbers(const NodeDef& n) const {
    return numbers.data() + n.first_number;
  }
};

struct ParsedIr {
  ModelDescription description;
  IrDag dag;
  std::string source;  // the .dag file the IR came from
};

// Parses and checks IR JSON (spec/ir.md). Throws std::runtime_error
// "<origin>: <field>: <reason>" for anything malformed.
ParsedIr ParseIr(const std::string& text, const std::string& origin);

// Scalars and nodes are one DAG; an item is a scalar s (id s) or a node n
// (id num_scalars + n).
template <typename F>
void ForEachOperand(const IrDag& dag, int item, F&& f) {
  const int num_scalars = static_cast<int>(dag.scalars.size());
  if (item < num_scalars) {
    const ScalarDef& s = dag.scalars[item];
    if (s.op == ScalarOp::kComp) {
      f(num_scalars + s.a);
    } else if (IsUnary(s.op)) {
      f(s.a);
    } else if (IsBinary(s.op)) {
      f(s.a);
      f(s.b);
    }
    return;
  }
  const NodeDef& n = dag.nodes[item - num_scalars];
  const int* nodes = dag.NodeOperands(n);
  for (int k = 0; k < n.num_nodes; ++k) f(num_scalars + nodes[k]);
  const int* scalars = dag.ScalarOperands(n);
  for (int k = 0; k < n.num_scalars; ++k) f(scalars[k]);
}

// Demand-driven post-order over the DAG without recursion (a model's layers can
// chain thousands of nodes): Demand(item) runs compute(id) once per pass for
// the item and everything it reads, operands first. A cycle throws
// std::runtime_error.
class Traversal {
 public:
  explicit Traversal(const IrDag& dag)
      : dag_(&dag), state_(dag.scalars.size() + dag.nodes.size(), 0) {}

  void NewPass() { epoch_ += 2; }
  bool Done(int item) const { return state_[item] == epoch_ + 1; }

  template <typename Compute>
  void Demand(int root, Compute&& compute) {
    if (Done(root)) return;
    stack_.clear();
    stack_.push_back(root);
    while (!stack_.empty()) {
      const int item = stack_.back();
      if (Done(item)) {
        stack_.pop_back();
      } else if (state_[item] == epoch_) {  // operands are done now
        compute(item);
        state_[item] = epoch_ + 1;
        stack_.pop_back();
      } else {
        state_[item] = epoch_;
        ForEachOperand(*dag_, item, [&](int operand) {
          if (Done(operand)) return;
          if (state_[operand] == epoch_) ThrowCycle(operand);
          stack_.push_back(operand);
        });
      }
    }
  }

 private:
  [[noreturn]] void ThrowCycle(int item) const;

  const IrDag* dag_;
  std::vector<std::uint64_t> state_;  // epoch_: in progress, epoch_ + 1: done
  std::uint64_t epoch_ = 2;
  std::vector<int> stack_;
};

// Values and gradients of every scalar and node, cached per evaluation. Each
// item only ever writes the gradient columns of the parameters it structurally
// depends on, so the rest stay zero from allocation and the chain rules can
// skip them.
class DagEvaluator {
 public:
  // Checks that the DAG is acyclic and finds each item's parameter columns.
  explicit DagEvaluator(const IrDag& dag);

  // Evaluates nodes (indices into IrDag::nodes) and what they read at q.
  void Evaluate(const double* q, const std::vector<int>& nodes,
                bool with_jacobian);

  // How Evaluate visits the DAG. kOnDemand (the default): each requested node
  // asks for its operands, every item computed once per evaluation (the
  // paper's cached recursion). kTopological: the order in which that visit
  // computes the items is recorded on the first evaluation of a node set and
  // replayed as a plain loop afterwards (the paper's topological sort
  // beforehand; tests/bench measures the two against each other).
  enum class Order { kOnDemand, kTopological };
  void set_order(Order order) {
    order_ = order;
    recorded_.clear();
    recorded_for_.clear();
  }

  const double* position(int node) const {
    return node_position_.data() + (3 * node);
  }
  // Row `axis` of the node's 3 x P Jacobian, P doubles.
  const double* jacobian_row(int node, int axis) const {
    return node_jacobian_.data() +
           ((3 * static_cast<size_t>(node) + axis) * num_params_);
  }
  // The parameter columns coordinate `axis` of the node structurally depends on
  // (sorted): the row's possible non-zeros.
  std::pair<const int*, int> node_columns(int node, int axis) const {
    return Columns(NodeSlot(node, axis));
  }

 private:
  void ComputeScalar(int s);
  void ComputeNode(int n);
  void FindColumns();
  void EvaluateInOrder(const std::vector<int>& nodes);

  // Column sets are kept per slot: one per scalar (slot s), one per node
  // coordinate (slot num_scalars + 3 n + axis).
  int NodeSlot(int node, int axis) const {
    return num_scalars_ + 3 * node + axis;
  }
  std::pair<const int*, int> Columns(int slot) const {
    return {columns_.data() + column_start_[slot],
            column_start_[slot + 1] - column_start_[slot]};
  }

  const IrDag& dag_;
  const int num_params_;
  const int num_scalars_;
  Traversal traversal_;
  const double* q_ = nullptr;
  bool with_jacobian_ = false;
  std::vector<int> column_start_;  // per slot, into columns_
  std::vector<int> columns_;
  std::vector<double> scalar_value_;
  std::vector<double> scalar_gradient_;  // num_scalars x P
  std::vector<double> node_position_;    // num_nodes x 3
  std::vector<double> node_jacobian_;    // num_nodes x 3 x P
  Order order_ = Order::kOnDemand;
  std::vector<int> recorded_;      // kTopological: items in computing order
  std::vector<int> recorded_for_;  // the node set recorded_ was recorded for
};

}  // namespace internal
}  // namespace dag

#endif  // DAG_SRC_IR_DAG_H_
