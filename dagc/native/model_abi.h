// The C ABI between one compiled model and dagc's Python package: model_shim.cc,
// built with the model's generated .cc into a shared library by dagc.load, exports
// dagc_model_abi(); the package's native part (python/native.cc) opens the library
// and reads the model's tables and evaluation functions from this struct. Plain C
// types only, so the library and the native part need not share a C++ ABI.
#ifndef DAGC_NATIVE_MODEL_ABI_H_
#define DAGC_NATIVE_MODEL_ABI_H_

#ifdef __cplusplus
extern "C" {
#endif

// Raised whenever the struct's layout or meaning changes: a library built for
// another version is refused (and dagc.load rebuilds it: this file is part of the
// cache key).
#define DAGC_MODEL_ABI_VERSION 1

typedef struct DagcModelAbi {
  int abi_version;  // DAGC_MODEL_ABI_VERSION
  const char* name;
  int num_params, num_nodes, num_triangles, num_landmarks, num_lods;
  int jacobian_nonzeros;
  int prepared_size;  // doubles of the staged evaluation's prepared values

  // The generated struct's tables (spec/generated-api.md); a table of count 0
  // is not read.
  const char* const* param_names;
  const char* const* param_kinds;  // "static", "global", "local"
  const double* default_params;
  const double* param_lower;  // -HUGE_VAL: unbounded
  const double* param_upper;
  const char* const* node_names;
  const int* triangles;  // 3 * num_triangles node indices
  const char* const* landmark_names;
  const int* landmark_nodes;
  const char* const* lod_names;
  const int* lod_sizes;
  const int* const* lod_nodes;
  const int* jacobian_row_start;  // 3 * num_nodes + 1
  const int* jacobian_cols;       // jacobian_nonzeros

  // The generated functions; `prepared` is prepared_size doubles.
  void (*evaluate)(const double* q, double* positions, double* jacobian);
  void (*evaluate_sparse)(const double* q, double* positions,
                          double* jacobian_values);
  void (*evaluate_lod)(int lod, const double* q, double* positions,
                       double* jacobian);
  void (*prepare)(const double* q, double* prepared);
  void (*evaluate_prepared)(const double* prepared, const double* q,
                            double* positions, double* jacobian);
} DagcModelAbi;

// The one symbol the library exports.
typedef const DagcModelAbi* (*DagcModelAbiFunction)(void);
#define DAGC_MODEL_ABI_SYMBOL "dagc_model_abi"

#ifdef __cplusplus
}  // extern "C"
#endif

#endif  // DAGC_NATIVE_MODEL_ABI_H_
