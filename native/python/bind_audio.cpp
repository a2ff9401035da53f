// SPDX-License-Identifier: GPL-3.0-or-later
// Speech features (audio/features.h): settings, and the feature track as a dict.
#include <algorithm>
#include <memory>
#include <vector>

#include "audio/decode.h"
#include "audio/features.h"
#include "common/error.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

template <>
struct Fields<audio::FeatureStats> {
  static auto list() {
    using T = audio::FeatureStats;
    return std::make_tuple(field("mean", &T::mean), field("std", &T::stddev), field("count", &T::count));
  }
};
template <>
struct Fields<audio::TensenessCalibration> {
  static auto list() {
    using T = audio::TensenessCalibration;
    return std::make_tuple(field("log_naq_median", &T::log_naq_median), field("log_naq_scale", &T::log_naq_scale),
                           field("peak_slope_median", &T::peak_slope_median),
                           field("peak_slope_scale", &T::peak_slope_scale), field("frames", &T::frames));
  }
};
template <>
struct Fields<audio::AudioInfo> {
  static auto list() {
    using T = audio::AudioInfo;
    return std::make_tuple(field("sample_rate", &T::source_rate), field("channels", &T::channels),
                           field("frames", &T::source_frames), field("format", &T::format),
                           field("warnings", &T::warnings));
  }
};
template <>
struct Fields<audio::FeatureTrack> {
  static auto list() {
    using T = audio::FeatureTrack;
    return std::make_tuple(field("values", &T::values), field("normalized", &T::normalized),
                           field("speaking", &T::speaking), field("voiced", &T::voiced), field("f0", &T::f0_hz),
                           field("loudness_db", &T::loudness_db), field("fps", &T::fps),
                           field("duration_s", &T::duration_s), field("stats", &T::stats),
                           field("calibration", &T::calibration), field("source", &T::source),
                           field("analysis_frames", &T::analysis_frames), field("voiced_cycles", &T::voiced_cycles));
  }
};

