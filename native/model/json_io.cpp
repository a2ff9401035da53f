// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/json_io.h"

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
  if (a.contains("scheme")) c.scheme = motion::parse_annotation_scheme(a.at("scheme").get<std::string>());
  c.threshold = a.at("threshold").get<double>();
  c.left_wrist = a.at("left_wrist").get<std::string>();
  c.right_wrist = a.at("right_wrist").get<std::string>();
  c.up_axis = a.at("up_axis").get<int>();
  if (a.contains("activity")) {
    const json& v = a.at("activity");
    c.activity.speed_thresholds = v.at("speed_thresholds").get<std::vector<double>>();
    c.activity.smoothing_s = v.at("smoothing_s").get<double>();
    c.activity.hysteresis = v.at("hysteresis").get<double>();
    c.activity.min_run_s = v.at("min_run_s").get<double>();
    c.activity.raised_is_active = v.at("raised_is_active").get<bool>();
  }
  c.check();
  return c;
}

}  // namespace coverbal::model
