// The JSON of `dagc eval`, computed by any dag::Model (dag-eval prints it), and
// the
// `--set name=value` settings that choose the parameters.
#ifndef DAG_EVAL_JSON_H_
#define DAG_EVAL_JSON_H_

#include <string>
#include <vector>

#include "dag/model.h"

namespace dag {

// q for the model: defaults, overridden by "name=value" settings
// ("rot[2]=0.1"). Throws std::invalid_argument for an unknown name (listing the
// parameters), a malformed setting or a value that is not a finite number.
std::vector<double> ParamsFromSettings(
    const Model& model, const std::vector<std::string>& settings);

// A double as Python's repr prints it (the shortest text that reads back as the
// same double: "0.1", "2.0", "1e-05", "-0.0"); "NaN", "Infinity", "-Infinity"
// for the non-finite values, as Python's json module writes them.
std::string FormatDouble(double x);

// A string as a JSON string literal (quotes, escapes, non-ASCII as \uXXXX).
std::string JsonString(const std::string& s);

// {"model", "params", "q", "nodes", "positions", "jacobian"} exactly as `dagc
// eval` prints it (json.dumps with indent 1, then a newline), for all normal
// nodes or, when lod >= 0, the nodes of that level of detail. *all_finite (when
// given) tells whether every position and Jacobian entry was finite.
std::string EvalJson(const Model& model, const std::vector<double>& q,
                     int lod = -1, bool* all_finite = nullptr);

}  // namespace dag

#endif  // DAG_EVAL_JSON_H_
