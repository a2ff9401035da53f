// SPDX-License-Identifier: GPL-3.0-or-later
// What every binding file shares: Python callables usable from worker threads, progress sinks, settings
// classes, result structs as dicts, and argument checks for arrays. Bindings stay thin: they convert, release
// the GIL around the core's work and map errors; every default and rule lives in the core.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/progress.h"

namespace coverbal::python {

namespace py = pybind11;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using IntRowMatrix = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---- callables ------------------------------------------------------------------------------------------

// A Python callable that C++ may call from any thread (the core runs without the GIL): the GIL is held while
// `body(callable)` builds the arguments, calls and converts the result, and when the last reference goes.
// Empty for None.
class PyCallable {
 public:
  PyCallable() = default;
  // Raises TypeError naming `what` when fn is neither None nor callable.
  PyCallable(const py::object& fn, const char* what);
  explicit operator bool() const { return static_cast<bool>(fn_); }
  template <class Body>
  auto locked(Body&& body) const {
    py::gil_scoped_acquire gil;
    return body(static_cast<const py::object&>(*fn_));
  }

 private:
  std::shared_ptr<py::object> fn_;
};

// progress(fraction, stage) -> bool | None as a Progress; False cancels (the core raises Cancelled).
Progress make_progress(const py::object& callback);
// log(line) -> None as a line sink (empty for None).
std::function<void(const std::string&)> make_log(const py::object& callback);

// ---- settings classes -----------------------------------------------------------------------------------

// Sets fields of a bound settings object from keywords; a keyword that is not a field raises TypeError.
void apply_fields(py::object& target, const py::kwargs& fields);
// "Name(field=value, ...)" over the object's fields (nested settings as their own repr).
std::string settings_repr(const py::handle& self);

// Binds a settings struct once, as a Python class with T's defaults: T(), T(**fields), copy, repr, and
// equality by fields. The caller adds the fields (.def_readwrite) with their help text.
template <class T>
py::class_<T> bind_settings(py::handle scope, const char* name, const char* doc) {
  py::class_<T> c(scope, name, doc);
  c.def(py::init([](const py::kwargs& fields) {
          py::object o = py::cast(T());
          apply_fields(o, fields);
          return o.cast<T>();
        }),
        "Defaults, with any field given by keyword.")
      .def("__copy__", [](const T& self) { return T(self); })
      .def("__deepcopy__", [](const T& self, const py::dict&) { return T(self); }, py::arg("memo"))
      .def("__repr__", [](const py::object& self) { return settings_repr(self); })
      .def("__eq__", [](const py::object& self, const py::object& other) {
        return py::type::of(self).is(py::type::of(other)) && settings_repr(self) == settings_repr(other);
      });
  return c;
}

// A copy of `config` (T's defaults when not given) with keyword overrides of its fields.
template <class T>
T settings_with(const std::optional<T>& config, const py::kwargs& overrides) {
  if (overrides.empty()) return config.value_or(T());
  py::object o = py::cast(config.value_or(T()));
  apply_fields(o, overrides);
  return o.cast<T>();
}

// ---- results as dicts -----------------------------------------------------------------------------------

// Fields<T>::list() = std::make_tuple(field("key", &T::member), ...) turns T into a dict (as_dict); members
// convert by to_python below (nested structs with Fields become dicts, vectors of them lists of dicts).
template <class T>
struct Fields;

template <class T, class M>
struct Field {
  const char* key;
  M T::*member;
  py::object (*convert)(const M&);  // nullptr: to_python
};
template <class T, class M>
constexpr Field<T, M> field(const char* key, M T::*member, py::object (*convert)(const M&) = nullptr) {
  return {key, member, convert};
}

template <class T, class = void>
struct has_fields : std::false_type {};
template <class T>
struct has_fields<T, std::void_t<decltype(Fields<T>::list())>> : std::true_type {};

template <class T>
struct is_vector_of_fields : std::false_type {};
template <class E, class A>
struct is_vector_of_fields<std::vector<E, A>> : has_fields<E> {};

template <class T>
py::dict as_dict(const T& value);

// Eigen matrices as row-major float64 arrays, vectors as 1-D arrays, byte flags as bool arrays, vectors of
// structs with Fields as lists of dicts; anything else through pybind11's casters.
template <class V>
py::object to_python(const V& v) {
  if constexpr (has_fields<V>::value) {
    return as_dict(v);
  } else if constexpr (std::is_same_v<V, Eigen::MatrixXd>) {
    return py::cast(RowMatrix(v));
  } else if constexpr (std::is_same_v<V, std::vector<std::uint8_t>>) {
    py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
    for (std::size_t k = 0; k < v.size(); ++k) a.mutable_at(static_cast<py::ssize_t>(k)) = v[k] != 0;
    return std::move(a);
  } else if constexpr (is_vector_of_fields<V>::value) {
    py::list out;
    for (const auto& e : v) out.append(as_dict(e));
    return std::move(out);
  } else {
    return py::cast(v);
  }
}

template <class T>
py::dict as_dict(const T& value) {
  py::dict d;
  std::apply([&](const auto&... f) {
    ((d[f.key] = f.convert ? f.convert(value.*(f.member)) : to_python(value.*(f.member))), ...);
  }, Fields<T>::list());
  return d;
}

// Converters for field(): an int vector as a numpy int32 array (label tracks), rather than a list.
py::object int_array(const std::vector<int>& v);

// ---- argument checks ------------------------------------------------------------------------------------

// Audio samples from Python: [n] (mono) or [n][channels] (rows are sample frames, columns channels, i.e.
// interleaved; at most kMaxChannels, and n >= channels, so a channel-first [channels][n] array is refused
// rather than read as n channels). Any real numeric dtype (converted to float32), any strides. ValueError
// naming `what` and the shape otherwise, or when empty (finiteness is checked by the core).
struct SampleArray {
  py::array_t<float, py::array::c_style | py::array::forcecast> data;
  std::size_t frames = 0;
  int channels = 1;
};
inline constexpr int kMaxChannels = 64;
SampleArray sample_array(const py::handle& samples, const char* what);

}  // namespace coverbal::python
