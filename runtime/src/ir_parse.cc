// Reading the IR JSON of spec/ir.md. Every check names the field it failed on,
// so a malformed file gives "model.json: nodes[3].dep.p: ..." instead of a
// crash.
#include <array>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>

#include "ir_dag.h"

namespace dag {
namespace internal {
namespace {

using nlohmann::json;

const std::map<std::string, ScalarOp>& ScalarOps() {
  static const auto* ops = new std::map<std::string, ScalarOp>{
      {"const", ScalarOp::kConst}, {"param", ScalarOp::kParam},
      {"comp", ScalarOp::kComp},   {"neg", ScalarOp::kNeg},
      {"sin", ScalarOp::kSin},     {"cos", ScalarOp::kCos},
      {"tan", ScalarOp::kTan},     {"asin", ScalarOp::kAsin},
      {"acos", ScalarOp::kAcos},   {"atan", ScalarOp::kAtan},
      {"exp", ScalarOp::kExp},     {"log", ScalarOp::kLog},
      {"sqrt", ScalarOp::kSqrt},   {"abs", ScalarOp::kAbs},
      {"add", ScalarOp::kAdd},     {"sub", ScalarOp::kSub},
      {"mul", ScalarOp::kMul},     {"div", ScalarOp::kDiv},
      {"pow", ScalarOp::kPow},     {"mod", ScalarOp::kMod},
      {"min", ScalarOp::kMin},     {"max", ScalarOp::kMax},
      {"atan2", ScalarOp::kAtan2},
  };
  return *ops;
}

const KindSpec* FindKind(const std::string& name) {
  for (const KindSpec& kind : kKindSpecs) {
    if (name == kind.name) return &kind;
  }
  return nullptr;
}

class IrReader {
 public:
  explicit IrReader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void Fail(const std::string& path,
                         const std::string& message) const {
    throw std::runtime_error(origin_ + ": " + path + ": " + message);
  }

  const json& Field(const json& object, const char* key,
                    const std::string& path) const {
    if (!object.is_object()) Fail(path, "expected an object");
    auto it = object.find(key);
    if (it == object.end()) Fail(Join(path, key), "missing");
    return *it;
  }

  static std::string Join(const std::string& path, const char* key) {
    return path.empty() ? std::string(key) : path + "." + key;
  }
  static std::string At(const std::string& path, size_t i) {
    return path + "[" + std::to_string(i) + "]";
  }

  const json& Array(const json& value, const std::string& path) const {
    if (!value.is_array()) Fail(path, "expected an array");
    return value;
  }
  const json& Array(const json& value, const std::string& path,
                    size_t size) const {
    Array(value, path);
    if (value.size() != size) {
      Fail(path, "expected " + std::to_string(size) + " entries, got " +
                     std::to_string(value.size()));
    }
    return value;
  }

  double Number(const json& value, const std::string& path) const {
    if (!value.is_number()) Fail(path, "expected a number");
    const double x = value.get<double>();
    if (!std::isfinite(x)) Fail(path, "not a finite number");
    return x;
  }

  // A bound: a number or null (no bound).
  double Bound(const json& value, const std::string& path, double none) const {
    if (value.is_null()) return none;
    return Number(value, path);
  }

  std::string String(const json& value, const std::string& path) const {
    if (!value.is_string()) Fail(path, "expected a string");
    return value.get<std::string>();
  }

  // An index in [0, limit); `what` names what it indexes, for the message.
  int Index(const json& value, const std::string& path, int limit,
            const char* what) const {
    long long i = 0;
    if (value.is_number_integer()) {
      i = value.get<long long>();
    } else if (value.is_number_float() &&
               std::floor(value.get<double>()) == value.get<double>() &&
               std::fabs(value.get<double>()) < 1e15) {
      i = static_cast<long long>(value.get<double>());
    } else {
      Fail(path, std::string("expected an index of a ") + what);
    }
    if (i < 0 || i >= limit) {
      Fail(path, std::string(what) + " index " + std::to_string(i) +
                     " out of range [0, " + std::to_string(limit) + ")");
    }
    return static_cast<int>(i);
  }

