// dagc._native: the native part of the Python package (spec/python.md).
//
// One class, Model, over any dag::Model: a compiled model opened from the shared
// library dagc.load builds (its C ABI: dagc/native/model_abi.h, adapted here as
// AbiModel), or the runtime's interpreted DAG read from IR JSON. Arguments are
// checked here, where it is cheap (shapes, dtypes, finite parameters); the
// messages of the rare failures are written by the Python side (dagc/pymodel.py,
// whose helpers this module is given once), so that the common call costs a
// few hundred nanoseconds beyond the model's own evaluation. Evaluation runs
// with the GIL released; a batch is split over threads.
#include <dlfcn.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "dag/interpreted_model.h"
#include "dag/model.h"
#include "model_abi.h"

namespace nb = nanobind;

namespace {

// ---------------------------------------------------------------------------
// A compiled model's library as a dag::Model.

class AbiPreparedState final : public dag::PreparedState {
 public:
  AbiPreparedState(const dag::Model& model, int size)
      : dag::PreparedState(model), values(std::max(size, 1), 0.0) {}
  std::vector<double> values;
};

dag::ModelDescription DescribeAbi(const DagcModelAbi& abi,
                                  const std::vector<std::string>& descriptions) {
  dag::ModelDescription d;
  d.name = abi.name;
  for (int i = 0; i < abi.num_params; ++i) {
    dag::ParamInfo p;
    p.name = abi.param_names[i];
    p.kind = dag::ParseParamKind(abi.param_kinds[i]);
    p.default_value = abi.default_params[i];
    p.lower = abi.param_lower[i];
    p.upper = abi.param_upper[i];
    if (i < static_cast<int>(descriptions.size())) p.description = descriptions[i];
    d.params.push_back(std::move(p));
  }
  for (int i = 0; i < abi.num_nodes; ++i) d.node_names.emplace_back(abi.node_names[i]);
  for (int i = 0; i < abi.num_triangles; ++i) {
    d.triangles.push_back({abi.triangles[3 * i], abi.triangles[3 * i + 1],
                           abi.triangles[3 * i + 2]});
  }
  for (int i = 0; i < abi.num_landmarks; ++i) {
    d.landmarks.push_back({abi.landmark_names[i], abi.landmark_nodes[i]});
  }
  for (int i = 0; i < abi.num_lods; ++i) {
    dag::Lod lod;
    lod.name = abi.lod_names[i];
    lod.nodes.assign(abi.lod_nodes[i], abi.lod_nodes[i] + abi.lod_sizes[i]);
    d.lods.push_back(std::move(lod));
  }
  return d;
}

class AbiModel final : public dag::Model {
 public:
  AbiModel(const DagcModelAbi* abi, const std::vector<std::string>& descriptions)
      : dag::Model(DescribeAbi(*abi, descriptions)), abi_(abi) {
    pattern_.row_start.assign(abi->jacobian_row_start,
                              abi->jacobian_row_start + 3 * abi->num_nodes + 1);
    pattern_.cols.assign(abi->jacobian_cols,
                         abi->jacobian_cols + abi->jacobian_nonzeros);
  }

  void Evaluate(const double* q, double* positions,
                double* jacobian) const override {
    abi_->evaluate(q, positions, jacobian);
  }
  void EvaluateLod(int lod, const double* q, double* positions,
                   double* jacobian) const override {
    if (lod < 0 || lod >= abi_->num_lods) {
      dag::Model::EvaluateLod(lod, q, positions, jacobian);  // throws
      return;
    }
    abi_->evaluate_lod(lod, q, positions, jacobian);
  }
  const dag::JacobianPattern& jacobian_pattern() const override { return pattern_; }
  void EvaluateSparse(const double* q, double* positions,
                      double* jacobian_values) const override {
    abi_->evaluate_sparse(q, positions, jacobian_values);
  }

 protected:
  std::unique_ptr<dag::PreparedState> MakePreparedState() const override {
    return std::make_unique<AbiPreparedState>(*this, abi_->prepared_size);
  }
  void DoPrepare(const double* q, dag::PreparedState* state) const override {
    abi_->prepare(q, static_cast<AbiPreparedState*>(state)->values.data());
  }
  void DoEvaluatePrepared(const dag::PreparedState& state, const double* q,
                          double* positions, double* jacobian) const override {
    abi_->evaluate_prepared(
        static_cast<const AbiPreparedState&>(state).values.data(), q, positions,
        jacobian);
  }

