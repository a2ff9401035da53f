// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal train: learn a model (CRF speech->annotation, GPDM annotation->motion) from mocap + speech takes.
#include <cctype>
#include <ostream>
#include <sstream>
#include <string>

#include "cli/args.h"
#include "cli/command.h"
#include "cli/progress_display.h"
#include "model/training.h"
#include "motion/annotation.h"

namespace coverbal::cli {
namespace {

std::vector<double> number_list(const std::string& text) {
  std::vector<double> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    size_t used = 0;
    const double v = std::stod(item, &used);
    if (used != item.size()) throw std::invalid_argument("'" + item + "' is not a number");
    out.push_back(v);
  }
  return out;
}

// Where BVH:AUDIO splits: the last ':'; on Windows the last one that does not begin a drive ("C:\\", "d:/"), so
// that "C:\\takes\\a.bvh:C:\\takes\\a.wav" splits between the two files (elsewhere "a:/data/a.wav" is the BVH file
// "a" and the audio "/data/a.wav").
size_t take_separator(const std::string& t) {
#if !defined(_WIN32)
  return t.rfind(':');
#else
  for (size_t p = t.rfind(':'); p != std::string::npos && p > 0; p = t.rfind(':', p - 1)) {
    const bool drive = p >= 1 && std::isalpha(static_cast<unsigned char>(t[p - 1])) && (p == 1 || t[p - 2] == ':') &&
                       p + 1 < t.size() && (t[p + 1] == '\\' || t[p + 1] == '/');
    if (!drive) return p;
    if (p == 1) break;
  }
  return std::string::npos;
#endif
}

int run(const Args& args, Io& io) {
  if (!args.positionals().empty()) throw UsageError("unexpected argument '" + args.positionals()[0] + "'");
  if (!args.has("output")) throw UsageError("-o MODEL is required");
  std::vector<model::TakeSpec> takes;
  for (const auto& t : args.all("take")) {
    const auto colon = take_separator(t);
    if (colon == std::string::npos || colon == 0 || colon + 1 == t.size())
      throw UsageError("--take expects BVH:AUDIO, got '" + t + "'");
    takes.push_back({t.substr(0, colon), t.substr(colon + 1)});
  }
  for (const auto& m : args.all("motion-only")) takes.push_back({m, ""});
  if (takes.empty()) throw UsageError("give at least one --take or --motion-only");

  model::TrainOptions opt;
  opt.fps = args.get_double("fps", opt.fps);
  opt.gpdm.latent_dim = static_cast<int>(args.get_int("latent-dim", opt.gpdm.latent_dim));
  opt.gpdm.lbfgs.max_iterations = static_cast<int>(args.get_int("iterations", opt.gpdm.lbfgs.max_iterations));
  opt.gpdm.inducing_points = static_cast<int>(args.get_int("inducing", opt.gpdm.inducing_points));
  if (args.has("inducing") && opt.gpdm.inducing_points < 0) throw UsageError("--inducing expects M >= 0 (0: dense)");
  opt.gpdm_validation_poses = static_cast<int>(args.get_int("early-stopping", 0));
  if (opt.gpdm_validation_poses < 0) throw UsageError("--early-stopping expects a pose count >= 0");
  opt.annotation.threshold = args.get_double("threshold", opt.annotation.threshold);
  try {
    if (args.has("annotation")) opt.annotation.scheme = motion::parse_annotation_scheme(args.get("annotation"));
    if (args.has("activity-thresholds")) opt.annotation.activity.speed_thresholds = number_list(args.get("activity-thresholds"));
    opt.annotation.check();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--annotation/--activity-thresholds: ") + e.what());
  }
  opt.crf.observation.context = static_cast<int>(args.get_int("crf-context", opt.crf.observation.context));
  opt.crf.observation.lag = static_cast<int>(args.get_int("crf-lag", opt.crf.observation.lag));
  opt.crf.l2 = args.get_double("crf-l2", opt.crf.l2);
  try {
    if (args.has("crf-input")) opt.crf_input = model::parse_crf_input(args.get("crf-input"));
    if (args.has("augment")) opt.augment = audio::AugmentConfig::parse(args.get("augment"));
    const long seed = args.get_int("augment-seed", static_cast<long>(opt.augment.seed));
    if (seed < 0) throw UsageError("--augment-seed expects N >= 0");
    opt.augment.seed = static_cast<uint64_t>(seed);
    opt.gpdm.check();
    opt.crf.check();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  model::CoverbalModel keep_motion, keep_speech;
  if (args.has("keep-motion-from")) {
    keep_motion = model::CoverbalModel::load(args.get("keep-motion-from"));
    opt.keep_motion_from = &keep_motion;
  }
  if (args.has("keep-speech-from")) {
    keep_speech = model::CoverbalModel::load(args.get("keep-speech-from"));
    opt.keep_speech_from = &keep_speech;
  }
  ProgressDisplay display(progress_mode(args), io);
  const model::CoverbalModel m =
      model::train_model(takes, opt, [&](const std::string& line) { display.log(line); }, display.sink());
  display.finish();
  m.save(args.get("output"));
  io.out << "wrote " << args.get("output") << "\n";
  return kOk;
}

// A default as the help shows it: 15, 0.25 (shortest form, no trailing zeros).
std::string number_text(double value) {
  std::ostringstream os;
  os << value;
  return os.str();
}

std::string inducing_help() {
  using gp::GpdmConfig;
  return "sparse GPDM with M inducing points, 0 = dense (default: dense up to " +
         std::to_string(GpdmConfig::kDenseFrameLimit) + " frames, else " +
         std::to_string(GpdmConfig::kSparseInducingPoints) + ")";
}

std::string augment_help() {
  const std::string standard = audio::AugmentConfig::standard().spec(), fallback = model::TrainOptions().augment.spec();
  return "speech model also trained on degraded copies of every take: 'none', 'standard' (" + standard +
         ") or a comma list of " + audio::degradation_kinds() + " (default " +
         (fallback == standard ? std::string("standard") : fallback) + ")";
}

const CommandRegistration reg({
    "train",
    "train a model from BVH + speech takes",
    "--take A.bvh:A.wav [--take ...] [--motion-only C.bvh] [--latent-dim Q] [--fps FPS] -o MODEL",
    "Trains both mappings of Chiu & Marsella (2014): a CRF from speech features to gesture labels, and a\n"
    "GPDM of the motion with its latent predictors and segment table. Ctrl-C stops cleanly and writes\n"
    "nothing.",
    {
        {"take", 0, true, true, "aligned motion and speech, BVH:AUDIO", "A.bvh:A.wav"},
        {"motion-only", 0, true, true, "motion without speech (trains the motion model only)", "C.bvh"},
        {"keep-motion-from", 0, true, false, "reuse this model's motion half; train only the speech model", "MODEL"},
        {"keep-speech-from", 0, true, false, "reuse this model's speech half; train only the motion model", "MODEL"},
        {"latent-dim", 0, true, false,
         "GPDM latent dimension Q (default " + std::to_string(gp::GpdmConfig{}.latent_dim) + ", the paper's)", "Q"},
        {"fps", 0, true, false, "model frame rate (default " + number_text(model::TrainOptions{}.fps) + ", the paper's)",
         "FPS"},
        {"inducing", 0, true, false, inducing_help(), "M"},
        {"iterations", 0, true, false,
         "GPDM L-BFGS iterations (default " + std::to_string(gp::GpdmConfig{}.lbfgs.max_iterations) + ")", "N"},
        {"early-stopping", 0, true, false,
         "GPDM held-out early stopping on up to N poses between training frames (e.g. " +
             std::to_string(model::kDefaultEarlyStoppingPoses) +
             "; checked every 10 iterations, stops after 5 checks without a 0.1 % gain; default 0 = off)", "N"},
        {"threshold", 0, true, false,
         "annotation wrist-lift threshold (default " + number_text(motion::AnnotationConfig{}.threshold) + ")", "X"},
        {"annotation", 0, true, false, "annotation scheme: " + motion::annotation_scheme_names() + " (default " +
                                           motion::annotation_schemes().front().name + ")", "SCHEME"},
        {"activity-thresholds", 0, true, false, "activity scheme: ascending wrist-speed level boundaries in arm "
                                                "lengths/s (default 0.2,0.75: 3 labels)", "A,B,..."},
        {"crf-context", 0, true, false, "CRF context window +-w frames", "W"},
        {"crf-lag", 0, true, false, "CRF lag in frames (labels look at features this much earlier)", "L"},
        {"crf-l2", 0, true, false, "CRF L2 weight", "X"},
        {"crf-input", 0, true, false, "CRF input: " + model::crf_input_names() + " (the first is the default)", "KIND"},
        {"augment", 0, true, false, augment_help(), "SPEC"},
        {"augment-seed", 0, true, false, "seed of the augmented copies (default 0)", "N"},
        progress_option(),
        {"output", 'o', true, false, "model file to write (written atomically)", "MODEL"},
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
