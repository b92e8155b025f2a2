// dag-eval: the JSON of `dagc eval`, computed in C++ by a compiled-in model of
// the registry or by the interpreted DAG of an IR file.
//   dag-eval --model NAME|FILE.json [--set name=value ...] [--lod NAME]
//            [-o FILE]
//   dag-eval --list
#include <iostream>
#include <string>
#include <vector>

#include "dag/core.h"

int main(int argc, char** argv) {
  std::string model_name, lod_name, output = "-";
  std::vector<std::string> settings;
  bool list = false;
  dag::CommandLine cli(
      "dag-eval",
      "dag-eval --model NAME|FILE.json [--set NAME=VALUE ...] [--lod NAME] "
      "[-o FILE]\n"
      "       dag-eval --list",
      "Positions and the full Jacobian of a model at its parameters, as the "
      "JSON of\n`dagc eval`, computed in C++.");
  cli.Text("--model", &model_name)
      .Help("NAME|FILE.json",
            "a model compiled in (--list), or an IR file of `dagc ir`");
  cli.Option("--set", "",
             [&](const std::string& value) {
               settings.push_back(value);
               return true;
             })
      .Help("NAME=VALUE",
            "a parameter's value (repeatable; spec/cli.md#--set)");
  cli.Text("--lod", &lod_name)
      .Help("NAME", "the nodes of this level of detail");
  cli.Text("--output", &output)
      .Alias("-o")
      .Help("FILE", "where the JSON goes (default -, standard output)");
  cli.Flag("--list", &list)
      .Help("", "print the names of the compiled-in models");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (list) {
    for (const std::string& name : dag::ModelRegistry::Global().Names()) {
      std::cout << name << "\n";
    }
    return dag::kExitOk;
  }
  if (model_name.empty()) return cli.Usage("--model is required");

  try {
    dag::OutputFile out(output);
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(model_name);
    const std::vector<double> q = dag::ParamsFromSettings(*model, settings);
    const int lod =
        lod_name.empty() ? -1 : dag::LodFromOption(*model, lod_name);
    bool finite = true;
    const std::string json = dag::EvalJson(*model, q, lod, &finite);
    if (!finite) {  // no NaN or Infinity tokens: they are not JSON
      return cli.Fail(
          "the model is not finite at these parameters (a degenerate input "
          "such as a zero quaternion?)");
    }
    out.Write(json);
    out.Commit();
  } catch (const dag::UsageError& e) {
    return cli.Refuse(e.what());
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
