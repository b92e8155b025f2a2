// Internal: the IR of spec/ir.md in memory, its parser, and the evaluator of
// the interpreted DAG (nodes asking their dependencies, dependencies asking
// their parents, every value and gradient cached for one evaluation).
#ifndef DAG_SRC_IR_DAG_H_
#define DAG_SRC_IR_DAG_H_

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dag/model.h"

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

enum class DepKind : std::uint8_t {
  kFixed,
  kLinear,
  kAddVector,
  kRotate,
  kTransform,
  kAffine,
  kScale,
  kExpr,
};

// A node with its dependency. Node operands index IrDag::nodes, the other
// operands IrDag::scalars; which fields a kind uses is in spec/ir.md.
struct NodeDef {
  std::string name;
  bool normal = false;
  int line = 0;
  DepKind kind = DepKind::kFixed;
  std::array<double, 3> c{};                  // fixed, linear, add_vector
  std::vector<std::pair<double, int>> terms;  // linear, add_vector: (w, node)
  std::vector<std::pair<int, std::array<double, 3>>>
      vectors;                              // add_vector: (s, l)
  int p = -1;                               // rotate .. scale: the node moved
  int angle = -1;                           // rotate
  int s = -1;                               // scale
  std::array<int, 3> axis{{-1, -1, -1}};    // rotate
  std::array<int, 3> center{{-1, -1, -1}};  // rotate, scale
  std::array<int, 9> m{
      {-1, -1, -1, -1, -1, -1, -1, -1, -1}};  // transform R, affine M
  std::array<int, 3> t{{-1, -1, -1}};         // transform, affine
  std::array<int, 3> v{{-1, -1, -1}};         // expr
};

struct IrDag {
  int num_params = 0;
  std::vector<ScalarDef> scalars;
  std::vector<NodeDef> nodes;
  std::vector<int>
      outputs;  // normal nodes (indices into nodes) in output order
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
  for (const auto& term : n.terms) f(num_scalars + term.second);
  for (const auto& vec : n.vectors) f(vec.first);
  if (n.p >= 0) f(num_scalars + n.p);
  switch (n.kind) {
    case DepKind::kRotate:
      for (int k = 0; k < 3; ++k) f(n.axis[k]);
      f(n.angle);
      for (int k = 0; k < 3; ++k) f(n.center[k]);
      break;
    case DepKind::kTransform:
    case DepKind::kAffine:
      for (int k = 0; k < 9; ++k) f(n.m[k]);
      for (int k = 0; k < 3; ++k) f(n.t[k]);
      break;
    case DepKind::kScale:
      f(n.s);
      for (int k = 0; k < 3; ++k) f(n.center[k]);
      break;
    case DepKind::kExpr:
      for (int k = 0; k < 3; ++k) f(n.v[k]);
      break;
    default:
      break;
  }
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
