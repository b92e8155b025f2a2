// The dag runtime: one include for everything (like Eigen/Dense or
// ceres/ceres.h). Link dag_runtime (dagc::runtime), or include the headers of
// one part and link that part alone (runtime/README.md): dag/core.h and
// dagc::core need neither Eigen, Ceres nor OpenCV.
#ifndef DAG_DAG_H_
#define DAG_DAG_H_

#include "dag/camera.h"
#include "dag/ceres_model.h"
#include "dag/core.h"
#include "dag/mesh.h"
#include "dag/render.h"
#include "dag/visibility.h"

#endif  // DAG_DAG_H_
