// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal generate MODEL SPEECH -o OUT.bvh: speech in, gesture motion out (the whole pipeline).
#include <cmath>
#include <iostream>

#include "audio/decode.h"
#include "audio/features.h"
#include "cli/args.h"
#include "cli/command.h"
#include "cli/labels_csv.h"
#include "cli/progress_display.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "model/coverbal_model.h"
#include "motion/bvh.h"

namespace coverbal::cli {
namespace {

int run(const std::vector<std::string>& argv) {
  const std::vector<OptionSpec> specs = {
      {"output", 'o', true, false, "BVH file to write (atomically)", "OUT.bvh"},
      {"fps", 0, true, false, "output frame rate, any (default 30; e.g. 24, 29.97, 60)", "FPS"},
      {"seed", 0, true, false, "variation seed (same seed, same motion; default 0)", "N"},
      {"labels-out", 0, true, false, "write the gesture label track (with CRF confidences) as CSV", "labels.csv"},
      {"labels-in", 0, true, false, "use this (edited) label track instead of the speech model", "edited.csv"},
      {"beat-timing", 0, false, false, "re-time each motion segment (bounded, monotone) so its wrist speed follows "
                                       "the speech's loudness (docs/synthesis.md)", ""},
      {"progress", 0, true, false, "auto, text, json or none", "MODE"},
  };
  Args args(argv, specs);
  if (args.help()) {
    std::cout << "usage: coverbal generate MODEL SPEECH.(wav|flac|ogg|mp3) -o OUT.bvh [--fps 30] [--seed N]\n"
                 "                         [--labels-out labels.csv] [--labels-in edited.csv] [--beat-timing]\n\n"
                 "Labels the speech gesture/non-gesture with the model's CRF, picks and joins motion segments in\n"
                 "the GPDM latent space and writes the motion, as long as the audio, on the training skeleton.\n"
                 "With --labels-in the speech model is skipped (SPEECH then only sets the duration and may be\n"
                 "left out).\n\n"
              << Args::describe(specs);
    return kOk;
  }
  const auto& pos = args.positionals();
  const bool labels_in = args.has("labels-in");
  if (pos.empty() || pos.size() > 2 || (pos.size() == 1 && !labels_in))
    throw UsageError("expected MODEL and SPEECH");
  if (!args.has("output")) throw UsageError("-o OUT.bvh is required");
  const double fps = args.get_double("fps", 30.0);
  if (!(fps > 0 && fps <= 1000)) throw UsageError("--fps must be in (0, 1000]");
  const long seed = args.get_int("seed", 0);
  if (seed < 0) throw UsageError("--seed must be >= 0");

  ProgressDisplay display(parse_progress_mode(args.get("progress", "auto")));
  const model::CoverbalModel m = model::CoverbalModel::load(pos[0]);
  model::GenerateOptions opt;
  opt.fps = fps;
  opt.synthesis.seed = static_cast<std::uint64_t>(seed);
  opt.synthesis.beat_timing = args.has("beat-timing");
  model::Generated g;
  if (labels_in) {
    const std::vector<int> labels = read_labels_csv(args.get("labels-in"));
    double duration = 0;
    audio::FeatureTrack ft;
    if (opt.synthesis.beat_timing) {
      if (pos.size() != 2) throw UsageError("--beat-timing with --labels-in needs SPEECH (the timing comes from it)");
      audio::FeatureConfig fc;
      fc.fps = m.fps;
      ft = audio::compute_features_file(pos[1], fc, display.sink().sub(0.0, 0.4));
    }
    if (pos.size() == 2) {
      // Only the duration is needed: read the header, not the features.
      duration = audio::open_file_source(pos[1], 16000)->info().duration_s();
      const long expected = static_cast<long>(std::ceil(duration * m.fps - 1e-9));
      if (std::abs(expected - static_cast<long>(labels.size())) > 1)
        throw InputError(args.get("labels-in"), std::to_string(labels.size()) + " label rows, but " + pos[1] + " needs " +
                                                    std::to_string(expected) + " at " + std::to_string(m.fps) + " fps");
    }
    try {
      g = model::generate_from_labels(m, labels, duration, opt, display.sink(), opt.synthesis.beat_timing ? &ft : nullptr);
    } catch (const std::invalid_argument& e) {
      throw InputError(args.get("labels-in"), e.what());
    }
  } else {
    if (!m.has_speech_model)
      throw InputError(pos[0], "model has no speech model (trained from motion only); pass --labels-in");
    audio::FeatureConfig fc;
    fc.fps = m.fps;
    const Progress sink = display.sink();
    const audio::FeatureTrack ft = audio::compute_features_file(pos[1], fc, sink.sub(0.0, 0.4));
    if (ft.values.rows() == 0) throw InputError(pos[1], "audio holds no samples");
    g = model::generate_from_features(m, ft, opt, sink.sub(0.4, 1.0));
  }
  display.finish();
  motion::write_bvh(args.get("output"), g.motion);
  if (args.has("labels-out"))
    write_file_atomically(args.get("labels-out"), format_labels_csv(g.labels, m.fps, m.label_names, g.marginals));
  std::vector<long> count(m.label_names.size(), 0);
  for (int l : g.labels) ++count[static_cast<size_t>(l)];
  std::cout << "wrote " << args.get("output") << ": " << g.motion.frames() << " frames at " << fps << " fps ("
            << g.duration_s << " s);";
  for (size_t k = 0; k < count.size(); ++k)
    std::cout << (k ? "," : "") << " " << std::lround(100.0 * count[k] / std::max<size_t>(1, g.labels.size())) << "% "
              << m.label_names[k];
  std::cout << "\n";
  return kOk;
}

const CommandRegistration reg({"generate", "speech in, gesture BVH out", run});

}  // namespace
}  // namespace coverbal::cli