 private:
  const DagcModelAbi* abi_;
  dag::JacobianPattern pattern_;
};

// The library stays open for the life of the process: its code is cheap to keep,
// and nothing that may still point into it (a model, a state) outlives it then.
const DagcModelAbi* OpenLibrary(const std::string& path) {
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    throw std::runtime_error("cannot open the model's library " + path + ": " +
                             dlerror());
  }
  auto fn = reinterpret_cast<DagcModelAbiFunction>(
      dlsym(handle, DAGC_MODEL_ABI_SYMBOL));
  if (fn == nullptr) {
    throw std::runtime_error(path + " has no " DAGC_MODEL_ABI_SYMBOL);
  }
  const DagcModelAbi* abi = fn();
  if (abi->abi_version != DAGC_MODEL_ABI_VERSION) {
    throw std::runtime_error(path + ": model ABI version " +
                             std::to_string(abi->abi_version) + ", expected " +
                             std::to_string(DAGC_MODEL_ABI_VERSION));
  }
  return abi;
}

// ---------------------------------------------------------------------------
// Arguments.

// An array argument through the buffer protocol: numpy's export costs about a
// tenth of a DLPack import, and the call is made for every argument.
class Buffer {
 public:
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() { Release(); }

  // A C-contiguous float64 array (writable when asked); false, with no Python
  // error set, for anything else.
  bool Get(nb::handle obj, bool writable) {
    Release();
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj.ptr(), &view_, flags) != 0) {
      PyErr_Clear();
      return false;
    }
    held_ = true;
    const char* f = view_.format;
    if (f != nullptr && (*f == '<' || *f == '=' || *f == '@')) ++f;
    if (f == nullptr || f[0] != 'd' || f[1] != '\0' || view_.itemsize != 8) {
      Release();
      return false;
    }
    return true;
  }

  size_t ndim() const { return static_cast<size_t>(view_.ndim); }
  size_t shape(size_t i) const { return static_cast<size_t>(view_.shape[i]); }
  double* data() const { return static_cast<double*>(view_.buf); }

 private:
  void Release() {
    if (held_) PyBuffer_Release(&view_);
    held_ = false;
  }
  Py_buffer view_{};
  bool held_ = false;
};

// The Python side's helpers (dagc/pymodel.py): as_params(obj, what) converts
// array-likes of real numbers or raises ValueError; explain_out(what, obj, shape)
// raises the ValueError that says what is wrong with an output array; empty(shape)
// is numpy.empty. Set once at import; kept for the life of the process.
nb::handle g_as_params;
nb::handle g_explain_out;
nb::handle g_empty;

void SetHelpers(nb::object as_params, nb::object explain_out, nb::object empty) {
  g_as_params = as_params.release();
  g_explain_out = explain_out.release();
  g_empty = empty.release();
}

[[noreturn]] void Fail(const std::string& message) { throw nb::value_error(message.c_str()); }

// q as a float64 buffer; `keep` holds a converted copy alive.
void Params(nb::handle obj, const char* what, Buffer* buffer, nb::object* keep) {
  if (buffer->Get(obj, false)) return;
  *keep = g_as_params(obj, what);
  if (!buffer->Get(*keep, false)) Fail(std::string(what) + ": not an array");
}

std::string ShapeText(const std::vector<size_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    s += std::to_string(shape[i]);
    if (shape.size() == 1 || i + 1 < shape.size()) s += ",";
    if (i + 1 < shape.size()) s += " ";
  }
  return s + ")";
}

// An output array: the caller's, checked, or a new one (numpy.empty).
double* Output(nb::handle given, const char* what, const std::vector<size_t>& shape,
               nb::object* result, Buffer* buffer) {
  if (given.is_none()) {
    PyObject* dims = PyTuple_New(static_cast<Py_ssize_t>(shape.size()));
    for (size_t i = 0; i < shape.size(); ++i)
      PyTuple_SET_ITEM(dims, i, PyLong_FromSize_t(shape[i]));
    *result = g_empty(nb::steal(dims));
    if (!buffer->Get(*result, true)) Fail(std::string(what) + ": numpy.empty gave no buffer");
    return buffer->data();
  }
  bool ok = buffer->Get(given, true) && buffer->ndim() == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = buffer->shape(i) == shape[i];
  if (!ok) {
    g_explain_out(what, given, nb::cast(shape));
    Fail(std::string(what) + ": expected a writable C-contiguous float64 array of shape " +
         ShapeText(shape));
  }
  *result = nb::borrow(given);
  return buffer->data();
}

// ---------------------------------------------------------------------------
// Threads.

