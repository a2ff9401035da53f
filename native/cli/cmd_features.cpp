// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal features SPEECH [--fps 15] [-o features.csv] [--plot features.png]
// Speech features per motion frame (docs/features.md) as CSV; optional plot of waveform, f0, energy, NAQ,
// tenseness and speech activity on one time axis (scripts/plots/features.py).
#include <algorithm>
#include <filesystem>
#include <ostream>
#include <sstream>

#include "audio/decode.h"
#include "audio/features.h"
#include "cli/args.h"
#include "cli/command.h"
#include "cli/embedded_plots.h"
#include "cli/plot.h"
#include "cli/progress_display.h"
#include "common/atomic_file.h"
#include "common/path.h"

namespace coverbal::cli {
namespace {

// Min/max envelope of the waveform in `bins` columns: lines "time min max".
std::string waveform_envelope(const std::string& path, int bins) {
  const double rate = audio::FeatureConfig{}.analysis_rate;  // the rate the features see the speech at
  auto source = audio::open_file_source(path, rate);
  const double total = std::max(1.0, source->info().duration_s() * rate);
  const double per_bin = std::max(1.0, total / bins);
  std::vector<float> block(16384);
  std::ostringstream out;
  double lo = 0, hi = 0;
  long index = 0, bin = 0;
  for (;;) {
    const size_t got = source->read(block.data(), block.size());
    if (got == 0) break;
    for (size_t i = 0; i < got; ++i, ++index) {
      lo = std::min(lo, static_cast<double>(block[i]));
      hi = std::max(hi, static_cast<double>(block[i]));
      if (index + 1 >= static_cast<long>((bin + 1) * per_bin)) {
        out << (bin + 0.5) * per_bin / rate << ' ' << lo << ' ' << hi << '\n';
        lo = hi = 0;
        ++bin;
      }
    }
  }
  if (bin == 0) out << "0 0 0\n";
  return out.str();
}

int run(const Args& args, Io& io) {
  if (args.positionals().size() != 1) throw UsageError("expected exactly one SPEECH file");
  const std::string speech = args.positionals()[0];
  audio::FeatureConfig config;
  config.fps = args.get_double("fps", config.fps);
  if (!(config.fps > 0 && config.fps <= 1000)) throw UsageError("--fps must be in (0, 1000]");
  ProgressDisplay display(progress_mode(args, args.has("quiet")), io);
  const audio::FeatureTrack track = audio::compute_features_file(speech, config, display.sink());
  display.finish();
  for (const std::string& w : track.source.warnings) io.err << "warning: " << w << "\n";
  const std::string csv = audio::features_csv(track);
  if (args.has("output")) {
    write_file_atomically(args.get("output"), csv);
  } else {
    io.out << csv;
  }
  if (args.has("plot")) {
    const std::string title = path_to_utf8(path_from_utf8(speech).filename());
    run_plot(kFeaturesPlot, {{"features.csv", csv}, {"envelope.txt", waveform_envelope(speech, 3000)}},
             {args.get("plot"), title}, args.get("plot"));
  }
  long speaking = 0;
  for (uint8_t s : track.speaking) speaking += s;
  std::ostringstream summary;
  summary << "features: " << track.values.rows() << " frames at " << config.fps << " fps, " << track.duration_s
          << " s, speaking " << speaking << " frames";
  if (!args.has("quiet")) display.log(summary.str());
  return kOk;
}

const CommandRegistration registration({
    "features",
    "speech features (f0, energy, NAQ, tenseness...) per motion frame",
    "SPEECH [--fps 15] [-o features.csv] [--plot features.png]",
    "Prosodic and voice-quality features of SPEECH (any format libsndfile reads), one CSV row per\n"
    "motion frame: time_s (= k / fps), f0_hz, energy_db, energy_slope_db_per_s, naq, peak_slope,\n"
    "spectral_stationarity, tense_low, tense_mid, tense_high (all 0 where not speaking), speaking,\n"
    "voiced, tracker_f0_hz; '#' lines at the end hold the normalisation statistics and the\n"
    "tenseness calibration. Definitions: docs/features.md.",
    {
        {"fps", 0, true, false, "motion frame rate of the output rows (default 15)", "FPS"},
        {"output", 'o', true, false, "write the CSV here (default: standard output)", "FILE"},
        {"plot", 0, true, false, "also draw waveform, f0, energy, NAQ, tenseness and speech activity (PNG/PDF/SVG)",
         "FILE"},
        progress_option(),
        {"quiet", 'q', false, false, "no progress or summary on standard error (--progress none)"},
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
