// SPDX-License-Identifier: GPL-3.0-or-later
// JSON forms of settings stored in model files (metadata "annotation", provenance). Internal to model/.
#pragma once

#include <nlohmann/json.hpp>

#include "audio/features.h"
#include "motion/annotation.h"

namespace coverbal::model {

nlohmann::json annotation_json(const motion::AnnotationConfig& a);
// Models written before the activity scheme existed have no "scheme" key: they are wrist-height models.
// Throws nlohmann::json::exception or std::invalid_argument on bad content.
motion::AnnotationConfig parse_annotation_json(const nlohmann::json& a);

// Every speech feature setting but fps (a model's rate is its own) and cache_seconds (memory, not meaning).
nlohmann::json feature_config_json(const audio::FeatureConfig& f);
// Keys that are absent keep the value of `base` (so settings added later read as they were before).
// Throws nlohmann::json::exception on wrong types.
audio::FeatureConfig parse_feature_config_json(const nlohmann::json& j, audio::FeatureConfig base);

}  // namespace coverbal::model
