// SPDX-License-Identifier: GPL-3.0-or-later
// The bundled data the streaming tests run on: the demo model (loaded once) and the committed jfk.flac.
#pragma once

#include <string>
#include <vector>

#include "audio/decode.h"
#include "model/coverbal_model.h"
#include "test_support.h"

namespace coverbal::testing {

inline const model::CoverbalModel& demo() {
  static const model::CoverbalModel model = model::CoverbalModel::load(source_dir() + "/addon/coverbal/models/demo.cvb");
  return model;
}

// jfk.flac's samples at `rate` Hz, mono.
inline std::vector<float> jfk(double rate) {
  auto source = audio::open_file_source(source_dir() + "/assets/speech/jfk.flac", rate);
  return audio::read_all(*source);
}

}  // namespace coverbal::testing