int Threads(int requested, size_t items) {
  if (items <= 1) return 1;
  // hardware_concurrency reads /sys (tens of microseconds): once.
  static const int cores =
      static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int t = requested > 0 ? requested : cores;
  return static_cast<int>(std::min<size_t>(t, std::max<size_t>(items, 1)));
}

// f(i) for i in [0, n), on `threads` threads (this one among them); the first
// exception is rethrown after all have finished.
template <typename F>
void ParallelFor(size_t n, int threads, const F& f) {
  if (threads <= 1 || n <= 1) {
    for (size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::vector<std::exception_ptr> errors(threads);
  auto run = [&](int t) {
    size_t begin = n * t / threads, end = n * (t + 1) / threads;
    try {
      for (size_t i = begin; i < end; ++i) f(i);
    } catch (...) {
      errors[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (std::thread& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// ---------------------------------------------------------------------------
// The Python class.

class Prepared {
 public:
  explicit Prepared(std::unique_ptr<dag::PreparedState> state) : state(std::move(state)) {}
  std::unique_ptr<dag::PreparedState> state;
};

class PyModel {
 public:
  PyModel(std::unique_ptr<dag::Model> model, bool parallel)
      : model_(std::move(model)), parallel_(parallel) {}

  const dag::Model& model() const { return *model_; }

  // q: (P,) or (B, P). The batch's size, 0 for a single vector.
  struct Batch {
    Buffer q;
    nb::object keep;  // a converted q
    size_t count = 1;
    bool batched = false;
  };

  void CheckParams(nb::handle obj, const char* what, Batch& b) const {
    Params(obj, what, &b.q, &b.keep);
    const size_t p = static_cast<size_t>(model_->num_params());
    if (b.q.ndim() == 1 && b.q.shape(0) == p) {
      b.count = 1;
    } else if (b.q.ndim() == 2 && b.q.shape(1) == p) {
      b.count = b.q.shape(0);
      b.batched = true;
    } else {
      std::vector<size_t> shape;
      for (size_t i = 0; i < b.q.ndim(); ++i) shape.push_back(b.q.shape(i));
      Fail(std::string(what) + " has shape " + ShapeText(shape) + "; " + model_->name() +
           " has " + std::to_string(p) + " parameters: expected (" + std::to_string(p) +
           ",) or (B, " + std::to_string(p) + ")");
    }
    const double* v = b.q.data();
    const size_t n = b.count * p;
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(v[i])) {
        const size_t k = i % p;
        std::string where = b.batched ? std::string(what) + "[" + std::to_string(i / p) +
                                            ", " + std::to_string(k) + "]"
                                      : std::string(what) + "[" + std::to_string(k) + "]";
        Fail(where + " (" + model_->param(static_cast<int>(k)).name + ") is " +
             (std::isnan(v[i]) ? "nan" : "infinite") + ": parameters must be finite");
      }
    }
  }

  // Shapes of positions and Jacobian for `rows` nodes, batched or not.
  std::vector<size_t> Shape(const Batch& b, size_t rows, bool jacobian) const {
    std::vector<size_t> s;
    if (b.batched) s.push_back(b.count);
    s.push_back(rows);
    s.push_back(3);
    if (jacobian) s.push_back(static_cast<size_t>(model_->num_params()));
    return s;
  }

  static std::pair<nb::handle, nb::handle> OutPair(nb::handle out) {
    if (out.is_none()) return {nb::none(), nb::none()};
    if (!nb::isinstance<nb::tuple>(out) || nb::len(out) != 2) {
      Fail("out: expected a tuple (positions, jacobian) (either may be None)");
    }
    return {out[0], out[1]};
  }

  // Positions and Jacobian of every node (lod < 0) or of a lod's nodes; with
  // `state`, the staged evaluation.
  nb::tuple Evaluate(nb::handle q, nb::handle out, bool jacobian, int lod, int threads,
                     const Prepared* state) const {
    Batch b;
    CheckParams(q, "q", b);
    size_t rows = static_cast<size_t>(model_->num_nodes());
    if (lod >= 0) {
      if (lod >= static_cast<int>(model_->lods().size())) {
        Fail("lod " + std::to_string(lod) + " out of range: " + model_->name() + " has " +
             std::to_string(model_->lods().size()) + " lods");
      }
      rows = model_->lods()[lod].nodes.size();
    }
    if (state != nullptr) CheckState(*state);
    auto [out_p, out_j] = OutPair(out);
    nb::object p_obj, j_obj = nb::none();
    Buffer p_buf, j_buf;
    double* p = Output(out_p, "out[0] (positions)", Shape(b, rows, false), &p_obj, &p_buf);
    double* j = nullptr;
    if (jacobian) {
      j = Output(out_j, "out[1] (jacobian)", Shape(b, rows, true), &j_obj, &j_buf);
    } else if (!out_j.is_none()) {
      Fail("out[1]: no Jacobian is computed (jacobian=False); pass None");
    }
    const size_t np = static_cast<size_t>(model_->num_params());
    const size_t p_stride = 3 * rows, j_stride = 3 * rows * np;
    const double* qv = b.q.data();
    const dag::Model& m = *model_;
    {
      nb::gil_scoped_release release;
      ParallelFor(b.count, parallel_ ? Threads(threads, b.count) : 1, [&](size_t i) {
        const double* qi = qv + i * np;
        double* pi = p + i * p_stride;
        double* ji = j != nullptr ? j + i * j_stride : nullptr;
        if (state != nullptr) {
          if (lod >= 0) {
            m.EvaluatePreparedLod(*state->state, lod, qi, pi, ji);
          } else {
            m.EvaluatePrepared(*state->state, qi, pi, ji);
          }
        } else if (lod >= 0) {
          m.EvaluateLod(lod, qi, pi, ji);
        } else {
          m.Evaluate(qi, pi, ji);
        }
      });
    }
    return nb::make_tuple(p_obj, j_obj);
  }

  // Positions and the Jacobian's values in its CSR pattern.
  nb::tuple EvaluateSparse(nb::handle q, nb::handle out, int threads) const {
    Batch b;
    CheckParams(q, "q", b);
    auto [out_p, out_v] = OutPair(out);
    const size_t rows = static_cast<size_t>(model_->num_nodes());
    const size_t nnz = static_cast<size_t>(model_->jacobian_pattern().nonzeros());
    nb::object p_obj, v_obj;
    Buffer p_buf, v_buf;
    double* p = Output(out_p, "out[0] (positions)", Shape(b, rows, false), &p_obj, &p_buf);
    std::vector<size_t> vshape;
    if (b.batched) vshape.push_back(b.count);
    vshape.push_back(nnz);
    double* v = Output(out_v, "out[1] (jacobian values)", vshape, &v_obj, &v_buf);
    const size_t np = static_cast<size_t>(model_->num_params());
    const double* qv = b.q.data();
    const dag::Model& m = *model_;
    {
      nb::gil_scoped_release release;
      ParallelFor(b.count, parallel_ ? Threads(threads, b.count) : 1, [&](size_t i) {
        m.EvaluateSparse(qv + i * np, p + i * 3 * rows, v + i * nnz);
      });
    }
    return nb::make_tuple(p_obj, v_obj);
  }

  Prepared* Prepare(nb::handle q) const {
    Batch b;
    CheckParams(q, "q", b);
    if (b.batched) Fail("prepare: q must be one parameter vector, shape (" +
                        std::to_string(model_->num_params()) + ",)");
    auto state = model_->NewPreparedState();
    {
      nb::gil_scoped_release release;
      model_->Prepare(b.q.data(), state.get());
    }
    return new Prepared(std::move(state));
  }

  void CheckState(const Prepared& state) const {
    if (&state.state->model() != model_.get()) {
      Fail("the prepared state was made by another model (" +
           state.state->model().name() + ")");
    }
  }

 private:
  std::unique_ptr<dag::Model> model_;
  bool parallel_;  // false: evaluations are serialised anyway (the interpreter)
};

PyModel* LoadLibrary(const std::string& path, const std::vector<std::string>& descriptions) {
  const DagcModelAbi* abi = OpenLibrary(path);
  return new PyModel(std::make_unique<AbiModel>(abi, descriptions), true);
}

PyModel* LoadIrText(const std::string& text, const std::string& origin) {
  std::unique_ptr<dag::InterpretedModel> m;
  try {
    m = dag::InterpretedModel::FromJson(text, origin);
  } catch (const std::exception& e) {
    Fail(e.what());
  }
  return new PyModel(std::move(m), false);
}

template <typename T>
nb::object IntArray(const std::vector<T>& values, std::vector<size_t> shape) {
  int32_t* data = new int32_t[std::max<size_t>(values.size(), 1)];
  for (size_t i = 0; i < values.size(); ++i) data[i] = static_cast<int32_t>(values[i]);
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<int32_t*>(p); });
  return nb::ndarray<nb::numpy, int32_t>(data, shape.size(), shape.data(), owner).cast();
}

}  // namespace

NB_MODULE(_native, m) {
  m.doc() = "dagc's native part: compiled and interpreted models (spec/python.md)";
  m.attr("ABI_VERSION") = DAGC_MODEL_ABI_VERSION;
  m.def("set_helpers", &SetHelpers);
  m.def("load_library", &LoadLibrary, nb::arg("path"), nb::arg("descriptions"));
  m.def("load_ir_text", &LoadIrText, nb::arg("text"), nb::arg("origin"));

  nb::class_<Prepared>(m, "Prepared");

  nb::class_<PyModel>(m, "Model")
      .def_prop_ro("name", [](const PyModel& s) { return s.model().name(); })
      .def_prop_ro("num_params", [](const PyModel& s) { return s.model().num_params(); })
      .def_prop_ro("num_nodes", [](const PyModel& s) { return s.model().num_nodes(); })
      .def_prop_ro("params",
                   [](const PyModel& s) {
                     nb::list out;
                     for (const dag::ParamInfo& p : s.model().params()) {
                       out.append(nb::make_tuple(p.name, dag::ParamKindName(p.kind),
                                                 p.default_value, p.lower, p.upper,
                                                 p.description));
                     }
                     return out;
                   })
      .def_prop_ro("node_names", [](const PyModel& s) { return s.model().node_names(); })
      .def_prop_ro("triangles",
                   [](const PyModel& s) {
                     std::vector<int> flat;
                     for (const dag::Triangle& t : s.model().triangles())
                       flat.insert(flat.end(), t.begin(), t.end());
                     return IntArray(flat, {s.model().triangles().size(), 3});
                   })
      .def_prop_ro("landmarks",
                   [](const PyModel& s) {
                     nb::list out;
                     for (const dag::Landmark& l : s.model().landmarks())
                       out.append(nb::make_tuple(l.name, l.node));
                     return out;
                   })
      .def_prop_ro("lods",
                   [](const PyModel& s) {
                     nb::list out;
                     for (const dag::Lod& l : s.model().lods())
                       out.append(nb::make_tuple(l.name, IntArray(l.nodes, {l.nodes.size()})));
                     return out;
                   })
      .def_prop_ro("jacobian_pattern",
                   [](const PyModel& s) {
                     const dag::JacobianPattern& p = s.model().jacobian_pattern();
                     return nb::make_tuple(IntArray(p.row_start, {p.row_start.size()}),
                                           IntArray(p.cols, {p.cols.size()}));
                   })
      .def(
          "evaluate",
          [](const PyModel& s, nb::handle q, nb::handle out, bool jacobian, int threads) {
            return s.Evaluate(q, out, jacobian, -1, threads, nullptr);
          },
          nb::arg("q"), nb::arg("out") = nb::none(), nb::arg("jacobian") = true,
          nb::arg("threads") = 0)
      .def(
          "evaluate_lod",
          [](const PyModel& s, int lod, nb::handle q, nb::handle out, bool jacobian,
             int threads) { return s.Evaluate(q, out, jacobian, lod, threads, nullptr); },
          nb::arg("lod"), nb::arg("q"), nb::arg("out") = nb::none(),
          nb::arg("jacobian") = true, nb::arg("threads") = 0)
      .def("evaluate_sparse", &PyModel::EvaluateSparse, nb::arg("q"),
           nb::arg("out") = nb::none(), nb::arg("threads") = 0)
      .def("prepare", &PyModel::Prepare, nb::arg("q"), nb::keep_alive<0, 1>())
      .def(
          "evaluate_prepared",
          [](const PyModel& s, const Prepared& state, nb::handle q, nb::handle out,
             bool jacobian, int threads) {
            return s.Evaluate(q, out, jacobian, -1, threads, &state);
          },
          nb::arg("state"), nb::arg("q"), nb::arg("out") = nb::none(),
          nb::arg("jacobian") = true, nb::arg("threads") = 0)
      .def(
          "time_evaluate",
          [](const PyModel& s, nb::handle q, int repeats) {
            // The C++ call alone, for measuring what the Python call adds: seconds
            // per Evaluate with the Jacobian into buffers of this function.
            PyModel::Batch b;
            s.CheckParams(q, "q", b);
            const dag::Model& m = s.model();
            std::vector<double> p(3 * m.num_nodes()), j(p.size() * m.num_params());
            nb::gil_scoped_release release;
            auto t0 = std::chrono::steady_clock::now();
            for (int r = 0; r < repeats; ++r) m.Evaluate(b.q.data(), p.data(), j.data());
            auto t1 = std::chrono::steady_clock::now();
            return std::chrono::duration<double>(t1 - t0).count() / std::max(repeats, 1);
          },
          nb::arg("q"), nb::arg("repeats"));
}
