// The interpreted DAG's evaluation: each scalar form and each dependency kind
// with its own chain rule (spec/ir.md), over the parameter columns it depends
// on.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>

#include "ir_dag.h"

namespace dag {
namespace internal {

void Traversal::ThrowCycle(int item) const {
  const int num_scalars = static_cast<int>(dag_->scalars.size());
  std::string what =
      item < num_scalars
          ? "scalar " + std::to_string(item)
          : "node '" + dag_->nodes[item - num_scalars].name + "'";
  throw std::runtime_error("the IR's DAG has a cycle through " + what);
}

DagEvaluator::DagEvaluator(const IrDag& dag)
    : dag_(dag),
      num_params_(dag.num_params),
      num_scalars_(static_cast<int>(dag.scalars.size())),
      traversal_(dag) {
  FindColumns();
  scalar_value_.assign(dag.scalars.size(), 0.0);
  scalar_gradient_.assign(dag.scalars.size() * num_params_, 0.0);
  node_position_.assign(3 * dag.nodes.size(), 0.0);
  node_jacobian_.assign(3 * dag.nodes.size() * num_params_, 0.0);
}

// A structural pass over every node: which parameters each scalar and node
// coordinate can depend on. It visits the whole DAG, so it also proves it
// acyclic.
void DagEvaluator::FindColumns() {
  const IrDag& dag = dag_;
  const int num_slots = num_scalars_ + 3 * static_cast<int>(dag.nodes.size());
  const size_t words = (static_cast<size_t>(num_params_) + 63) / 64;
  std::vector<std::uint64_t> bits(static_cast<size_t>(num_slots) * words, 0);
  const auto merge = [&](int into, int from) {
    std::uint64_t* a = bits.data() + (into * words);
    const std::uint64_t* b = bits.data() + (from * words);
    for (size_t w = 0; w < words; ++w) a[w] |= b[w];
  };
  const auto is_zero = [&](int scalar) {
    return dag.scalars[scalar].op == ScalarOp::kConst &&
           dag.scalars[scalar].value == 0.0;
  };
  traversal_.NewPass();
  for (int n = 0; n < static_cast<int>(dag.nodes.size()); ++n) {
    traversal_.Demand(num_scalars_ + n, [&](int item) {
      if (item < num_scalars_) {
        const ScalarDef& def = dag.scalars[item];
        if (def.op == ScalarOp::kParam) {
          bits[item * words + def.a / 64] |= std::uint64_t{1} << (def.a % 64);
        } else if (def.op == ScalarOp::kComp) {
          merge(item, NodeSlot(def.a, def.b));
        } else {
          ForEachOperand(dag, item, [&](int operand) { merge(item, operand); });
        }
        return;
      }
      const int node = item - num_scalars_;
      const NodeDef& def = dag.nodes[node];
      const int* nodes = dag.NodeOperands(def);
      const int* sc = dag.ScalarOperands(def);
      const double* numbers = dag.Numbers(def);
      for (int a = 0; a < 3; ++a) {
        const int slot = NodeSlot(node, a);
        switch (def.kind) {
          case DepKind::kFixed:
            break;
          case DepKind::kLinear:
          case DepKind::kAddVector: {
            // Operands: the terms' nodes; numbers c, the terms' weights, then
            // the vectors' directions.
            const int num_terms = def.num_nodes;
            for (int k = 0; k < num_terms; ++k)
              merge(slot, NodeSlot(nodes[k], a));
            const double* l = numbers + 3 + num_terms;
            for (int k = 0; k < def.num_scalars; ++k) {
              if (l[3 * k + a] != 0.0) merge(slot, sc[k]);
            }
            break;
          }
          case DepKind::kTransform:
          case DepKind::kAffine: {
            // Row a of M p + t.
            static_assert(TransformOperands::kR == AffineOperands::kM &&
                              TransformOperands::kT == AffineOperands::kT,
                          "transform and affine share their layout");
            const int* m = sc + TransformOperands::kR;
            for (int b = 0; b < 3; ++b) {
              merge(slot, m[3 * a + b]);
              if (!is_zero(m[3 * a + b]))
                merge(slot, NodeSlot(nodes[TransformOperands::kP], b));
            }
            merge(slot, sc[TransformOperands::kT + a]);
            break;
          }
          case DepKind::kScale:
            merge(slot, sc[ScaleOperands::kS]);
            merge(slot, sc[ScaleOperands::kCenter + a]);
            merge(slot, NodeSlot(nodes[ScaleOperands::kP], a));
            break;
          case DepKind::kExpr:
            merge(slot, sc[ExprOperands::kV + a]);
            break;
          case DepKind::kRotate:
            // Every coordinate mixes all of them (ComputeNode relies on the
            // three sets being equal).
            for (int b = 0; b < 3; ++b) {
              merge(slot, NodeSlot(nodes[RotateOperands::kP], b));
              merge(slot, sc[RotateOperands::kAxis + b]);
              merge(slot, sc[RotateOperands::kCenter + b]);
            }
            merge(slot, sc[RotateOperands::kAngle]);
            break;
        }
      }
    });
  }
  column_start_.assign(num_slots + 1, 0);
  for (int slot = 0; slot < num_slots; ++slot) {
    for (int j = 0; j < num_params_; ++j) {
      if (bits[slot * words + j / 64] >> (j % 64) & 1) columns_.push_back(j);
    }
    column_start_[slot + 1] = static_cast<int>(columns_.size());
  }
}

void DagEvaluator::Evaluate(const double* q, const std::vector<int>& nodes,
                            bool with_jacobian) {
  q_ = q;
  with_jacobian_ = with_jacobian;
  if (order_ == Order::kTopological) return EvaluateInOrder(nodes);
  traversal_.NewPass();
  for (int n : nodes) {
    traversal_.Demand(num_scalars_ + n, [this](int item) {
      if (item < num_scalars_) {
        ComputeScalar(item);
      } else {
        ComputeNode(item - num_scalars_);
      }
    });
  }
}

void DagEvaluator::ComputeScalar(int s) {
  const ScalarDef& def = dag_.scalars[s];
  const double a =
      def.a >= 0 && def.op != ScalarOp::kParam && def.op != ScalarOp::kComp
          ? scalar_value_[def.a]
          : 0.0;
  const double b =
      def.b >= 0 && def.op != ScalarOp::kComp ? scalar_value_[def.b] : 0.0;
  // value = f(a, b); gradient = da * grad(a) + db * grad(b).
  double value = 0.0;
  double da = 0.0;
  double db = 0.0;
  switch (def.op) {
    case ScalarOp::kConst:
      value = def.value;
      break;
    case ScalarOp::kParam:
      value = q_[def.a];
      break;
    case ScalarOp::kComp:
      value = node_position_[3 * def.a + def.b];
      break;
    case ScalarOp::kNeg:
      value = -a;
      da = -1.0;
      break;
    case ScalarOp::kSin:
      value = std::sin(a);
      da = std::cos(a);
      break;
    case ScalarOp::kCos:
      value = std::cos(a);
      da = -std::sin(a);
      break;
    case ScalarOp::kTan:
      value = std::tan(a);
      da = 1.0 + value * value;
      break;
    case ScalarOp::kAsin:
      value = std::asin(a);
      da = 1.0 / std::sqrt(1.0 - a * a);
      break;
    case ScalarOp::kAcos:
      value = std::acos(a);
      da = -1.0 / std::sqrt(1.0 - a * a);
      break;
    case ScalarOp::kAtan:
      value = std::atan(a);
      da = 1.0 / (1.0 + a * a);
      break;
    case ScalarOp::kExp:
      value = std::exp(a);
      da = value;
      break;
    case ScalarOp::kLog:
      value = std::log(a);
      da = 1.0 / a;
      break;
    case ScalarOp::kSqrt:
      value = std::sqrt(a);
      da = 0.5 / value;
      break;
    case ScalarOp::kAbs:
      value = std::fabs(a);
      da = a > 0 ? 1.0 : (a < 0 ? -1.0 : 0.0);
      break;
    case ScalarOp::kAdd:
      value = a + b;
      da = 1.0;
      db = 1.0;
      break;
    case ScalarOp::kSub:
      value = a - b;
      da = 1.0;
      db = -1.0;
      break;
    case ScalarOp::kMul:
      value = a * b;
      da = b;
      db = a;
      break;
    case ScalarOp::kDiv:
      value = a / b;
      da = 1.0 / b;
      db = -value / b;
      break;
    case ScalarOp::kPow:
      value = std::pow(a, b);
      // d/da b a^(b-1) (zero for a constant exponent 0); d/db a^b ln a, taken
      // as zero where ln a is undefined (the exponent then must be constant).
      da = b == 0.0 ? 0.0 : b * std::pow(a, b - 1.0);
      db = a > 0.0 ? value * std::log(a) : 0.0;
      break;
    case ScalarOp::kMod:
      value = std::fmod(a, b);
      da = 1.0;
      db = -std::trunc(a / b);
      break;
    case ScalarOp::kMin:
      value = a <= b ? a : b;
      (a <= b ? da : db) = 1.0;
      break;
    case ScalarOp::kMax:
      value = a >= b ? a : b;
      (a >= b ? da : db) = 1.0;
      break;
    case ScalarOp::kAtan2: {
      value = std::atan2(a, b);
      const double r2 = a * a + b * b;
      if (r2 > 0.0) {
        da = b / r2;
        db = -a / r2;
      }
      break;
    }
  }
  scalar_value_[s] = value;
  if (!with_jacobian_) return;

  const auto [cols, count] = Columns(s);
  double* g = scalar_gradient_.data() + (static_cast<size_t>(s) * num_params_);
  switch (def.op) {
    case ScalarOp::kConst:
      break;
    case ScalarOp::kParam:
      g[def.a] = 1.0;
      break;
    case ScalarOp::kComp: {
      const double* row = jacobian_row(def.a, def.b);
      for (int k = 0; k < count; ++k) g[cols[k]] = row[cols[k]];
      break;
    }
    default: {
      const double* ga =
          scalar_gradient_.data() + (static_cast<size_t>(def.a) * num_params_);
      if (IsBinary(def.op)) {
        const double* gb = scalar_gradient_.data() +
                           (static_cast<size_t>(def.b) * num_params_);
        for (int k = 0; k < count; ++k) {
          const int j = cols[k];
          // A zero factor times a zero gradient stays zero even when the factor
          // is infinite (e.g. pow's exponent branch at a = 0).
          g[j] = (ga[j] != 0.0 ? da * ga[j] : 0.0) +
                 (gb[j] != 0.0 ? db * gb[j] : 0.0);
        }
      } else {
        for (int k = 0; k < count; ++k) {
          const int j = cols[k];
          g[j] = ga[j] != 0.0 ? da * ga[j] : 0.0;
        }
      }
      break;
    }
  }
}

namespace {

inline void Cross(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

inline double Dot(const double* a, const double* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

}  // namespace

void DagEvaluator::ComputeNode(int n) {
  const NodeDef& node = dag_.nodes[n];
  // Each coordinate's structural columns.
  const int* axis_cols[3];
  int axis_count[3];
  for (int a = 0; a < 3; ++a) {
    std::tie(axis_cols[a], axis_count[a]) = Columns(NodeSlot(n, a));
  }
  const size_t P = static_cast<size_t>(num_params_);
  double* pos = node_position_.data() + (3 * n);
  double* jac = node_jacobian_.data() + (3 * n * P);  // rows x, y, z
  const bool jacobian = with_jacobian_;
  // The operands in operand order (dep_kinds.h).
  const int* nodes = dag_.NodeOperands(node);
  const int* sc = dag_.ScalarOperands(node);
  const double* numbers = dag_.Numbers(node);
  const auto value = [this, sc](int k) { return scalar_value_[sc[k]]; };
  const auto grad = [this, sc, P](int k) {
    return scalar_gradient_.data() + (sc[k] * P);
  };

  switch (node.kind) {
    case DepKind::kFixed:
      for (int a = 0; a < 3; ++a) pos[a] = numbers[FixedOperands::kC + a];
      break;

    case DepKind::kLinear:
    case DepKind::kAddVector: {
      // sum w p + c + sum s l; numbers: c, the weights, the directions l.
      static_assert(LinearOperands::kC == AddVectorOperands::kC,
                    "linear and add_vector share their layout");
      const int num_terms = node.num_nodes;
      const double* c = numbers + LinearOperands::kC;
      const double* weights = numbers + 3;
      const double* l = weights + num_terms;
      for (int a = 0; a < 3; ++a) pos[a] = c[a];
      if (jacobian) {
        for (int a = 0; a < 3; ++a) {
          for (int k = 0; k < axis_count[a]; ++k)
            jac[a * P + axis_cols[a][k]] = 0.0;
        }
      }
      for (int t = 0; t < num_terms; ++t) {
        const double w = weights[t];
        const double* p = position(nodes[t]);
        for (int a = 0; a < 3; ++a) pos[a] += w * p[a];
        if (!jacobian) continue;
        for (int a = 0; a < 3; ++a) {
          const double* src = jacobian_row(nodes[t], a);
          double* dst = jac + a * P;
          const int* cols = axis_cols[a];
          for (int k = 0; k < axis_count[a]; ++k)
            dst[cols[k]] += w * src[cols[k]];
        }
      }
      for (int v = 0; v < node.num_scalars; ++v) {
        const double sv = value(v);
        const double* lv = l + 3 * v;
        for (int a = 0; a < 3; ++a) pos[a] += sv * lv[a];
        if (!jacobian) continue;
        const double* gs = grad(v);
        for (int a = 0; a < 3; ++a) {
          if (lv[a] == 0.0) continue;
          double* dst = jac + a * P;
          const int* cols = axis_cols[a];
          for (int k = 0; k < axis_count[a]; ++k)
            dst[cols[k]] += lv[a] * gs[cols[k]];
        }
      }
      break;
    }

    case DepKind::kRotate: {
      // r = c + v cos(t) + (k x v) sin(t) + k (k . v)(1 - cos(t)), v = p - c,
      // k = axis / |axis|.
      using R = RotateOperands;
      const int moved = nodes[R::kP];
      const double* p = position(moved);
      const double axis[3] = {value(R::kAxis), value(R::kAxis + 1),
                              value(R::kAxis + 2)};
      const double c[3] = {value(R::kCenter), value(R::kCenter + 1),
                           value(R::kCenter + 2)};
      const double angle = value(R::kAngle);
      const double norm = std::sqrt(Dot(axis, axis));
      const double v[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
      if (norm == 0.0) {
        // A zero axis is a singular input (spec/ir.md): the rotation is
        // undefined, the node's position and Jacobian are NaN.
        for (int a = 0; a < 3; ++a) pos[a] = std::nan("");
        if (jacobian) {
          for (int a = 0; a < 3; ++a) {
            for (int j = 0; j < axis_count[a]; ++j)
              jac[a * P + axis_cols[a][j]] = std::nan("");
          }
        }
        break;
      }
      const double k[3] = {axis[0] / norm, axis[1] / norm, axis[2] / norm};
      const double cs = std::cos(angle);
      const double sn = std::sin(angle);
      double kxv[3];
      Cross(k, v, kxv);
      const double kv = Dot(k, v);
      for (int a = 0; a < 3; ++a) {
        pos[a] = c[a] + v[a] * cs + kxv[a] * sn + k[a] * kv * (1.0 - cs);
      }
      if (!jacobian) break;
      const double* gaxis[3] = {grad(R::kAxis), grad(R::kAxis + 1),
                                grad(R::kAxis + 2)};
      const double* gc[3] = {grad(R::kCenter), grad(R::kCenter + 1),
                             grad(R::kCenter + 2)};
      const double* gangle = grad(R::kAngle);
      const double* jp[3] = {jacobian_row(moved, 0), jacobian_row(moved, 1),
                             jacobian_row(moved, 2)};
      // The three coordinates share one column set (FindColumns).
      for (int idx = 0; idx < axis_count[0]; ++idx) {
        const int j = axis_cols[0][idx];
        const double daxis[3] = {gaxis[0][j], gaxis[1][j], gaxis[2][j]};
        const double dc[3] = {gc[0][j], gc[1][j], gc[2][j]};
        const double dangle = gangle[j];
        const double dv[3] = {jp[0][j] - dc[0], jp[1][j] - dc[1],
                              jp[2][j] - dc[2]};
        // dk = (I - k k^T) daxis / |axis|
        const double kda = Dot(k, daxis);
        const double dk[3] = {(daxis[0] - k[0] * kda) / norm,
                              (daxis[1] - k[1] * kda) / norm,
                              (daxis[2] - k[2] * kda) / norm};
        double dkxv[3];
        double kxdv[3];
        Cross(dk, v, dkxv);
        Cross(k, dv, kxdv);
        const double dkv = Dot(dk, v) + Dot(k, dv);
        for (int a = 0; a < 3; ++a) {
          jac[a * P + j] = dc[a] + dv[a] * cs - v[a] * sn * dangle +
                           (dkxv[a] + kxdv[a]) * sn + kxv[a] * cs * dangle +
                           (dk[a] * kv + k[a] * dkv) * (1.0 - cs) +
                           k[a] * kv * sn * dangle;
        }
      }
      break;
    }

    case DepKind::kTransform:
    case DepKind::kAffine: {
      // r = M p + t
      using T = TransformOperands;  // the same layout as AffineOperands
      const int moved = nodes[T::kP];
      const double* p = position(moved);
      double m[9];
      for (int e = 0; e < 9; ++e) m[e] = value(T::kR + e);
      for (int a = 0; a < 3; ++a) {
        pos[a] = m[3 * a] * p[0] + m[3 * a + 1] * p[1] + m[3 * a + 2] * p[2] +
                 value(T::kT + a);
      }
      if (!jacobian) break;
      const double* jp[3] = {jacobian_row(moved, 0), jacobian_row(moved, 1),
                             jacobian_row(moved, 2)};
      const double* gm[9];
      for (int e = 0; e < 9; ++e) gm[e] = grad(T::kR + e);
      for (int a = 0; a < 3; ++a) {
        const double* gt = grad(T::kT + a);
        double* dst = jac + a * P;
        for (int idx = 0; idx < axis_count[a]; ++idx) {
          const int j = axis_cols[a][idx];
          double d = gt[j];
          for (int b = 0; b < 3; ++b)
            d += gm[3 * a + b][j] * p[b] + m[3 * a + b] * jp[b][j];
          dst[j] = d;
        }
      }
      break;
    }

    case DepKind::kScale: {
      // r = c + s (p - c)
      using S = ScaleOperands;
      const int moved = nodes[S::kP];
      const double* p = position(moved);
      const double s = value(S::kS);
      double c[3];
      for (int a = 0; a < 3; ++a) {
        c[a] = value(S::kCenter + a);
        pos[a] = c[a] + s * (p[a] - c[a]);
      }
      if (!jacobian) break;
      const double* gs = grad(S::kS);
      for (int a = 0; a < 3; ++a) {
        const double* gc = grad(S::kCenter + a);
        const double* jp = jacobian_row(moved, a);
        double* dst = jac + a * P;
        for (int idx = 0; idx < axis_count[a]; ++idx) {
          const int j = axis_cols[a][idx];
          dst[j] = gc[j] + gs[j] * (p[a] - c[a]) + s * (jp[j] - gc[j]);
        }
      }
      break;
    }

    case DepKind::kExpr:
      for (int a = 0; a < 3; ++a) {
        pos[a] = value(ExprOperands::kV + a);
        if (!jacobian) continue;
        const double* gv = grad(ExprOperands::kV + a);
        double* dst = jac + a * P;
        const int* cols = axis_cols[a];
        for (int idx = 0; idx < axis_count[a]; ++idx)
          dst[cols[idx]] = gv[cols[idx]];
      }
      break;
  }
}

void DagEvaluator::EvaluateInOrder(const std::vector<int>& nodes) {
  if (recorded_.empty() || recorded_for_ != nodes) {
    recorded_.clear();
    traversal_.NewPass();
    for (int n : nodes) {
      traversal_.Demand(num_scalars_ + n,
                        [this](int item) { recorded_.push_back(item); });
    }
    recorded_for_ = nodes;
  }
  for (int item : recorded_) {
    if (item < num_scalars_) {
      ComputeScalar(item);
    } else {
      ComputeNode(item - num_scalars_);
    }
  }
}

}  // namespace internal
}  // namespace dag
