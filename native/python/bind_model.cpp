// SPDX-License-Identifier: GPL-3.0-or-later
// Model files, training and generation (model/): the end-to-end entry points the add-on and scripts use.
#include "model/coverbal_model.h"
#include "model/generation.h"
#include "model/gpdm_adapters.h"
#include "model/training.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

inline py::object decoding_text(const synth::Decoding& d) { return py::str(synth::decoding_name(d)); }

template <>
struct Fields<model::Generated> {
  static auto list() {
    using T = model::Generated;
    return std::make_tuple(field("motion", &T::motion), field("labels", &T::labels, int_array),
                           field("marginals", &T::marginals), field("latent", &T::latent),
                           field("speaking", &T::speaking), field("duration_s", &T::duration_s),
                           field("warnings", &T::warnings), field("decoding", &T::decoding, decoding_text));
  }
};

namespace {

// The generation settings from `options` (GenerateOptions or None), with the artist-level shorthands fps, seed
// and beat_timing applied where given.
using OptionalOptions = std::optional<model::GenerateOptions>;
model::GenerateOptions generate_options(const OptionalOptions& options, const std::optional<double>& fps,
                                        const std::optional<std::uint64_t>& seed, const std::optional<bool>& beat_timing,
                                        const std::optional<double>& gesture_amount = std::nullopt) {
  model::GenerateOptions o = options.value_or(model::GenerateOptions());
  if (fps) o.fps = *fps;
  if (seed) o.synthesis.seed = *seed;
  if (beat_timing) o.synthesis.beat_timing = *beat_timing;
  if (gesture_amount) o.gesture_amount = *gesture_amount;
  o.check();
  return o;
}

constexpr const char* kGeneratedDoc =
    "Returns dict(motion: Motion at fps on the training skeleton, labels [T] and marginals [T][K] at the model\n"
"rate, latent [T][Q], speaking [T], duration_s, warnings: list of str, e.g. a truncated file read as far as it goes,\n"
    "decoding: the one used). options: GenerateOptions; fps, seed and beat_timing\n"
    "override its fields where given (beat_timing: re-time segments to the speech's loudness); so does gesture_amount\n"
    "where the speech model labels the frames (GESTURE_AMOUNT_MIN..MAX, 0: the model's own decision).";

void bind_model_settings(py::module_& m) {
  using model::GenerateOptions;
  bind_settings<GenerateOptions>(m, "GenerateOptions", "Generation settings (model/generation.h)")
      .def_readwrite("fps", &GenerateOptions::fps, "output frame rate (any, e.g. 29.97)")
      .def_readwrite("gesture_amount", &GenerateOptions::gesture_amount,
                     "shift of the speech model's decision, GESTURE_AMOUNT_MIN..MAX (0: the model's own): a\n"
                     "bias on the gesture labels that moves the expected gesture share from the model's own e0\n"
                     "to e0 + a (1 - e0) (a > 0) or e0 (1 + a) (a < 0); crf/model.h")
      .def_readwrite("synthesis", &GenerateOptions::synthesis)
      .def_property(
          "decoding", [](const GenerateOptions& o) { return std::string(synth::decoding_name(o.decoding)); },
          [](GenerateOptions& o, const std::string& s) { o.decoding = synth::parse_decoding(s); },
          ("how poses come from the synthesized path: " + synth::decoding_names() +
           " (the first is the default; synth/pose_decoding.h)").c_str());
  py::list decodings;  // the default first
  for (synth::Decoding d : synth::all_decodings()) decodings.append(synth::decoding_name(d));
  m.attr("DECODINGS") = py::tuple(decodings);
  using model::TrainOptions;
  bind_settings<TrainOptions>(m, "TrainOptions", "Model training settings (model/training.h)")
      .def_readwrite("fps", &TrainOptions::fps, "model frame rate (the paper's 15)")
      .def_readwrite("annotation", &TrainOptions::annotation, "how training frames are labelled")
      .def_readwrite("pose", &TrainOptions::pose, "the pose vector's joints and axes (PoseConfig), stored in the model")
      .def_readwrite("features", &TrainOptions::features, "speech features (fps is the model's)")
      .def_property(
          "crf_input", [](const TrainOptions& o) { return std::string(model::crf_input_name(o.crf_input)); },
          [](TrainOptions& o, const std::string& s) { o.crf_input = model::parse_crf_input(s); },
          ("what the CRF reads per frame: " + model::crf_input_names() + " (the first is the default)").c_str())
      .def_readwrite("crf", &TrainOptions::crf)
      .def_readwrite("augment", &TrainOptions::augment,
                     "degraded copies of every take's speech the CRF also learns from (AugmentConfig)")
      .def_readwrite("gpdm", &TrainOptions::gpdm)
      .def_readwrite("gpdm_validation_poses", &TrainOptions::gpdm_validation_poses,
                     "> 0: GPDM early stopping on up to this many held-out poses between training frames")
      .def_readwrite("predictors", &TrainOptions::predictors);
  m.attr("DEFAULT_EARLY_STOPPING_POSES") = model::kDefaultEarlyStoppingPoses;
}

}  // namespace

