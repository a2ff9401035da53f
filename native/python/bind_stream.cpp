// SPDX-License-Identifier: GPL-3.0-or-later
// Live speech: the causal features and the labels a stream gives (audio/feature_stream.h, model/stream_labels.h).
#include <pybind11/stl.h>

#include "model/stream_labels.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

namespace py = pybind11;

void bind_stream(py::module_& m) {
  const model::StreamLabelOptions defaults;
  m.def("stream_speech_labels", [](const model::CoverbalModel& mo, const std::string& path, long pitch_lag,
                                   long activity_lag, double gap_hold_s, int crf_lag, int observation_ahead,
                                   const py::object& progress) {
    model::StreamLabelOptions o;
    o.features.pitch_lag = pitch_lag;
    o.features.activity_lag = activity_lag;
    o.features.gap_hold_s = gap_hold_s;
    o.crf_lag = crf_lag;
    o.observation_ahead = observation_ahead;
    const Progress p = make_progress(progress);
    model::StreamLabels s;
    {
      py::gil_scoped_release nogil;
      s = model::stream_speech_labels(mo, path, o, p);
    }
    std::vector<int> speaking;
    speaking.reserve(s.features.size());
    for (const auto& row : s.features) speaking.push_back(row.speaking ? 1 : 0);
    py::dict d;
    d["labels"] = s.labels;
    d["speaking"] = speaking;
    d["latency_s"] = s.latency_s;
    return d;
  }, py::arg("model"), py::arg("path"), py::arg("pitch_lag") = defaults.features.pitch_lag,
        py::arg("activity_lag") = defaults.features.activity_lag, py::arg("gap_hold_s") = defaults.features.gap_hold_s,
        py::arg("crf_lag") = defaults.crf_lag, py::arg("observation_ahead") = defaults.observation_ahead,
        py::arg("progress") = py::none(),
        "Speech file -> the labels a live stream gives it: the audio pushed 10 ms at a time through causal\n"
        "features (pitch_lag and activity_lag in 10 ms analysis frames, gap_hold_s of a pause held as speech),\n"
        "causal CRF inputs and the CRF decoded with a fixed lag (crf_lag frames at the model's rate), each frame\n"
        "scored once observation_ahead rows past it arrived (-1: all its observation window reaches). Returns\n"
        "{'labels': [T], 'speaking': [T] (0/1), 'latency_s': from a sample to the label that depends on it}.");
}

}  // namespace coverbal::python
