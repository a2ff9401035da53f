// SPDX-License-Identifier: GPL-3.0-or-later
// JSON forms of settings stored in model files (metadata "annotation", provenance). Internal to model/.
#pragma once

#include <nlohmann/json.hpp>

#include "motion/annotation.h"

namespace coverbal::model {

nlohmann::json annotation_json(const motion::AnnotationConfig& a);
// Models written before the activity scheme existed have no "scheme" key: they are wrist-height models.
// Throws nlohmann::json::exception or std::invalid_argument on bad content.
motion::AnnotationConfig parse_annotation_json(const nlohmann::json& a);

}  // namespace coverbal::model
