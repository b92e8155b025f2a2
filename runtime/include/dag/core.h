// The runtime's core (target dag_core, dagc::core): the model interface, the
// registry, the interpreted DAG and the JSON of `dagc eval`, in standard C++17
// with nothing else to link. dag/dag.h adds the camera, the Ceres cost
// functions, the renderer and visibility.
#ifndef DAG_CORE_H_
#define DAG_CORE_H_

#include "dag/command_line.h"
#include "dag/eval_json.h"
#include "dag/generated_model.h"
#include "dag/interpreted_model.h"
#include "dag/model.h"
#include "dag/number.h"
#include "dag/output_file.h"
#include "dag/registry.h"

#endif  // DAG_CORE_H_
