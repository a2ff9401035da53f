// SPDX-License-Identifier: GPL-3.0-or-later
// Sound devices as live input (device/sound_input.h): the devices there are and a blocking reader of one.
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "device/sound_input.h"
#include "python/bindings.h"

namespace coverbal::python {

namespace py = pybind11;

namespace {

// A device being read, and the lock that keeps close() from pulling it out from under a read on another thread.
struct PySoundInput {
  std::unique_ptr<device::SoundInput> input;
  std::string name;
  double rate = 0;
  int channels = 1;
  long overflows = 0;
  std::string silence_warning;  // device::SoundInput::silence_warning() as of the last read (made when silent() changes)
  std::mutex mutex;
};

// Lets the device go, after a read in progress on another thread.
void close(PySoundInput& s) {
  py::gil_scoped_release nogil;
  std::lock_guard<std::mutex> lock(s.mutex);
  s.input.reset();
}

}  // namespace

void bind_device(py::module_& m) {
  m.attr("SOUND_INPUT_BUILT") = device::sound_input_built();
  m.attr("SILENT_INPUT_S") = device::kSilentInputSeconds;
  m.def("input_devices", [] {
    std::vector<device::InputDevice> devices;
    {
      py::gil_scoped_release nogil;
      devices = device::input_devices();
    }
    py::list out;
    for (const device::InputDevice& d : devices) {
      py::dict e;
      e["name"] = d.name;
      e["host_api"] = d.host_api;
      e["max_channels"] = d.max_channels;
      e["default_rate"] = d.default_rate;
      out.append(e);
    }
    return out;
  }, "The sound devices with input channels: [dict(name, host_api, max_channels, default_rate)]. RuntimeError\n"
     "where PortAudio cannot be loaded (saying what to install) or started; ValueError in a build without it\n"
     "(SOUND_INPUT_BUILT False).");

  py::class_<PySoundInput>(m, "SoundInput",
                           "A sound device opened for reading (a microphone): 16-bit samples as floats in [-1, 1).")
      .def(py::init([](const std::string& name, double rate, int channels) {
             auto s = std::make_unique<PySoundInput>();
             {
               py::gil_scoped_release nogil;
               s->input = std::make_unique<device::SoundInput>(name, rate, channels);
             }
             s->name = s->input->name();
             s->rate = rate;
             s->channels = channels;
             return s;
           }), py::arg("name") = "", py::arg("rate") = 16000.0, py::arg("channels") = 1,
           "name: '' for the default input device, else a device of input_devices() whose name equals it (or\n"
           "contains it). InputError naming the device and listing those there are if there is no such device or\n"
           "it cannot be opened at rate Hz with channels channels.")
      .def("read", [](PySoundInput& s, std::size_t frames) {
             py::array_t<float> out({static_cast<py::ssize_t>(frames), static_cast<py::ssize_t>(s.channels)});
             float* data = out.mutable_data();
             {
               py::gil_scoped_release nogil;
               std::lock_guard<std::mutex> lock(s.mutex);
               if (!s.input) throw std::invalid_argument("SoundInput: read after close()");
               s.overflows = s.input->read(data, frames);
               if (s.input->silent() == s.silence_warning.empty()) s.silence_warning = s.input->silence_warning();
             }
             return out;
           }, py::arg("frames"),
           "Blocks (without the GIL) until frames sample frames arrived: [frames][channels] float32.")
      .def("close", &close, "Stops reading and lets the device go; a read after it raises ValueError.")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PySoundInput& s, py::args) { close(s); })
      .def_property_readonly("name", [](const PySoundInput& s) { return s.name; }, "The device's full name.")
      .def_property_readonly("rate", [](const PySoundInput& s) { return s.rate; })
      .def_property_readonly("channels", [](const PySoundInput& s) { return s.channels; })
      .def_property_readonly("overflows", [](const PySoundInput& s) { return s.overflows; },
                             "Reads so far in which the device dropped samples that were not read in time.")
      .def_property_readonly("silence_warning", [](const PySoundInput& s) { return s.silence_warning; },
                             "'' until the device gave only exact zeros for SILENT_INPUT_S (muted, disconnected, or\n"
                             "not allowed to this program), then what that means and what to do; '' for good once a\n"
                             "sample was not zero.");
}

}  // namespace coverbal::python