namespace {

py::dict feature_track_dict(const audio::FeatureTrack& t) {
  py::dict d = as_dict(t);
  py::list names;
  for (const char* n : audio::FeatureTrack::names) names.append(n);
  d["names"] = names;
  return d;
}

audio::FeatureConfig feature_config(const std::optional<double>& fps, const std::optional<audio::FeatureConfig>& config,
                                    const py::kwargs& overrides) {
  audio::FeatureConfig c = settings_with(config, overrides);
  if (fps) c.fps = *fps;
  return c;
}

void bind_feature_settings(py::module_& m) {
  using audio::PitchConfig;
  bind_settings<PitchConfig>(m, "PitchConfig", "The f0 tracker (audio/pitch.h): YIN candidates + Viterbi")
      .def_readwrite("min_hz", &PitchConfig::min_hz)
      .def_readwrite("max_hz", &PitchConfig::max_hz)
      .def_readwrite("window_s", &PitchConfig::window_s)
      .def_readwrite("voicing_threshold", &PitchConfig::voicing_threshold)
      .def_readwrite("silence_threshold", &PitchConfig::silence_threshold)
      .def_readwrite("octave_cost", &PitchConfig::octave_cost)
      .def_readwrite("octave_jump_cost", &PitchConfig::octave_jump_cost)
      .def_readwrite("voiced_unvoiced_cost", &PitchConfig::voiced_unvoiced_cost);
  using audio::GlottalConfig;
  bind_settings<GlottalConfig>(m, "GlottalConfig", "Glottal inverse filtering for NAQ (audio/glottal.h)")
      .def_readwrite("vocal_tract_order", &GlottalConfig::vocal_tract_order, "0: round(rate / 1000) - 4")
      .def_readwrite("glottal_order", &GlottalConfig::glottal_order, "0: round(rate / 4000)")
      .def_readwrite("leak", &GlottalConfig::leak)
      .def_readwrite("periods", &GlottalConfig::periods)
      .def_readwrite("min_half_window_s", &GlottalConfig::min_half_window_s)
      .def_readwrite("gci_search", &GlottalConfig::gci_search);
  using audio::TensenessCalibration;
  bind_settings<TensenessCalibration>(m, "TensenessCalibration",
                                      "A speaker's tenseness calibration (as a track's 'calibration' dict)")
      .def_readwrite("log_naq_median", &TensenessCalibration::log_naq_median)
      .def_readwrite("log_naq_scale", &TensenessCalibration::log_naq_scale)
      .def_readwrite("peak_slope_median", &TensenessCalibration::peak_slope_median)
      .def_readwrite("peak_slope_scale", &TensenessCalibration::peak_slope_scale)
      .def_readwrite("frames", &TensenessCalibration::frames);
  using audio::FeatureConfig;
  bind_settings<FeatureConfig>(m, "FeatureConfig", "Speech feature settings (audio/features.h, docs/features.md)")
      .def_readwrite("fps", &FeatureConfig::fps, "motion frame rate of the output rows")
      .def_readwrite("analysis_rate", &FeatureConfig::analysis_rate, "Hz; everything is resampled to this")
      .def_readwrite("hop_s", &FeatureConfig::hop_s, "analysis frame step")
      .def_readwrite("cache_seconds", &FeatureConfig::cache_seconds, "decoded audio kept for the second pass")
      .def_readwrite("pitch", &FeatureConfig::pitch)
      .def_readwrite("glottal", &FeatureConfig::glottal)
      .def_readwrite("energy_window_s", &FeatureConfig::energy_window_s)
      .def_readwrite("energy_floor_db", &FeatureConfig::energy_floor_db)
      .def_readwrite("slope_half_frames", &FeatureConfig::slope_half_frames)
      .def_readwrite("stationarity_bands", &FeatureConfig::stationarity_bands)
      .def_readwrite("activity_range_db", &FeatureConfig::activity_range_db)
      .def_readwrite("activity_snr_db", &FeatureConfig::activity_snr_db)
      .def_readwrite("activity_headroom_db", &FeatureConfig::activity_headroom_db)
      .def_readwrite("min_voiced_s", &FeatureConfig::min_voiced_s)
      .def_readwrite("gap_fill_s", &FeatureConfig::gap_fill_s)
      .def_readwrite("hangover_s", &FeatureConfig::hangover_s)
      .def_readwrite("tenseness_width", &FeatureConfig::tenseness_width)
      .def_readwrite("use_given_calibration", &FeatureConfig::use_given_calibration,
                     "True: use `calibration` (e.g. a speaker's), False: fit per utterance")
      .def_readwrite("calibration", &FeatureConfig::calibration)
      .def_readwrite("min_calibration_frames", &FeatureConfig::min_calibration_frames)
      .def_readwrite("min_log_naq_scale", &FeatureConfig::min_log_naq_scale)
      .def_readwrite("min_peak_slope_scale", &FeatureConfig::min_peak_slope_scale);
}

constexpr const char* kTrackDoc =
    "Row k stands for time k/fps; T = ceil(duration * fps). Returns a dict: values [T][9] (columns `names`, the\n"
    "paper's order, 0 where not speaking), normalized [T][9], speaking [T], voiced [T], f0 [T] (tracker, 0\n"
    "unvoiced), loudness_db [T] (ungated), stats {mean, std, count}, calibration (tenseness), source, fps,\n"
    "duration_s. config: FeatureConfig; keywords override its fields (fps also positionally).\n"
    "progress(fraction, stage) may return False to cancel (raises Cancelled). See docs/features.md.";

}  // namespace

