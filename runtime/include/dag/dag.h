// The dag runtime: one include for everything (like Eigen/Dense or
// ceres/ceres.h).
#ifndef DAG_DAG_H_
#define DAG_DAG_H_

#include "dag/camera.h"
#include "dag/ceres_model.h"
#include "dag/eval_json.h"
#include "dag/generated_model.h"
#include "dag/interpreted_model.h"
#include "dag/mesh.h"
#include "dag/model.h"
#include "dag/registry.h"
#include "dag/render.h"
#include "dag/visibility.h"

#endif  // DAG_DAG_H_
