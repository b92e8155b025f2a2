// dag-eval: the JSON of `dagc eval`, computed in C++ by a compiled-in model of
// the registry or by the interpreted DAG of an IR file.
//   dag-eval --model NAME|FILE.json [--set name=value ...] [--lod NAME]
//   dag-eval --list
#include <algorithm>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "dag/core.h"

namespace {

constexpr char kUsage[] =
    "usage: dag-eval --model NAME|FILE.json [--set name=value ...] "
    "[--lod NAME]\n"
    "       dag-eval --list    (the registered models)\n";

// A usage mistake: one line on standard error, exit status 2 (spec/cli.md).
int Usage(const std::string& message) {
  std::cerr << "dag-eval: " << message
            << " (dag-eval --help shows the usage)\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_name;
  std::string lod_name;
  std::vector<std::string> settings;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    static const std::vector<std::string> kWithValue = {"--model", "--set",
                                                        "--lod"};
    if (!has_value && std::find(kWithValue.begin(), kWithValue.end(), arg) !=
                          kWithValue.end()) {
      return Usage(arg + " needs a value");
    }
    if (arg == "--model" && has_value) {
      model_name = argv[++i];
    } else if (arg == "--set" && has_value) {
      settings.emplace_back(argv[++i]);
    } else if (arg == "--lod" && has_value) {
      lod_name = argv[++i];
    } else if (arg == "--list") {
      for (const std::string& name : dag::ModelRegistry::Global().Names()) {
        std::cout << name << "\n";
      }
      return 0;
    } else if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (model_name.empty()) return Usage("--model is required");

  try {
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(model_name);
    const std::vector<double> q = dag::ParamsFromSettings(*model, settings);
    const int lod =
        lod_name.empty() ? -1 : dag::LodFromOption(*model, lod_name);
    bool finite = true;
    const std::string json = dag::EvalJson(*model, q, lod, &finite);
    if (!finite) {  // no NaN or Infinity tokens: they are not JSON
      std::cerr << "dag-eval: the model is not finite at these parameters "
                   "(a degenerate input such as a zero quaternion?)\n";
      return 1;
    }
    std::cout << json;
  } catch (const dag::UsageError& e) {
    std::cerr << "dag-eval: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dag-eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