void bind_model(py::module_& m) {
  bind_model_settings(m);
  using model::CoverbalModel;
  py::class_<CoverbalModel, std::shared_ptr<CoverbalModel>>(m, "Model",
      "A trained Coverbal model (speech->annotation CRF + annotation->motion GPDM). Load with load_model().")
      .def_readonly("fps", &CoverbalModel::fps, "model frame rate (labels, latent path)")
      .def_readonly("label_names", &CoverbalModel::label_names)
      .def_property_readonly("annotation_scheme", [](const CoverbalModel& mo) {
        return std::string(motion::annotation_scheme_name(mo.annotation.scheme));
      }, "how the training frames were labelled (one of annotation_schemes())")
      .def_readonly("annotation", &CoverbalModel::annotation, "the AnnotationConfig of the training labels")
      .def_readonly("pose_joints", &CoverbalModel::pose_joints)
      .def_property_readonly("pose", [](const CoverbalModel& mo) {
        motion::PoseVectorConfig c;
        c.joints = mo.pose_joints;
        c.up_axis = mo.pose_up_axis;
        c.forward_axis = mo.pose_forward_axis;
        return c;
      }, "the PoseConfig it was trained with: the joints covered and the axes")
      .def_readonly("has_speech_model", &CoverbalModel::has_speech_model)
      .def_property_readonly("crf_input", [](const CoverbalModel& mo) { return std::string(model::crf_input_name(mo.crf_input)); })
      .def_readonly("crf", &CoverbalModel::crf, "the speech model (only meaningful when has_speech_model)")
      .def_readonly("features", &CoverbalModel::features,
                    "FeatureConfig its speech features were measured with (generation uses it; fps is the model's)")
      .def_readonly("provenance_json", &CoverbalModel::provenance_json)
      .def_property_readonly("skeleton", [](const CoverbalModel& mo) { return mo.base; },
                             "the training skeleton with its base pose, as a one-frame Motion")
      .def_readonly("gpdm", &CoverbalModel::gpdm, "the motion model")
      .def_readonly("forward", &CoverbalModel::forward, "latent predictor f")
      .def_readonly("backward", &CoverbalModel::backward, "latent predictor g")
      .def_property_readonly("segments", [](const CoverbalModel& mo) { return synth::segment_rows(mo.segments); },
                             "[S][4] int rows (label, sequence, start row of latent, length)")
      .def_property_readonly("latent", [](const CoverbalModel& mo) { return RowMatrix(mo.gpdm.X); }, "[N][Q] training latent points")
      .def_readonly("frame_labels", &CoverbalModel::frame_labels, "[N] training label of every latent point")
      .def_readonly("frame_sequence", &CoverbalModel::frame_sequence, "[N] training take of every latent point")
      .def_property_readonly("training_poses", [](const CoverbalModel& mo) { return RowMatrix(mo.training_poses); },
                             "[N][D] pose vectors of the training frames ([0][D] in models written before they were stored)")
      .def("save", &CoverbalModel::save, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
           "Writes the model file atomically.");
  m.def("load_model", [](const std::string& path) {
    py::gil_scoped_release nogil;
    return std::make_shared<CoverbalModel>(CoverbalModel::load(path));
  }, py::arg("path"), "Loads a model file; raises InputError naming the file on damage or a wrong version.");

  m.def("speech_labels", [](const CoverbalModel& mo, const std::string& path, const std::optional<int>& lag,
                            const py::object& progress) {
    if (lag && *lag < 0) throw py::value_error("speech_labels: lag must be >= 0 frames, not " + std::to_string(*lag));
    const Progress p = make_progress(progress);
    std::vector<int> labels;
    {
      py::gil_scoped_release nogil;
      const audio::FeatureTrack features = model::speech_features(mo, path, p);
      labels = lag ? model::predict_labels_fixed_lag(mo, features, *lag) : model::predict_labels(mo, features).labels;
    }
    return labels;
  }, py::arg("model"), py::arg("path"), py::arg("lag") = py::none(), py::arg("progress") = py::none(),
        "Speech file -> the model CRF's label per frame at the model's rate: the whole recording's Viterbi path,\n"
        "or with lag, the model's own chain decoded with a fixed lag, each label final lag frames after it\n"
        "(crf/fixed_lag.h; the features are still computed from the whole file, and a live stream's decoder also\n"
        "takes its preset's switch penalty: stream_speech_labels).");

  static const std::string generate_doc = std::string("Speech file -> gestures. ") + kGeneratedDoc;
  m.def("generate", [](const CoverbalModel& mo, const std::string& path, const std::optional<double>& fps,
                       const std::optional<std::uint64_t>& seed, const py::object& progress,
                       const std::optional<bool>& beat_timing, const OptionalOptions& options,
                       const std::optional<double>& gesture_amount) {
    const model::GenerateOptions o = generate_options(options, fps, seed, beat_timing, gesture_amount);
    const Progress p = make_progress(progress);
    model::Generated g;
    {
      py::gil_scoped_release nogil;
      g = model::generate_from_file(mo, path, o, p);
    }
    return as_dict(g);
  }, py::arg("model"), py::arg("path"), py::arg("fps") = py::none(), py::arg("seed") = py::none(),
        py::arg("progress") = py::none(), py::arg("beat_timing") = py::none(), py::arg("options") = py::none(),
        py::arg("gesture_amount") = py::none(), generate_doc.c_str());
  static const std::string samples_doc =
      std::string("As generate, for samples in memory (e.g. decoded by Blender's aud): [n] (mono) or [n][channels]\n"
                  "(rows are sample frames), any real dtype, at sample_rate Hz. ") + kGeneratedDoc;
  m.def("generate_samples", [](const CoverbalModel& mo, const py::object& samples, double sample_rate,
                               const std::optional<double>& fps, const std::optional<std::uint64_t>& seed,
                               const py::object& progress, const std::optional<bool>& beat_timing,
                               const OptionalOptions& options, const std::optional<double>& gesture_amount) {
    const SampleArray a = sample_array(samples, "samples");
    const model::GenerateOptions o = generate_options(options, fps, seed, beat_timing, gesture_amount);
    const Progress p = make_progress(progress);
    model::Generated g;
    {
      py::gil_scoped_release nogil;
      g = model::generate_from_samples(mo, a.data.data(), a.frames, a.channels, sample_rate, o, p);
    }
    return as_dict(g);
  }, py::arg("model"), py::arg("samples"), py::arg("sample_rate"), py::arg("fps") = py::none(),
        py::arg("seed") = py::none(), py::arg("progress") = py::none(), py::arg("beat_timing") = py::none(),
        py::arg("options") = py::none(), py::arg("gesture_amount") = py::none(), samples_doc.c_str());
  static const std::string labels_doc =
      std::string("Label track at the model rate (e.g. edited by an artist) -> gestures, skipping the speech model.\n"
                  "beat_timing needs the speech: audio_samples [n] or [n][channels] at sample_rate. ") + kGeneratedDoc;
  m.def("generate_from_labels", [](const CoverbalModel& mo, const std::vector<int>& labels, double duration_s,
                                   const std::optional<double>& fps, const std::optional<std::uint64_t>& seed,
                                   const py::object& progress, const std::optional<bool>& beat_timing,
                                   const py::object& audio_samples, double sample_rate, const OptionalOptions& options) {
    const model::GenerateOptions o = generate_options(options, fps, seed, beat_timing);
    const Progress p = make_progress(progress);
    SampleArray a;
    model::Speech speech;
    const bool have_audio = !audio_samples.is_none();
    if (have_audio) {
      a = sample_array(audio_samples, "audio_samples");
      speech.samples = a.data.data();
      speech.frames = a.frames;
      speech.channels = a.channels;
      speech.rate = sample_rate;
      speech.name = "audio_samples";
    }
    model::Generated g;
    {
      py::gil_scoped_release nogil;
      g = model::generate_for_speech_labels(mo, labels, have_audio ? &speech : nullptr, duration_s, o, p);
    }
    return as_dict(g);
  }, py::arg("model"), py::arg("labels"), py::arg("duration_s") = 0.0, py::arg("fps") = py::none(),
        py::arg("seed") = py::none(), py::arg("progress") = py::none(), py::arg("beat_timing") = py::none(),
        py::arg("audio_samples") = py::none(), py::arg("sample_rate") = 0.0, py::arg("options") = py::none(),
        labels_doc.c_str());

  m.def("decode_synthesis", [](const CoverbalModel& mo, const Eigen::Ref<const RowMatrix>& latent,
                               const Eigen::Ref<const Eigen::VectorXd>& source, double fps, long frames,
                               const std::optional<std::string>& decoding) {
    synth::SynthesisResult r;
    r.latent = latent;
    r.source = source;
    const synth::Decoding d = decoding ? synth::parse_decoding(*decoding) : synth::kDefaultDecoding;
    const model::GpdmDecoder decoder(mo.gpdm);
    const synth::CaptureData capture = model::capture_data(mo);
    Eigen::MatrixXd poses;
    {
      py::gil_scoped_release nogil;
      poses = synth::decode_synthesis(decoder, r, d, capture, mo.fps, fps, frames);
    }
    return RowMatrix(poses);
  }, py::arg("model"), py::arg("latent"), py::arg("source"), py::arg("fps"), py::arg("frames"),
        py::arg("decoding") = py::none(),
        "A synthesized path (synthesize()'s latent [T][Q] and source [T] at the model rate) -> pose vectors\n"
        "[frames][D] at fps, as generate decodes it (decoding: one of DECODINGS, default the first; 'capture'\n"
        "needs a model with training_poses). synth/pose_decoding.h.");

  m.def("motion_from_poses", [](const CoverbalModel& mo, const Eigen::Ref<const RowMatrix>& poses, double fps) {
    if (poses.cols() != static_cast<Eigen::Index>(mo.layout().dimension()))
      throw py::value_error("poses have " + std::to_string(poses.cols()) + " columns; the model's pose vector has " +
                            std::to_string(mo.layout().dimension()));
    if (!(fps > 0) || !std::isfinite(fps)) throw py::value_error("fps must be > 0");
    return model::motion_from_poses(mo, poses, fps);
  }, py::arg("model"), py::arg("poses"), py::arg("fps"),
        "Pose vectors [M][D] in the model's layout (a StreamSession's poses, decode_synthesis') -> Motion on the\n"
        "training skeleton at fps (uncovered joints and the root translation from the model's base frame).");

  m.def("train_model", [](const std::vector<std::pair<std::string, std::string>>& takes,
                          const std::optional<model::TrainOptions>& options,
                          const py::object& log, const py::object& progress,
                          const std::shared_ptr<CoverbalModel>& keep_motion_from,
                          const std::shared_ptr<CoverbalModel>& keep_speech_from, const py::kwargs& overrides) {
    std::vector<model::TakeSpec> specs;
    for (const auto& [bvh, audio_path] : takes) specs.push_back({bvh, audio_path});
    model::TrainOptions o = settings_with(options, overrides);
    o.keep_motion_from = keep_motion_from.get();
    o.keep_speech_from = keep_speech_from.get();
    const Progress p = make_progress(progress);
    const auto log_fn = make_log(log);
    std::shared_ptr<CoverbalModel> out;
    {
      py::gil_scoped_release nogil;
      out = std::make_shared<CoverbalModel>(model::train_model(specs, o, log_fn, p));
    }
    return out;
  }, py::arg("takes"), py::arg("options") = py::none(), py::arg("log") = py::none(), py::arg("progress") = py::none(),
        py::arg("keep_motion_from") = nullptr, py::arg("keep_speech_from") = nullptr,
        "Trains a model from [(bvh, audio or '')] takes ('' = motion only). options: TrainOptions; keywords\n"
        "override its fields (gpdm=GpdmConfig(latent_dim=4), annotation=AnnotationConfig(scheme='activity'),\n"
        "gpdm_validation_poses=DEFAULT_EARLY_STOPPING_POSES for held-out early stopping, ...). keep_motion_from /\n"
        "keep_speech_from: train only the other half. Runs without the GIL; progress may return False to cancel\n"
        "(raises Cancelled, nothing returned).");
}

}  // namespace coverbal::python
