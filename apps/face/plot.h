// --plot: every parameter of a track over time, lost frames shaded.
#ifndef DAG_APPS_FACE_PLOT_H_
#define DAG_APPS_FACE_PLOT_H_

#include <opencv2/core.hpp>
#include <vector>

#include "dag/model.h"
#include "scene.h"

namespace dag::face {

// One panel per parameter of the model (its declared range when it has one,
// else the range of the values), frames along x, lost frames shaded grey.
cv::Mat PlotParams(const Model& model, const std::vector<FrameRecord>& records);

}  // namespace dag::face

#endif  // DAG_APPS_FACE_PLOT_H_