 private:
  std::string origin_;
};

ParamInfo ReadParam(const IrReader& r, const json& j, const std::string& path) {
  ParamInfo p;
  p.name = r.String(r.Field(j, "name", path), IrReader::Join(path, "name"));
  if (p.name.empty())
    r.Fail(IrReader::Join(path, "name"), "empty parameter name");
  const std::string kind =
      r.String(r.Field(j, "kind", path), IrReader::Join(path, "kind"));
  try {
    p.kind = ParseParamKind(kind);
  } catch (const std::invalid_argument& e) {
    r.Fail(IrReader::Join(path, "kind"), e.what());
  }
  p.default_value =
      r.Number(r.Field(j, "default", path), IrReader::Join(path, "default"));
  if (j.contains("lo"))
    p.lower = r.Bound(j["lo"], IrReader::Join(path, "lo"), -HUGE_VAL);
  if (j.contains("hi"))
    p.upper = r.Bound(j["hi"], IrReader::Join(path, "hi"), HUGE_VAL);
  if (p.lower > p.upper) r.Fail(path, "lo is greater than hi");
  if (j.contains("description") && !j["description"].is_null()) {
    p.description =
        r.String(j["description"], IrReader::Join(path, "description"));
  }
  return p;
}

ScalarDef ReadScalar(const IrReader& r, const json& j, const std::string& path,
                     int self, int num_params, int num_nodes) {
  r.Array(j, path);
  if (j.empty()) r.Fail(path, "empty scalar");
  const std::string op_name = r.String(j[0], IrReader::At(path, 0));
  auto it = ScalarOps().find(op_name);
  if (it == ScalarOps().end())
    r.Fail(IrReader::At(path, 0), "unknown scalar form '" + op_name + "'");
  ScalarDef s;
  s.op = it->second;
  const size_t arity =
      (s.op == ScalarOp::kConst || s.op == ScalarOp::kParam || IsUnary(s.op))
          ? 1
          : 2;
  if (j.size() != arity + 1) {
    r.Fail(path, "'" + op_name + "' takes " + std::to_string(arity) +
                     " operand(s), got " + std::to_string(j.size() - 1));
  }
  switch (s.op) {
    case ScalarOp::kConst:
      s.value = r.Number(j[1], IrReader::At(path, 1));
      break;
    case ScalarOp::kParam:
      s.a = r.Index(j[1], IrReader::At(path, 1), num_params, "parameter");
      break;
    case ScalarOp::kComp:
      s.a = r.Index(j[1], IrReader::At(path, 1), num_nodes, "node");
      s.b = r.Index(j[2], IrReader::At(path, 2), 3, "axis");
      break;
    default:
      // Operands come before the scalar itself (spec/ir.md), so scalars alone
      // cannot form a cycle.
      s.a = r.Index(j[1], IrReader::At(path, 1), self, "earlier scalar");
      if (arity == 2)
        s.b = r.Index(j[2], IrReader::At(path, 2), self, "earlier scalar");
      break;
  }
  return s;
}

std::array<double, 3> ReadVec3(const IrReader& r, const json& value,
                               const std::string& path) {
  r.Array(value, path, 3);
  return {r.Number(value[0], IrReader::At(path, 0)),
          r.Number(value[1], IrReader::At(path, 1)),
          r.Number(value[2], IrReader::At(path, 2))};
}

// One field of a dependency (dep_kinds.h), appended to the node's operands.
void ReadField(const IrReader& r, const json& dep, const std::string& dp,
               const FieldSpec& field, int num_nodes, int num_scalars,
               IrDag* dag) {
  const std::string path = IrReader::Join(dp, field.name);
  if (field.optional && !dep.contains(field.name)) {
    dag->numbers.insert(dag->numbers.end(), field.size, 0.0);
    return;
  }
  const json& value = r.Field(dep, field.name, dp);
  switch (field.form) {
    case FieldForm::kNode:
      dag->node_operands.push_back(r.Index(value, path, num_nodes, "node"));
      break;
    case FieldForm::kScalar:
      dag->scalar_operands.push_back(
          r.Index(value, path, num_scalars, "scalar"));
      break;
    case FieldForm::kScalars:
      r.Array(value, path, field.size);
      for (int k = 0; k < field.size; ++k) {
        dag->scalar_operands.push_back(
            r.Index(value[k], IrReader::At(path, k), num_scalars, "scalar"));
      }
      break;
    case FieldForm::kNumbers:
      r.Array(value, path, field.size);
      for (int k = 0; k < field.size; ++k)
        dag->numbers.push_back(r.Number(value[k], IrReader::At(path, k)));
      break;
    case FieldForm::kTerms:
      r.Array(value, path);
      for (size_t i = 0; i < value.size(); ++i) {
        const std::string tp = IrReader::At(path, i);
        r.Array(value[i], tp, 2);
        dag->numbers.push_back(r.Number(value[i][0], IrReader::At(tp, 0)));
        dag->node_operands.push_back(
            r.Index(value[i][1], IrReader::At(tp, 1), num_nodes, "node"));
      }
      break;
    case FieldForm::kVectors:
      r.Array(value, path);
      for (size_t i = 0; i < value.size(); ++i) {
        const std::string vp = IrReader::At(path, i);
        r.Array(value[i], vp, 2);
        dag->scalar_operands.push_back(r.Index(
            value[i][0], IrReader::At(vp, 0), num_scalars, "scalar"));
        const std::array<double, 3> l =
            ReadVec3(r, value[i][1], IrReader::At(vp, 1));
        dag->numbers.insert(dag->numbers.end(), l.begin(), l.end());
      }
      break;
  }
}

NodeDef ReadNode(const IrReader& r, const json& j, const std::string& path,
                 int num_nodes, int num_scalars, IrDag* dag) {
  NodeDef n;
  n.name = r.String(r.Field(j, "name", path), IrReader::Join(path, "name"));
  const json& normal = r.Field(j, "normal", path);
  if (!normal.is_boolean())
    r.Fail(IrReader::Join(path, "normal"), "expected true or false");
  n.normal = normal.get<bool>();
  if (j.contains("line") && j["line"].is_number_integer())
    n.line = j["line"].get<int>();

  const std::string dp = IrReader::Join(path, "dep");
  const json& dep = r.Field(j, "dep", path);
  const std::string kind =
      r.String(r.Field(dep, "kind", dp), IrReader::Join(dp, "kind"));
  const KindSpec* spec = FindKind(kind);
  if (spec == nullptr) {
    r.Fail(IrReader::Join(dp, "kind"),
           "unknown dependency kind '" + kind + "'");
  }
  n.kind = spec->kind;
  n.first_node = static_cast<int>(dag->node_operands.size());
  n.first_scalar = static_cast<int>(dag->scalar_operands.size());
  n.first_number = static_cast<int>(dag->numbers.size());
  // Operand order: the fixed-size fields in field order, then the
  // variable-length ones.
  for (const bool variable : {false, true}) {
    for (int i = 0; i < spec->num_fields; ++i) {
      const FieldSpec& field = spec->fields[i];
      const bool is_variable = field.form == FieldForm::kTerms ||
                               field.form == FieldForm::kVectors;
      if (is_variable == variable)
        ReadField(r, dep, dp, field, num_nodes, num_scalars, dag);
    }
  }
  n.num_nodes = static_cast<int>(dag->node_operands.size()) - n.first_node;
  n.num_scalars =
      static_cast<int>(dag->scalar_operands.size()) - n.first_scalar;
  n.num_numbers = static_cast<int>(dag->numbers.size()) - n.first_number;
  return n;
}

}  // namespace

ParsedIr ParseIr(const std::string& text, const std::string& origin) {
  const IrReader r(origin);
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throw std::runtime_error(origin + ": not valid JSON: " + e.what());
  }
  if (!root.is_object()) r.Fail("(top level)", "expected an object");
  if (!root.contains("format") || !root["format"].is_string() ||
      root["format"].get<std::string>() != "dagc-ir") {
    r.Fail("format", "not a dagc IR file (expected \"format\": \"dagc-ir\")");
  }
  const json& version = r.Field(root, "version", "");
  if (!version.is_number_integer() || version.get<int>() != 1) {
    r.Fail("version", "unsupported IR version (this runtime reads version 1)");
  }

