// dag::GeneratedModel<T>: the thin adapter from a model compiled by `dagc
// compile` (a struct of static members, see design/interfaces.md) to
// dag::Model.
//
// Required members of T: kNumParams, kNumNodes, kNumTriangles, kParamNames,
// kNodeNames, kDefaultParams, kTriangles, kNumLandmarks, kLandmarkNames,
// kLandmarkNodes, Evaluate, kJacobianNonZeros, kJacobianRowStart,
// kJacobianCols, EvaluateSparse. Optional members (used when present):
// kParamKinds ("static"/"global"/"local"; without it every parameter is
// global), kParamLower / kParamUpper (+-HUGE_VAL when unbounded), kNumLods /
// kLodNames / kLodSizes / kLodNodes / EvaluateLod, kModelName, and the staged
// evaluation Prepared / Prepare / EvaluatePrepared (Model::Prepare and
// Model::EvaluatePrepared then run them; T::Prepared is held as it is, in the
// state the model makes). Arrays of a zero count are never read, so a
// generator may omit them.
#ifndef DAG_GENERATED_MODEL_H_
#define DAG_GENERATED_MODEL_H_

#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dag/model.h"

namespace dag {
namespace internal {

template <typename T, typename = void>
struct HasParamKinds : std::false_type {};
template <typename T>
struct HasParamKinds<T, std::void_t<decltype(T::kParamKinds[0])>>
    : std::true_type {};

template <typename T, typename = void>
struct HasParamBounds : std::false_type {};
template <typename T>
struct HasParamBounds<
    T, std::void_t<decltype(T::kParamLower[0]), decltype(T::kParamUpper[0])>>
    : std::true_type {};

template <typename T, typename = void>
struct HasLods : std::false_type {};
template <typename T>
struct HasLods<
    T, std::void_t<decltype(T::kNumLods),
                   decltype(T::EvaluateLod(0, nullptr, nullptr, nullptr))>>
    : std::true_type {};

template <typename T, typename = void>
struct HasModelName : std::false_type {};
template <typename T>
struct HasModelName<T, std::void_t<decltype(std::string(T::kModelName))>>
    : std::true_type {};

template <typename T, typename = void>
struct HasStagedEvaluation : std::false_type {};
template <typename T>
struct HasStagedEvaluation<
    T, std::void_t<typename T::Prepared,
                   decltype(T::Prepare(
                       static_cast<const double*>(nullptr),
                       static_cast<typename T::Prepared*>(nullptr))),
                   decltype(T::EvaluatePrepared(
                       std::declval<const typename T::Prepared&>(),
                       static_cast<const double*>(nullptr),
                       static_cast<double*>(nullptr),
                       static_cast<double*>(nullptr)))>> : std::true_type {};

// The state of a generated model with a staged evaluation: its Prepared.
template <typename T>
class GeneratedPreparedState final : public PreparedState {
 public:
  explicit GeneratedPreparedState(const Model& model) : PreparedState(model) {}
  typename T::Prepared prepared{};
};

template <typename T>
std::string GeneratedModelName(std::string name) {
  if constexpr (HasModelName<T>::value) {
    if (name.empty()) name = T::kModelName;
  }
  return name;
}

template <typename T>
ModelDescription DescribeGeneratedModel(std::string name) {
  ModelDescription d;
  d.name = GeneratedModelName<T>(std::move(name));
  if constexpr (T::kNumParams > 0) {
    for (int i = 0; i < T::kNumParams; ++i) {
      ParamInfo p;
      p.name = T::kParamNames[i];
      p.default_value = T::kDefaultParams[i];
      if constexpr (HasParamKinds<T>::value)
        p.kind = ParseParamKind(T::kParamKinds[i]);
      if constexpr (HasParamBounds<T>::value) {
        p.lower = T::kParamLower[i];
        p.upper = T::kParamUpper[i];
      }
      d.params.push_back(std::move(p));
    }
  }
  if constexpr (T::kNumNodes > 0) {
    for (int i = 0; i < T::kNumNodes; ++i)
      d.node_names.emplace_back(T::kNodeNames[i]);
  }
  if constexpr (T::kNumTriangles > 0) {
    for (int i = 0; i < T::kNumTriangles; ++i) {
      d.triangles.push_back(
          {T::kTriangles[i][0], T::kTriangles[i][1], T::kTriangles[i][2]});
    }
  }
  if constexpr (T::kNumLandmarks > 0) {
    for (int i = 0; i < T::kNumLandmarks; ++i) {
      d.landmarks.push_back({T::kLandmarkNames[i], T::kLandmarkNodes[i]});
    }
  }
  if constexpr (HasLods<T>::value) {
    if constexpr (T::kNumLods > 0) {
      for (int i = 0; i < T::kNumLods; ++i) {
        Lod lod;
        lod.name = T::kLodNames[i];
        lod.nodes.assign(T::kLodNodes[i], T::kLodNodes[i] + T::kLodSizes[i]);
        d.lods.push_back(std::move(lod));
      }
    }
  }
  return d;
}

template <typename T>
JacobianPattern GeneratedJacobianPattern() {
  JacobianPattern pattern;
  pattern.row_start.assign(3 * T::kNumNodes + 1, 0);
  if constexpr (T::kNumNodes > 0) {
    pattern.row_start.assign(T::kJacobianRowStart,
                             T::kJacobianRowStart + 3 * T::kNumNodes + 1);
  }
  if constexpr (T::kJacobianNonZeros > 0) {
    pattern.cols.assign(T::kJacobianCols,
                        T::kJacobianCols + T::kJacobianNonZeros);
  }
  return pattern;
}

}  // namespace internal

template <typename T>
class GeneratedModel final : public Model {
 public:
  // `name` is the model's name as the registry knows it (the .dag model name);
  // empty means T::kModelName when the generator provides it.
  explicit GeneratedModel(std::string name = "")
      : Model(internal::DescribeGeneratedModel<T>(std::move(name))),
        pattern_(internal::GeneratedJacobianPattern<T>()) {}

