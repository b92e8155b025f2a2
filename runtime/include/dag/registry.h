// Models by name: compiled-in models register themselves, applications pick one
// at run time (`--model face`), and LoadModel also accepts an IR file
// (`--model path/to/model.json`) that the interpreted DAG loads without a
// rebuild.
#ifndef DAG_REGISTRY_H_
#define DAG_REGISTRY_H_

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dag/generated_model.h"
#include "dag/model.h"

namespace dag {

class ModelRegistry {
 public:
  using Factory = std::function<std::unique_ptr<Model>()>;

  // The process-wide registry that DAG_REGISTER_MODEL fills.
  static ModelRegistry& Global();

  // Throws std::invalid_argument when `name` is empty or already registered.
  void Register(const std::string& name, Factory factory);
  bool Contains(std::string_view name) const;
  // Throws std::runtime_error naming the registered models when `name` is
  // unknown.
  std::unique_ptr<Model> Create(std::string_view name) const;
  // Sorted.
  std::vector<std::string> Names() const;

 private:
  std::map<std::string, Factory, std::less<>> factories_;
};

// Registers GeneratedModel<T> under `name` in the global registry.
template <typename T>
void RegisterGeneratedModel(const std::string& name) {
  ModelRegistry::Global().Register(
      name, [name] { return std::make_unique<GeneratedModel<T>>(name); });
}

// A registered model for a name, or the interpreted DAG of an IR file for a
// path ending in ".json". Throws std::runtime_error with the reason otherwise.
std::unique_ptr<Model> LoadModel(const std::string& name_or_path);

namespace internal {

struct ModelRegistrar {
  ModelRegistrar(const char* name, ModelRegistry::Factory factory) {
    ModelRegistry::Global().Register(name, std::move(factory));
  }
};

}  // namespace internal
}  // namespace dag

// DAG_REGISTER_MODEL(face, dag_models::Face); at namespace scope in a .cc file
// registers the generated model under the name "face" during static
// initialisation. A static library's object that nothing references is dropped
// by the linker, so link the file into the program directly, through an OBJECT
// library (dag_add_registered_models in runtime/cmake does that), or with
// $<LINK_LIBRARY:WHOLE_ARCHIVE,...>.
#define DAG_REGISTER_MODEL(name, Type)                                     \
  static const ::dag::internal::ModelRegistrar dag_model_registrar_##name( \
      #name, [] {                                                          \
        return std::unique_ptr<::dag::Model>(                              \
            std::make_unique<::dag::GeneratedModel<Type>>(#name));         \
      })

#endif  // DAG_REGISTRY_H_
