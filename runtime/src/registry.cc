#include "dag/registry.h"

#include <stdexcept>
#include <utility>

#include "dag/interpreted_model.h"

namespace dag {

ModelRegistry& ModelRegistry::Global() {
  static ModelRegistry* registry =
      new ModelRegistry;  // never destroyed: used at exit
  return *registry;
}

void ModelRegistry::Register(const std::string& name, Factory factory) {
  if (name.empty())
    throw std::invalid_argument("model registered without a name");
  if (!factory)
    throw std::invalid_argument("model '" + name +
                                "' registered without a factory");
  if (!factories_.emplace(name, std::move(factory)).second) {
    throw std::invalid_argument("model '" + name + "' registered twice");
  }
}

bool ModelRegistry::Contains(std::string_view name) const {
  return factories_.find(name) != factories_.end();
}

std::unique_ptr<Model> ModelRegistry::Create(std::string_view name) const {
  auto it = factories_.find(name);
  if (it == factories_.end()) {
    std::string known;
    for (const auto& entry : factories_) {
      known += known.empty() ? "" : ", ";
      known += entry.first;
    }
    throw std::runtime_error(
        "unknown model '" + std::string(name) + "' (registered: " +
        (known.empty() ? "none" : known) + "; an IR file must end in .json)");
  }
  return it->second();
}

std::vector<std::string> ModelRegistry::Names() const {
  std::vector<std::string> names;
  for (const auto& entry : factories_) names.push_back(entry.first);
  return names;
}

std::unique_ptr<Model> LoadModel(const std::string& name_or_path) {
  const std::string suffix = ".json";
  if (name_or_path.size() >= suffix.size() &&
      name_or_path.compare(name_or_path.size() - suffix.size(), suffix.size(),
                           suffix) == 0) {
    return LoadIr(name_or_path);
  }
  return ModelRegistry::Global().Create(name_or_path);
}

}  // namespace dag
