// SPDX-License-Identifier: GPL-3.0-or-later
// Degraded copies of speech for training (audio/augment.h): the settings and the degradations themselves.
#include <algorithm>
#include <string>
#include <vector>

#include "audio/augment.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {
namespace {

std::vector<float> mono_samples(const py::handle& samples) {
  const SampleArray a = sample_array(samples, "samples");
  if (a.channels != 1) throw py::value_error("samples: expected mono [n], got " + std::to_string(a.channels) + " channels");
  return std::vector<float>(a.data.data(), a.data.data() + a.frames);
}

py::array_t<float> as_array(const std::vector<float>& v) {
  py::array_t<float> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

void bind_augment(py::module_& m) {
  using audio::AugmentConfig;
  // pybind11 keeps the pointer: the text lives as long as the module.
  static const std::string spec_doc = "'none', 'standard', or a comma list of " + audio::degradation_kinds() +
                                      " (read back as the explicit list)";
  bind_settings<AugmentConfig>(m, "AugmentConfig",
                               "Degraded copies of every training take's speech (audio/augment.h, docs/features.md)")
      .def_property(
          "spec", [](const AugmentConfig& c) { return c.spec(); },
          [](AugmentConfig& c, const std::string& s) { c.copies = AugmentConfig::parse(s).copies; },
          spec_doc.c_str())
      .def_readwrite("seed", &AugmentConfig::seed, "copy c of take i uses a seed derived from (seed, i, c)")
      .def_property_readonly("copies", [](const AugmentConfig& c) {
        std::vector<std::string> out;
        for (const auto& d : c.copies) out.push_back(d.name());
        return out;
      }, "the degradations, one name each")
      .def_static("standard", &AugmentConfig::standard, "the standard set (`coverbal train --augment standard`)");
  m.def(
      "degrade_samples",
      [](const py::object& samples, double sample_rate, const std::string& degradation, uint64_t seed) {
        const std::vector<float> x = mono_samples(samples);
        const audio::Degradation d = audio::Degradation::parse(degradation);
        std::vector<float> y;
        {
          py::gil_scoped_release release;
          y = audio::degrade(x, sample_rate, d, seed);
        }
        return as_array(y);
      },
      py::arg("samples"), py::arg("sample_rate"), py::arg("degradation"), py::arg("seed") = 0,
      "A degraded copy (float32) of mono samples [n], as training augmentation makes it: degradation is one name\n"
      "of AugmentConfig.spec ('pink:15', 'room:0.5', 'telephone', 'speed:1.1', ...). Noise SNRs are measured on\n"
      "active speech; speed copies are round(n / factor) long, the others n.");
  m.def(
      "room_impulse_response",
      [](double sample_rate, double rt60, uint64_t seed) { return as_array(audio::room_impulse_response(sample_rate, rt60, seed)); },
      py::arg("sample_rate"), py::arg("rt60"), py::arg("seed") = 0,
      "The synthetic room impulse response augmentation convolves with (float32, 1.5 RT60 long).");
  m.def(
      "reverberation_time",
      [](const py::object& h, double sample_rate) { return audio::reverberation_time(mono_samples(h), sample_rate); },
      py::arg("impulse_response"), py::arg("sample_rate"),
      "RT60 in s of an impulse response (Schroeder decay, T20 extrapolated to 60 dB).");
  m.def(
      "active_speech_power",
      [](const py::object& samples, double sample_rate) {
        const std::vector<float> x = mono_samples(samples);
        return audio::active_speech_power(x.data(), x.size(), sample_rate);
      },
      py::arg("samples"), py::arg("sample_rate"),
      "Mean power of the 20-ms frames within 40 dB of the loudest (the level noise SNRs are set against).");
}

}  // namespace coverbal::python