void bind_audio(py::module_& m) {
  bind_feature_settings(m);
  // Largest |sample| accepted from a file or an array (full scale is 1; beyond this it is not audio).
  m.attr("MAX_SAMPLE_MAGNITUDE") = static_cast<double>(audio::kMaxSampleMagnitude);
  // pybind11 keeps the pointer: the texts live as long as the module.
  static const std::string file_doc =
      std::string("Speech features of an audio file (any format libsndfile reads), one row per motion frame.\n") +
      kTrackDoc;
  static const std::string samples_doc =
      std::string("As compute_features, for samples in memory: [n] (mono) or [n][channels] (rows are sample\n"
                  "frames, mixed down), any real dtype, at sample_rate Hz (resampled to 16 kHz), every sample\n"
                  "finite and within +-MAX_SAMPLE_MAGNITUDE (InputError naming the sample otherwise). For\n"
                  "formats decoded elsewhere, e.g. Blender's aud.\n") +
      kTrackDoc;
  m.def(
      "compute_features",
      [](const std::string& path, const std::optional<double>& fps, const py::object& progress,
         const std::optional<audio::FeatureConfig>& config, const py::kwargs& overrides) {
        const audio::FeatureConfig c = feature_config(fps, config, overrides);
        const Progress p = make_progress(progress);
        audio::FeatureTrack t;
        {
          py::gil_scoped_release release;
          t = audio::compute_features_file(path, c, p);
        }
        return feature_track_dict(t);
      },
      py::arg("path"), py::arg("fps") = py::none(), py::arg("progress") = py::none(), py::arg("config") = py::none(),
      file_doc.c_str());
  m.def(
      "compute_features_samples",
      [](const py::object& samples, double sample_rate, const std::optional<double>& fps, const py::object& progress,
         const std::optional<audio::FeatureConfig>& config, const py::kwargs& overrides) {
        const SampleArray a = sample_array(samples, "samples");
        const audio::FeatureConfig c = feature_config(fps, config, overrides);
        const Progress p = make_progress(progress);
        audio::FeatureTrack t;
        {
          py::gil_scoped_release release;
          t = audio::compute_features_samples(a.data.data(), a.frames, a.channels, sample_rate, c, p);
        }
        return feature_track_dict(t);
      },
      py::arg("samples"), py::arg("sample_rate"), py::arg("fps") = py::none(), py::arg("progress") = py::none(),
      py::arg("config") = py::none(),
      samples_doc.c_str());
  m.def(
      "audio_file_info",
      [](const std::string& path) {
        std::unique_ptr<audio::SampleSource> source;
        {
          py::gil_scoped_release release;
          source = audio::open_file_source(path, audio::FeatureConfig{}.analysis_rate);
        }
        return as_dict(source->info());
      },
      py::arg("path"),
      "What an audio file holds, read from its header without decoding it: {sample_rate, channels, frames,\n"
      "format, warnings} (warnings: e.g. data shorter than the header says, with how much is there). Raises\n"
      "InputError naming the file for a missing, unreadable or non-audio file, or one libsndfile cannot open.");
  m.def(
      "read_audio",
      [](const std::string& path, double sample_rate) {
        std::vector<float> samples;
        {
          py::gil_scoped_release release;
          auto source = audio::open_file_source(path, sample_rate);
          if (source->info().source_frames <= 0) throw InputError(path, "audio holds no samples");
          samples = audio::read_all(*source);
        }
        py::array_t<float> out(static_cast<py::ssize_t>(samples.size()));
        std::copy(samples.begin(), samples.end(), out.mutable_data());
        return py::make_tuple(out, sample_rate);
      },
      py::arg("path"), py::arg("sample_rate") = 16000.0,
      "(samples float32 [N] mono, sample_rate): the whole file decoded by libsndfile (WAV, AIFF, FLAC, Ogg, MP3,\n"
      "...), channels averaged, resampled to sample_rate. For Blenders without audaspace's Python module. Raises\n"
      "InputError naming the file for a missing, unreadable, empty or non-audio file, or a non-finite sample.");
}

}  // namespace coverbal::python
