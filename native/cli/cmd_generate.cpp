// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal generate MODEL SPEECH -o OUT.bvh: speech in, gesture motion out (the whole pipeline).
#include <algorithm>
#include <cmath>
#include <ostream>

#include "audio/decode.h"
#include "cli/args.h"
#include "cli/command.h"
#include "cli/labels_csv.h"
#include "cli/progress_display.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "crf/model.h"
#include "model/generation.h"
#include "motion/bvh.h"

namespace coverbal::cli {
namespace {

int run(const Args& args, Io& io) {
  const auto& pos = args.positionals();
  const bool labels_in = args.has("labels-in");
  if (pos.empty() || pos.size() > 2 || (pos.size() == 1 && !labels_in)) throw UsageError("expected MODEL and SPEECH");
  if (!args.has("output")) throw UsageError("-o OUT.bvh is required");
  model::GenerateOptions opt;
  opt.fps = args.get_double("fps", opt.fps);
  if (!(opt.fps > 0 && opt.fps <= 1000)) throw UsageError("--fps must be in (0, 1000]");
  const long long seed = args.get_int("seed", static_cast<long long>(opt.synthesis.seed));
  if (seed < 0) throw UsageError("--seed must be >= 0");
  opt.synthesis.seed = static_cast<std::uint64_t>(seed);
  opt.synthesis.beat_timing = args.has("beat-timing");
  if (args.has("decoding")) {
    try {
      opt.decoding = synth::parse_decoding(args.get("decoding"));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--decoding: ") + e.what());
    }
  }
  if (args.has("gesture-amount")) {
    if (labels_in) throw UsageError("--gesture-amount shifts the speech model's labels: it has no effect with --labels-in");
    opt.gesture_amount = args.get_double("gesture-amount", 0);
    try {
      crf::check_gesture_amount(opt.gesture_amount);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--") + e.what());
    }
  }

  ProgressDisplay display(progress_mode(args), io);
  const model::CoverbalModel m = model::CoverbalModel::load(pos[0]);
  model::Generated g;
  if (labels_in) {
    const std::string& labels_path = args.get("labels-in");
    const std::vector<int> labels = read_labels_csv(labels_path);
    if (opt.synthesis.beat_timing && pos.size() != 2)
      throw UsageError("--beat-timing with --labels-in needs SPEECH (the timing comes from it)");
    model::Speech speech;
    if (pos.size() == 2) speech.path = pos[1];
    try {
      g = model::generate_for_speech_labels(m, labels, pos.size() == 2 ? &speech : nullptr, 0, opt, display.sink());
    } catch (const std::invalid_argument& e) {
      throw InputError(labels_path, e.what());
    }
  } else {
    if (!m.has_speech_model)
      throw InputError(pos[0], "model has no speech model (trained from motion only); pass --labels-in");
    g = model::generate_from_file(m, pos[1], opt, display.sink());
  }
  display.finish();
  for (const std::string& w : g.warnings) io.err << "warning: " << w << "\n";
  motion::write_bvh(args.get("output"), g.motion);
  if (args.has("labels-out"))
    write_file_atomically(args.get("labels-out"), format_labels_csv(g.labels, m.fps, m.label_names, g.marginals));
  std::vector<long> count(m.label_names.size(), 0);
  for (int l : g.labels) ++count[static_cast<size_t>(l)];
  io.out << "wrote " << args.get("output") << ": " << g.motion.frames() << " frames at " << opt.fps << " fps ("
         << g.duration_s << " s);";
  for (size_t k = 0; k < count.size(); ++k)
    io.out << (k ? "," : "") << " " << std::lround(100.0 * count[k] / std::max<size_t>(1, g.labels.size())) << "% "
           << m.label_names[k];
  io.out << "\n";
  return kOk;
}

const CommandRegistration reg({
    "generate",
    "speech in, gesture BVH out",
    "MODEL SPEECH.(wav|flac|ogg|mp3) -o OUT.bvh [--fps 30] [--seed N] [--labels-out labels.csv]\n"
    "                         [--labels-in edited.csv] [--beat-timing] [--gesture-amount X] [--decoding D]",
    "Labels the speech gesture/non-gesture with the model's CRF, picks and joins motion segments in the\n"
    "GPDM latent space and writes the motion, as long as the audio, on the training skeleton. With\n"
    "--labels-in the speech model is skipped (SPEECH then only sets the duration and may be left out).",
    {
        {"output", 'o', true, false, "BVH file to write (atomically)", "OUT.bvh"},
        {"fps", 0, true, false, "output frame rate, any (default 30; e.g. 24, 29.97, 60)", "FPS"},
        {"seed", 0, true, false, "variation seed (same seed, same motion; default 0)", "N"},
        {"labels-out", 0, true, false, "write the gesture label track (with CRF confidences) as CSV", "labels.csv"},
        {"labels-in", 0, true, false, "use this (edited) label track instead of the speech model", "edited.csv"},
        {"beat-timing", 0, false, false, "re-time each motion segment (bounded, monotone) so its wrist speed follows "
                                         "the speech's loudness (docs/synthesis.md)", ""},
        {"gesture-amount", 0, true, false, "more (up to 1) or fewer (down to -1) gesture frames than the speech "
                                           "model's own decision (0; a bias on its gesture labels, crf/model.h)", "X"},
        {"decoding", 0, true, false,
         "how poses come from the motion model: " + synth::decoding_names(", ") +
             " (default " + synth::decoding_name(synth::kDefaultDecoding) +
             ": the pieces play the captured training frames, transitions are joined to them; gp-mean: the "
             "paper's GP mean for every frame; synth/pose_decoding.h)",
         "D"},
        progress_option(),
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
