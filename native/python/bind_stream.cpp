// SPDX-License-Identifier: GPL-3.0-or-later
// Live speech: the labels a stream gives (model/stream_labels.h) and the live session, speech in and poses out
// (stream/session.h).
#include <algorithm>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "model/stream_labels.h"
#include "python/bindings.h"
#include "stream/session.h"
#include "python/support.h"

namespace coverbal::python {

namespace py = pybind11;

namespace {

// The poses a push or flush gave, as arrays.
py::dict poses_dict(const stream::SessionPoses& p, long dimension) {
  py::dict d;
  const auto n = static_cast<py::ssize_t>(p.size());
  py::array_t<double> poses({n, static_cast<py::ssize_t>(dimension)});
  std::copy(p.poses.begin(), p.poses.end(), poses.mutable_data());
  d["poses"] = poses;
  d["frames"] = py::array_t<long long>(n, std::vector<long long>(p.frames.begin(), p.frames.end()).data());
  d["labels"] = py::array_t<int>(n, p.labels.data());
  d["decided_s"] = py::array_t<double>(n, p.decided_s.data());
  return d;
}

stream::SessionOptions session_options(const std::string& preset, double fps, std::uint64_t seed,
                                       const std::string& decoding, double gesture_amount) {
  stream::SessionOptions o;
  o.labels = model::stream_preset(preset);
  o.labels.gesture_amount = gesture_amount;
  o.fps = fps;
  o.synthesis.seed = seed;
  o.decoding = synth::parse_decoding(decoding);
  o.check();
  return o;
}

// A session and the buffer its pushes fill (reused: no allocation per push once it is large enough).
struct PySession {
  std::shared_ptr<const model::CoverbalModel> model;  // kept alive as long as the session
  std::unique_ptr<stream::Session> session;
  stream::SessionPoses out;
  std::mutex mutex;  // push and flush run without the GIL: one at a time
};

constexpr const char* kPosesDoc =
    "Returns dict(poses: [n][D] the model's pose vectors (model.pose_joints, as generate's), frames: [n] output\n"
    "frame indices j (time j / fps on the session clock), labels: [n] the label each pose left with, decided_s:\n"
    "[n] seconds of audio pushed over the session when the pose became final).";

void bind_session(py::module_& m) {
  py::class_<PySession>(m, "StreamSession",
                        "Live gestures (stream/session.h): speech samples pushed as they are spoken, poses out at fps as\n"
                        "soon as they are final (never revised). preset: one of STREAM_PRESETS; seed, decoding and\n"
                        "gesture_amount as generate's (the amount as a running bias over the speech so far; beat\n"
                        "timing is not streamed). The motion runs on across flush().")
      .def(py::init([](std::shared_ptr<model::CoverbalModel> mo, const std::string& preset, double fps,
                       std::uint64_t seed, const std::string& decoding, double gesture_amount) {
             auto s = std::make_unique<PySession>();
             s->session = std::make_unique<stream::Session>(*mo, session_options(preset, fps, seed, decoding,
                                                                                 gesture_amount));
             s->model = std::move(mo);
             return s;
           }),
           py::arg("model"), py::arg("preset") = model::stream_presets().front().name, py::arg("fps") = 30.0,
           py::arg("seed") = 0, py::arg("decoding") = synth::decoding_name(synth::kDefaultDecoding),
           py::arg("gesture_amount") = 0.0)
      .def("push", [](PySession& s, const py::object& samples, double sample_rate) {
             const SampleArray a = sample_array(samples, "samples");
             py::gil_scoped_release nogil;
             std::lock_guard<std::mutex> lock(s.mutex);
             s.out.clear();
             s.session->push(a.data.data(), a.frames, a.channels, sample_rate, s.out, "samples");
             py::gil_scoped_acquire gil;
             return poses_dict(s.out, s.session->dimension());
           }, py::arg("samples"), py::arg("sample_rate"),
           (std::string("Samples [n] (mono) or [n][channels] at sample_rate Hz (one rate per utterance); the poses\n"
                        "that became final. ") + kPosesDoc).c_str())
      .def("flush", [](PySession& s) {
             py::gil_scoped_release nogil;
             std::lock_guard<std::mutex> lock(s.mutex);
             s.out.clear();
             s.session->flush(s.out);
             py::gil_scoped_acquire gil;
             return poses_dict(s.out, s.session->dimension());
           }, (std::string("Ends the utterance: the rest of its poses. ") + kPosesDoc).c_str())
      .def_property_readonly("latency_s", [](const PySession& s) { return s.session->latency_seconds(); },
                             "how far the output lags the input, seconds: the most a pose leaves after its time")
      .def_property_readonly("send_delay_s", [](const PySession& s) { return s.session->send_delay_seconds(); },
                             "when a paced sender sends a pose after its time, and what a player delays the sound by: "
                             "latency_s and a margin for compute (SEND_MARGIN_S)")
      .def_property_readonly("label_latency_s", [](const PySession& s) { return s.session->label_latency_seconds(); },
                             "from a sample to the label that depends on it, seconds")
      .def_property_readonly("dimension", [](const PySession& s) { return s.session->dimension(); })
      .def_property_readonly("fps", [](const PySession& s) { return s.session->fps(); })
      .def_property_readonly("decoding", [](const PySession& s) { return std::string(synth::decoding_name(s.session->decoding())); })
      .def_property_readonly("warnings", [](const PySession& s) { return s.session->warnings(); })
      .def_property_readonly("counts", [](const PySession& s) {
             const synth::SynthesisStreamCounts& c = s.session->counts();
             py::dict d;
             d["frames"] = c.frames;
             d["pieces"] = c.pieces;
             d["transitions"] = c.transitions;
             d["fallbacks"] = c.fallbacks;
             d["discarded"] = c.discarded;
             return d;
           }, "model frames emitted, pieces played, transitions, fallbacks, planned chains a label change replaced");
}

}  // namespace

void bind_stream(py::module_& m) {
  bind_session(m);
  std::vector<std::string> preset_names;
  for (const auto& p : model::stream_presets()) preset_names.push_back(p.name);
  m.attr("STREAM_PRESETS") = preset_names;
  m.attr("SEND_MARGIN_S") = stream::kSendMarginSeconds;  // what StreamSession.send_delay_s adds to latency_s
  m.def("stream_speech_labels", [](const model::CoverbalModel& mo, const std::string& path, const std::string& preset,
                                   const std::optional<long>& pitch_lag, const std::optional<long>& activity_lag,
                                   const std::optional<double>& gap_hold_s, const std::optional<int>& crf_lag,
                                   const std::optional<int>& observation_ahead,
                                   const std::optional<double>& switch_penalty, const py::object& progress) {
    model::StreamLabelOptions o = model::stream_preset(preset);
    if (pitch_lag) o.features.pitch_lag = *pitch_lag;
    if (activity_lag) o.features.activity_lag = *activity_lag;
    if (gap_hold_s) o.features.gap_hold_s = *gap_hold_s;
    if (crf_lag) o.crf_lag = *crf_lag;
    if (observation_ahead) o.observation_ahead = *observation_ahead;
    if (switch_penalty) o.switch_penalty = *switch_penalty;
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
        py::arg("crf_lag") = py::none(), py::arg("observation_ahead") = py::none(),
        py::arg("switch_penalty") = py::none(), py::arg("progress") = py::none(),
        "Speech file -> the labels a live stream gives it, with a preset of STREAM_PRESETS ('default': 0.36 s\n"
        "behind the speech with the demo model, 'low': 0.20 s) and any of its settings overridden: the audio\n"
        "pushed 10 ms at a time through causal\n"
        "features (pitch_lag and activity_lag in 10 ms analysis frames, gap_hold_s of a pause held as speech),\n"
        "causal CRF inputs and the CRF decoded with a fixed lag (crf_lag frames at the model's rate), each frame\n"
        "scored once observation_ahead rows past it arrived (-1: all its observation window reaches), switch_penalty\n"
        "nats taken from every change of label in the decoder. Returns\n"
        "{'labels': [T], 'speaking': [T] (0/1), 'latency_s': from a sample to the label that depends on it,\n"
        "'decided_at': [T] samples at the model's analysis rate (model.features.analysis_rate) that had arrived\n"
        "when each label was decided}.");
}

}  // namespace coverbal::python
