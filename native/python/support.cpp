// SPDX-License-Identifier: GPL-3.0-or-later
#include "python/support.h"

#include <sstream>

namespace coverbal::python {

PyCallable::PyCallable(const py::object& fn, const char* what) {
  if (fn.is_none()) return;
  if (!PyCallable_Check(fn.ptr())) throw py::type_error(std::string(what) + " must be callable or None");
  // The last reference is dropped with the GIL held, whichever thread drops it.
  fn_ = std::shared_ptr<py::object>(new py::object(fn), [](py::object* o) {
    py::gil_scoped_acquire gil;
    delete o;
  });
}

Progress make_progress(const py::object& callback) {
  const PyCallable fn(callback, "progress");
  if (!fn) return Progress();
  return Progress([fn](double fraction, const std::string& stage) {
    return fn.locked([&](const py::object& f) {
      const py::object r = f(fraction, stage);
      return r.is_none() ? true : r.cast<bool>();
    });
  });
}

std::function<void(const std::string&)> make_log(const py::object& callback) {
  const PyCallable fn(callback, "log");
  if (!fn) return {};
  return [fn](const std::string& line) { fn.locked([&](const py::object& f) { f(line); }); };
}

namespace {

bool is_field(const py::handle& type, const std::string& name) {
  if (name.empty() || name[0] == '_' || !py::hasattr(type, name.c_str())) return false;
  const py::object attr = type.attr(name.c_str());
  return py::isinstance(attr, py::module_::import("builtins").attr("property"));
}

std::vector<std::string> field_names(const py::handle& type) {
  std::vector<std::string> names;
  for (const py::handle name : py::module_::import("builtins").attr("dir")(type)) {
    const std::string n = py::str(name);
    if (is_field(type, n)) names.push_back(n);
  }
  return names;
}

}  // namespace

void apply_fields(py::object& target, const py::kwargs& fields) {
  const py::handle type = py::type::of(target);
  for (const auto& item : fields) {
    const std::string key = py::str(item.first);
    if (!is_field(type, key)) {
      std::string known;
      for (const auto& n : field_names(type)) known += (known.empty() ? "" : ", ") + n;
      throw py::type_error(std::string(py::str(type.attr("__name__"))) + " has no setting '" + key + "' (settings: " +
                           known + ")");
    }
    py::setattr(target, key.c_str(), item.second);
  }
}

std::string settings_repr(const py::handle& self) {
  const py::handle type = py::type::of(self);
  std::ostringstream os;
  os << std::string(py::str(type.attr("__name__"))) << "(";
  bool first = true;
  for (const auto& n : field_names(type)) {
    os << (first ? "" : ", ") << n << "=" << std::string(py::repr(self.attr(n.c_str())));
    first = false;
  }
  os << ")";
  return os.str();
}

py::object int_array(const std::vector<int>& v) {
  return py::array_t<int>(static_cast<py::ssize_t>(v.size()), v.data());
}

SampleArray sample_array(const py::handle& samples, const char* what) {
  auto shape_text = [](const py::array& a) {
    std::string s = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s + (a.ndim() == 1 ? ",)" : ")");
  };
  const py::array raw = py::array::ensure(samples);
  if (!raw) throw py::value_error(std::string(what) + " must be an array of numbers");
  const char kind = raw.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(std::string(what) + " must hold real numbers, not dtype " +
                          std::string(py::str(raw.dtype())));
  if (raw.ndim() != 1 && raw.ndim() != 2)
    throw py::value_error(std::string(what) + " has shape " + shape_text(raw) +
                          "; expected [n] (mono) or [n][channels] (rows are sample frames)");
  SampleArray out;
  out.frames = static_cast<std::size_t>(raw.shape(0));
  out.channels = raw.ndim() == 2 ? static_cast<int>(raw.shape(1)) : 1;
  // A square array of several channels is ambiguous ([n][channels] or channel-first [channels][n]): refused.
  if (raw.ndim() == 2 && (raw.shape(1) < 1 || raw.shape(1) > kMaxChannels ||
                          (raw.shape(1) > 1 && raw.shape(0) <= raw.shape(1))))
    throw py::value_error(std::string(what) + " has shape " + shape_text(raw) +
                          "; expected [n][channels] with 1.." + std::to_string(kMaxChannels) +
                          " channels and more frames than channels (a square array is ambiguous; for "
                          "channel-first audio pass its transpose)");
  out.data = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(raw);
  if (!out.data) throw py::value_error(std::string(what) + " cannot be converted to float32");
  return out;
}

}  // namespace coverbal::python
