// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal info MODEL: what a model file holds and where it came from.
#include <ostream>

#include <nlohmann/json.hpp>

#include "cli/args.h"
#include "cli/command.h"
#include "model/coverbal_model.h"

namespace coverbal::cli {
namespace {

// What the speech half heard in training, from the provenance (following a kept speech half to its own).
std::string augmentation_of(const nlohmann::json& prov) {
  const nlohmann::json* p = &prov;
  while (p->contains("speech_from") && (*p)["speech_from"].is_object()) p = &(*p)["speech_from"];
  if (p->contains("augment") && (*p)["augment"].is_object())
    return (*p)["augment"].value("copies", std::string("none")) + " (seed " +
           std::to_string((*p)["augment"].value("seed", 0ull)) + ")";
  return "none recorded (trained before augmentation existed)";
}

int run(const Args& args, Io& io) {
  if (args.positionals().size() != 1) throw UsageError("expected one model file");
  const std::string path = args.positionals()[0];
  const model::CoverbalModel m = model::CoverbalModel::load(path);
  const auto prov = nlohmann::json::parse(m.provenance_json);
  if (args.has("json")) {
    io.out << prov.dump(2) << "\n";
    return kOk;
  }
  io.out << "model: " << path << "\n"
            << "format version: " << model::kModelFormatVersion << "\n"
            << "skeleton: " << m.base.skeleton.real_joints().size() << " joints, pose vector " << m.layout().dimension()
            << "-D over " << m.pose_joints.size() << " joints\n"
            << "frame rate: " << m.fps << " fps\n"
            << "labels:";
  for (const auto& n : m.label_names) io.out << " " << n;
  io.out << "\nmotion model: GPDM, " << m.gpdm.X.rows() << " frames, Q = " << m.gpdm.latent_dim() << ", "
            << (m.gpdm.inducing.rows() ? "sparse (" + std::to_string(m.gpdm.inducing.rows()) + " inducing points)" : std::string("dense"))
            << ", " << m.segments.segments.size() << " segments\n"
            << "speech model: " << (m.has_speech_model ? "CRF (" + std::to_string(m.crf.state_weights.rows()) + " state features)" : std::string("none (motion only)")) << "\n"
            << "speech augmentation: " << (m.has_speech_model ? augmentation_of(prov) : std::string("-")) << "\n"
            << "trained: " << prov.value("date", "?") << " by " << prov.value("tool", "?") << "\n";
  if (prov.contains("files"))
    for (const auto& f : prov["files"]) {
      io.out << "  " << f.value("bvh", "") << " (sha256 " << f.value("bvh_sha256", "").substr(0, 12) << ")";
      if (f.contains("audio")) io.out << " + " << f.value("audio", "") << " (sha256 " << f.value("audio_sha256", "").substr(0, 12) << ")";
      io.out << "\n";
    }
  return kOk;
}

const CommandRegistration reg({
    "info",
    "describe a model file (contents, provenance)",
    "MODEL [--json]",
    "Prints what a model file holds (skeleton, rate, labels, motion and speech models) and where it came from\n"
    "(training files with their SHA-256, date, tool version).",
    {{"json", 0, false, false, "print the provenance as JSON only", ""}},
    &run,
});

}  // namespace
}  // namespace coverbal::cli
