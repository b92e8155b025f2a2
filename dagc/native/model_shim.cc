// The C ABI of one generated model (model_abi.h), compiled by dagc.load together
// with the model's .cc into a shared library:
//   g++ -std=c++17 -shared -fPIC -fvisibility=hidden
//       -DDAGC_MODEL_HEADER='"face.h"' -DDAGC_MODEL_STRUCT=dag_models::Face
//       model_shim.cc face.cc -o face.so
// Everything but dagc_model_abi is hidden, so the libraries of several models load
// side by side.
#include <cstring>
#include <type_traits>

#include DAGC_MODEL_HEADER
#include "model_abi.h"

namespace {

using M = DAGC_MODEL_STRUCT;

// Prepared is a std::array of kPreparedSize doubles, nothing else: the caller's
// buffer of that many doubles is one.
static_assert(std::is_standard_layout<M::Prepared>::value, "Prepared layout");
static_assert(M::kPreparedSize == 0 ||
                  sizeof(M::Prepared) == sizeof(double) * M::kPreparedSize,
              "Prepared is its values only");

void Prepare(const double* q, double* prepared) {
  if constexpr (M::kPreparedSize > 0) {
    M::Prepare(q, reinterpret_cast<M::Prepared*>(prepared));
  } else {
    (void)prepared;
    M::Prepared unused;
    M::Prepare(q, &unused);
  }
}

void EvaluatePrepared(const double* prepared, const double* q,
                      double* positions, double* jacobian) {
  if constexpr (M::kPreparedSize > 0) {
    M::EvaluatePrepared(*reinterpret_cast<const M::Prepared*>(prepared), q,
                        positions, jacobian);
  } else {
    (void)prepared;
    const M::Prepared none{};
    M::EvaluatePrepared(none, q, positions, jacobian);
  }
}

const DagcModelAbi kAbi = {
    DAGC_MODEL_ABI_VERSION,
    M::kModelName,
    M::kNumParams,
    M::kNumNodes,
    M::kNumTriangles,
    M::kNumLandmarks,
    M::kNumLods,
    M::kJacobianNonZeros,
    M::kPreparedSize,
    M::kParamNames,
    M::kParamKinds,
    M::kDefaultParams,
    M::kParamLower,
    M::kParamUpper,
    M::kNodeNames,
    &M::kTriangles[0][0],
    M::kLandmarkNames,
    M::kLandmarkNodes,
    M::kLodNames,
    M::kLodSizes,
    M::kLodNodes,
    M::kJacobianRowStart,
    M::kJacobianCols,
    &M::Evaluate,
    &M::EvaluateSparse,
    &M::EvaluateLod,
    &Prepare,
    &EvaluatePrepared,
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const DagcModelAbi*
dagc_model_abi(void) {
  return &kAbi;
}
