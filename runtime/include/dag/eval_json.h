// The JSON of `dagc eval`, computed by any dag::Model (dag-eval prints it), and
// the
// `--set name=value` settings that choose the parameters.
#ifndef DAG_EVAL_JSON_H_
#define DAG_EVAL_JSON_H_

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "dag/model.h"

namespace dag {

// A command-line value that does not fit the model (a `--set` that cannot be
// applied, an unknown `--lod`): a usage error, for which the programs exit 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// q for the model: defaults, overridden by "NAME=VALUE" settings in order
// ("width=2", "rot[2]=0.1", "raw=100" for every element of an array), the
// language of spec/cli.md#--set, the same as dagc's (dagc/settings.py): the
// same results and messages. Throws UsageError for a malformed setting, an
// unknown name ("did you mean"), a value that is not a finite decimal number
// (dag/number.h) or one outside the parameter's declared bounds.
std::vector<double> ParamsFromSettings(
    const Model& model, const std::vector<std::string>& settings);

// The model of `--model NAME|FILE.json`, as LoadModel loads it, except that a
// name no model is registered under is a UsageError with the nearest
// registered name ("did you mean") or the registered ones. An IR file that
// cannot be read throws as LoadModel does (std::runtime_error).
std::unique_ptr<Model> ModelFromOption(const std::string& name_or_path);

// The index of the lod `name` for `--lod NAME`; throws UsageError (with "did
// you mean", or the model's lods) when the model has none of that name. The
// same message as dagc's.
int LodFromOption(const Model& model, const std::string& name);

namespace internal {

// Optimal string alignment distance (insert, delete, substitute, swap
// neighbours: 1 each), and the nearest candidate within a third of the name's
// length (at least 1; the first of equals), "" when none is near enough.
int EditDistance(std::string_view a, std::string_view b);
std::string Closest(std::string_view name,
                    const std::vector<std::string>& candidates);

}  // namespace internal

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