  ParsedIr ir;
  ModelDescription& d = ir.description;
  d.name = r.String(r.Field(root, "model", ""), "model");
  if (root.contains("source") && root["source"].is_string())
    ir.source = root["source"].get<std::string>();

  const json& params = r.Array(r.Field(root, "params", ""), "params");
  for (size_t i = 0; i < params.size(); ++i)
    d.params.push_back(ReadParam(r, params[i], IrReader::At("params", i)));
  {
    std::unordered_set<std::string> names;
    for (size_t i = 0; i < d.params.size(); ++i) {
      if (!names.insert(d.params[i].name).second) {
        r.Fail(IrReader::At("params", i) + ".name",
               "parameter '" + d.params[i].name + "' declared twice");
      }
    }
  }

  IrDag& dag = ir.dag;
  dag.num_params = static_cast<int>(d.params.size());
  const json& nodes = r.Array(r.Field(root, "nodes", ""), "nodes");
  const json& scalars = r.Array(r.Field(root, "scalars", ""), "scalars");
  const int num_nodes = static_cast<int>(nodes.size());
  const int num_scalars = static_cast<int>(scalars.size());
  dag.scalars.reserve(scalars.size());
  for (int i = 0; i < num_scalars; ++i) {
    dag.scalars.push_back(ReadScalar(r, scalars[i], IrReader::At("scalars", i),
                                     i, dag.num_params, num_nodes));
  }
  dag.nodes.reserve(nodes.size());
  for (int i = 0; i < num_nodes; ++i) {
    dag.nodes.push_back(ReadNode(r, nodes[i], IrReader::At("nodes", i),
                                 num_nodes, num_scalars, &dag));
  }

