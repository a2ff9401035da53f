// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/json_io.h"

#include "model/json_value.h"

namespace coverbal::model {

using json = nlohmann::json;

json annotation_json(const motion::AnnotationConfig& a) {
  return {{"scheme", motion::annotation_scheme_name(a.scheme)},
          {"threshold", a.threshold},
          {"left_wrist", a.left_wrist},
          {"right_wrist", a.right_wrist},
          {"up_axis", a.up_axis},
          {"activity",
           {{"speed_thresholds", a.activity.speed_thresholds},
            {"smoothing_s", a.activity.smoothing_s},
            {"hysteresis", a.activity.hysteresis},
            {"min_run_s", a.activity.min_run_s},
            {"raised_is_active", a.activity.raised_is_active}}}};
}

motion::AnnotationConfig parse_annotation_json(const json& a) {
  motion::AnnotationConfig c;
  if (a.contains("scheme")) c.scheme = motion::parse_annotation_scheme(json_value<std::string>(a, "scheme"));
  c.threshold = json_value<double>(a, "threshold");
  c.left_wrist = json_value<std::string>(a, "left_wrist");
  c.right_wrist = json_value<std::string>(a, "right_wrist");
  c.up_axis = json_value<int>(a, "up_axis");
  if (a.contains("activity")) {
    const json& v = a.at("activity");
    c.activity.speed_thresholds = json_value<std::vector<double>>(v, "speed_thresholds");
    c.activity.smoothing_s = json_value<double>(v, "smoothing_s");
    c.activity.hysteresis = json_value<double>(v, "hysteresis");
    c.activity.min_run_s = json_value<double>(v, "min_run_s");
    c.activity.raised_is_active = json_value<bool>(v, "raised_is_active");
  }
  c.check();
  return c;
}

// One table of (key, member) for the JSON form in both directions.
namespace {

template <class F>
void each_feature_field(audio::FeatureConfig& c, F&& f) {
  f("analysis_rate", c.analysis_rate);
  f("hop_s", c.hop_s);
  f("pitch.min_hz", c.pitch.min_hz);
  f("pitch.max_hz", c.pitch.max_hz);
  f("pitch.window_s", c.pitch.window_s);
  f("pitch.voicing_threshold", c.pitch.voicing_threshold);
  f("pitch.silence_threshold", c.pitch.silence_threshold);
  f("pitch.octave_cost", c.pitch.octave_cost);
  f("pitch.octave_jump_cost", c.pitch.octave_jump_cost);
  f("pitch.voiced_unvoiced_cost", c.pitch.voiced_unvoiced_cost);
  f("glottal.vocal_tract_order", c.glottal.vocal_tract_order);
  f("glottal.glottal_order", c.glottal.glottal_order);
  f("glottal.leak", c.glottal.leak);
  f("glottal.periods", c.glottal.periods);
  f("glottal.min_half_window_s", c.glottal.min_half_window_s);
  f("glottal.gci_search", c.glottal.gci_search);
  f("energy_window_s", c.energy_window_s);
  f("energy_floor_db", c.energy_floor_db);
  f("slope_half_frames", c.slope_half_frames);
  f("stationarity_bands", c.stationarity_bands);
  f("activity_range_db", c.activity_range_db);
  f("activity_snr_db", c.activity_snr_db);
  f("activity_headroom_db", c.activity_headroom_db);
  f("min_voiced_s", c.min_voiced_s);
  f("gap_fill_s", c.gap_fill_s);
  f("hangover_s", c.hangover_s);
  f("tenseness_width", c.tenseness_width);
  f("use_given_calibration", c.use_given_calibration);
  f("calibration.log_naq_median", c.calibration.log_naq_median);
  f("calibration.log_naq_scale", c.calibration.log_naq_scale);
  f("calibration.peak_slope_median", c.calibration.peak_slope_median);
  f("calibration.peak_slope_scale", c.calibration.peak_slope_scale);
  f("calibration.frames", c.calibration.frames);
  f("min_calibration_frames", c.min_calibration_frames);
  f("min_log_naq_scale", c.min_log_naq_scale);
  f("min_peak_slope_scale", c.min_peak_slope_scale);
}

}  // namespace

json feature_config_json(const audio::FeatureConfig& f) {
  json out = json::object();
  audio::FeatureConfig c = f;
  each_feature_field(c, [&](const char* key, auto& value) { out[key] = value; });
  return out;
}

audio::FeatureConfig parse_feature_config_json(const json& j, audio::FeatureConfig base) {
  each_feature_field(base, [&](const char* key, auto& value) {
    if (j.contains(key)) value = json_value<std::decay_t<decltype(value)>>(j, key);
  });
  return base;
}

}  // namespace coverbal::model