  void Evaluate(const double* q, double* positions,
                double* jacobian) const override {
    T::Evaluate(q, positions, jacobian);
  }

  void EvaluateLod(int lod, const double* q, double* positions,
                   double* jacobian) const override {
    if constexpr (internal::HasLods<T>::value) {
      if (lod >= 0 && lod < static_cast<int>(lods().size())) {
        T::EvaluateLod(lod, q, positions, jacobian);
        return;
      }
    }
    Model::EvaluateLod(lod, q, positions, jacobian);  // throws for a bad lod
  }

  const JacobianPattern& jacobian_pattern() const override { return pattern_; }

  void EvaluateSparse(const double* q, double* positions,
                      double* jacobian_values) const override {
    T::EvaluateSparse(q, positions, jacobian_values);
  }

 protected:
  // With T's staged evaluation: T::Prepare and T::EvaluatePrepared. Without,
  // the defaults of Model (the static values kept, Evaluate in full). A lod
  // keeps Model's default either way: T::EvaluateLod computes only what the
  // lod needs, less than a whole EvaluatePrepared.
  std::unique_ptr<PreparedState> MakePreparedState() const override {
    if constexpr (internal::HasStagedEvaluation<T>::value) {
      return std::make_unique<internal::GeneratedPreparedState<T>>(*this);
    } else {
      return Model::MakePreparedState();
    }
  }

  void DoPrepare(const double* q, PreparedState* state) const override {
    if constexpr (internal::HasStagedEvaluation<T>::value) {
      T::Prepare(q, &Staged(*state).prepared);
    } else {
      Model::DoPrepare(q, state);
    }
  }

  void DoEvaluatePrepared(const PreparedState& state, const double* q,
                          double* positions, double* jacobian) const override {
    if constexpr (internal::HasStagedEvaluation<T>::value) {
      T::EvaluatePrepared(Staged(state).prepared, q, positions, jacobian);
    } else {
      Model::DoEvaluatePrepared(state, q, positions, jacobian);
    }
  }

  void DoEvaluatePreparedNodes(const PreparedState& state,
                               const std::vector<int>& nodes, const double* q,
                               double* positions,
                               double* jacobian) const override {
    if constexpr (internal::HasStagedEvaluation<T>::value) {
      const typename T::Prepared& prepared = Staged(state).prepared;
      EvaluateAllAndGather(nodes, positions, jacobian,
                           [&](double* all_positions, double* all_jacobian) {
                             T::EvaluatePrepared(prepared, q, all_positions,
                                                 all_jacobian);
                           });
    } else {
      Model::DoEvaluatePreparedNodes(state, nodes, q, positions, jacobian);
    }
  }

 private:
  // Model::Prepare and EvaluatePrepared have checked that the state is this
  // model's, so it is the one MakePreparedState made.
  static internal::GeneratedPreparedState<T>& Staged(PreparedState& state) {
    return static_cast<internal::GeneratedPreparedState<T>&>(state);
  }
  static const internal::GeneratedPreparedState<T>& Staged(
      const PreparedState& state) {
    return static_cast<const internal::GeneratedPreparedState<T>&>(state);
  }

  JacobianPattern pattern_;
};

}  // namespace dag

#endif  // DAG_GENERATED_MODEL_H_