  const json& outputs = r.Array(r.Field(root, "outputs", ""), "outputs");
  std::vector<bool> is_output(nodes.size(), false);
  for (size_t i = 0; i < outputs.size(); ++i) {
    const std::string op = IrReader::At("outputs", i);
    const int n = r.Index(outputs[i], op, num_nodes, "node");
    if (!dag.nodes[n].normal)
      r.Fail(op, "node '" + dag.nodes[n].name +
                     "' is a ghost node, not a normal node");
    if (is_output[n])
      r.Fail(op, "node '" + dag.nodes[n].name + "' listed twice");
    is_output[n] = true;
    dag.outputs.push_back(n);
    d.node_names.push_back(dag.nodes[n].name);
  }
  for (int n = 0; n < num_nodes; ++n) {
    if (dag.nodes[n].normal && !is_output[n]) {
      r.Fail(IrReader::At("nodes", n),
             "normal node '" + dag.nodes[n].name + "' is missing from outputs");
    }
  }
  const int num_outputs = static_cast<int>(dag.outputs.size());

  if (root.contains("triangles")) {
    const json& triangles = r.Array(root["triangles"], "triangles");
    for (size_t i = 0; i < triangles.size(); ++i) {
      const std::string tp = IrReader::At("triangles", i);
      r.Array(triangles[i], tp, 3);
      Triangle t;
      for (int k = 0; k < 3; ++k)
        t[k] = r.Index(triangles[i][k], IrReader::At(tp, k), num_outputs,
                       "output");
      d.triangles.push_back(t);
    }
  }
  if (root.contains("landmarks")) {
    const json& landmarks = r.Array(root["landmarks"], "landmarks");
    for (size_t i = 0; i < landmarks.size(); ++i) {
      const std::string lp = IrReader::At("landmarks", i);
      Landmark l;
      l.name = r.String(r.Field(landmarks[i], "name", lp), lp + ".name");
      l.node = r.Index(r.Field(landmarks[i], "node", lp), lp + ".node",
                       num_outputs, "output");
      d.landmarks.push_back(std::move(l));
    }
  }
  if (root.contains("lods")) {
    const json& lods = r.Array(root["lods"], "lods");
    for (size_t i = 0; i < lods.size(); ++i) {
      const std::string lp = IrReader::At("lods", i);
      Lod lod;
      lod.name = r.String(r.Field(lods[i], "name", lp), lp + ".name");
      const json& members =
          r.Array(r.Field(lods[i], "nodes", lp), lp + ".nodes");
      for (size_t k = 0; k < members.size(); ++k) {
        lod.nodes.push_back(r.Index(members[k], IrReader::At(lp + ".nodes", k),
                                    num_outputs, "output"));
      }
      d.lods.push_back(std::move(lod));
    }
  }
  return ir;
}

}  // namespace internal
}  // namespace dag
