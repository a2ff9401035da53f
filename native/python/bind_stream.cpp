// SPDX-License-Identifier: GPL-3.0-or-later
// Live speech: the causal features and the labels a stream gives (audio/feature_stream.h, model/stream_labels.h).
#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "model/stream_labels.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

namespace py = pybind11;

void bind_stream(py::module_& m) {
  std::vector<std::string> preset_names;
  for (const auto& p : model::stream_presets()) preset_names.push_back(p.name);
  m.attr("STREAM_PRESETS") = preset_names;
  m.def("stream_speech_labels", [](const model::CoverbalModel& mo, const std::string& path, const std::string& preset,
                                   const std::optional<long>& pitch_lag, const std::optional<long>& activity_lag,
                                   const std::optional<double>& gap_hold_s, const std::optional<int>& crf_lag,
                                   const std::optional<int>& observation_ahead, const py::object& progress) {
    model::StreamLabelOptions o = model::stream_preset(preset);
    if (pitch_lag) o.features.pitch_lag = *pitch_lag;
    if (activity_lag) o.features.activity_lag = *activity_lag;
    if (gap_hold_s) o.features.gap_hold_s = *gap_hold_s;
    if (crf_lag) o.crf_lag = *crf_lag;
    if (observation_ahead) o.observation_ahead = *observation_ahead;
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
    d["decided_at"] = s.decided_at;
    return d;
  }, py::arg("model"), py::arg("path"), py::arg("preset") = model::stream_presets().front().name,
        py::arg("pitch_lag") = py::none(), py::arg("activity_lag") = py::none(), py::arg("gap_hold_s") = py::none(),
        py::arg("crf_lag") = py::none(), py::arg("observation_ahead") = py::none(), py::arg("progress") = py::none(),
        "Speech file -> the labels a live stream gives it, with a preset of STREAM_PRESETS ('default': 0.39 s\n"
        "behind the speech with the demo model, 'low': 0.19 s) and any of its settings overridden: the audio\n"
        "pushed 10 ms at a time through causal\n"
        "features (pitch_lag and activity_lag in 10 ms analysis frames, gap_hold_s of a pause held as speech),\n"
        "causal CRF inputs and the CRF decoded with a fixed lag (crf_lag frames at the model's rate), each frame\n"
        "scored once observation_ahead rows past it arrived (-1: all its observation window reaches). Returns\n"
        "{'labels': [T], 'speaking': [T] (0/1), 'latency_s': from a sample to the label that depends on it,\n"
        "'decided_at': [T] samples at the model's analysis rate (model.features.analysis_rate) that had arrived\n"
        "when each label was decided}.");
}

}  // namespace coverbal::python
