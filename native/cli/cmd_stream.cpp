// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal stream MODEL: live gestures. Speech read as it arrives (raw samples on standard input, as arecord, ffmpeg
// or a TTS engine write them, a sound device through PortAudio, or a sound file), poses out as soon as they are final
// (stream/session.h), as JSON lines, VMC or plain OSC (cli/stream_output.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <ostream>
#include <thread>
#include <vector>

#ifdef _WIN32
#include <fcntl.h>
#include <io.h>
#else
#include <cerrno>
#include <poll.h>
#include <unistd.h>
#endif

#include "audio/decode.h"
#include "cli/args.h"
#include "cli/command.h"
#include "cli/progress_display.h"
#include "cli/stream_output.h"
#include "cli/thread_priority.h"
#include "common/error.h"
#include "crf/model.h"
#include "device/sound_input.h"
#include "model/coverbal_model.h"
#include "model/stream_labels.h"
#include "stream/bone_frames.h"
#include "stream/session.h"

namespace coverbal::cli {
namespace {

enum class RawFormat { kS16le, kF32le };

RawFormat parse_format(const std::string& s) {
  if (s == "s16le") return RawFormat::kS16le;
  if (s == "f32le") return RawFormat::kF32le;
  throw UsageError("--format must be s16le or f32le, not '" + s + "'");
}

// Little-endian raw samples -> floats (full scale 1).
void decode_raw(const unsigned char* bytes, std::size_t values, RawFormat format, float* out) {
  for (std::size_t i = 0; i < values; ++i) {
    if (format == RawFormat::kS16le) {
      const auto v = static_cast<int16_t>(static_cast<uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8)));
      out[i] = static_cast<float>(v) / 32768.0f;
    } else {
      const uint32_t u = static_cast<uint32_t>(bytes[4 * i]) | (static_cast<uint32_t>(bytes[4 * i + 1]) << 8) |
                         (static_cast<uint32_t>(bytes[4 * i + 2]) << 16) | (static_cast<uint32_t>(bytes[4 * i + 3]) << 24);
      std::memcpy(&out[i], &u, sizeof u);
    }
  }
}

// Up to `max` bytes of standard input, as soon as any arrive; 0 at its end (eof set) or once Ctrl-C arrived. POSIX waits
// in poll() a tenth of a second at a time, so Ctrl-C ends the stream even when the writer sends nothing.
std::size_t read_stdin(unsigned char* buffer, std::size_t max, bool& eof) {
#ifdef _WIN32
  std::cin.read(reinterpret_cast<char*>(buffer), static_cast<std::streamsize>(max));
  const auto got = static_cast<std::size_t>(std::cin.gcount());
  eof = !std::cin;
  return got;
#else
  for (;;) {
    if (ProgressDisplay::interrupted()) return 0;
    pollfd p{0, POLLIN, 0};
    const int ready = ::poll(&p, 1, 100);
    if (ready < 0 && errno != EINTR) throw InputError("standard input", std::string("poll failed: ") + std::strerror(errno));
    if (ready <= 0) continue;
    const ssize_t got = ::read(0, buffer, max);
    if (got > 0) return static_cast<std::size_t>(got);
    if (got == 0) {
      eof = true;
      return 0;
    }
    if (errno != EINTR && errno != EAGAIN) throw InputError("standard input", std::string("read failed: ") + std::strerror(errno));
  }
#endif
}

// Floats (full scale 1) -> 16-bit little-endian, clipped, flushed: what `aplay -f S16_LE` plays.
void write_s16(std::ostream& out, const float* x, std::size_t n, const std::string& path) {
  std::vector<unsigned char> bytes(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const long v = std::clamp(std::lround(static_cast<double>(x[i]) * 32768.0), -32768L, 32767L);  // s16 in, same out
    const auto u = static_cast<uint16_t>(static_cast<int16_t>(v));
    bytes[2 * i] = static_cast<unsigned char>(u & 0xff);
    bytes[2 * i + 1] = static_cast<unsigned char>(u >> 8);
  }
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) throw InputError(path == "-" ? "standard output" : path, "writing the delayed sound failed");
}

int list_devices(Io& io) {
  for (const device::InputDevice& d : device::input_devices())
    io.out << d.name << "\t" << d.host_api << "\t" << d.max_channels << " channel(s)\t" << d.default_rate << " Hz\n";
  return kOk;
}

int run(const Args& args, Io& io) {
  if (args.has("list-devices")) return list_devices(io);
  if (args.positionals().size() != 1) throw UsageError("expected MODEL");
  const std::string model_path = args.positionals()[0];
  stream::SessionOptions options;
  try {
    options.labels = model::stream_preset(args.get("preset", model::stream_presets().front().name));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  options.labels.gesture_amount = args.get_double("gesture-amount", 0);
  try {
    crf::check_gesture_amount(options.labels.gesture_amount);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  options.fps = args.get_double("fps", options.fps);
  if (!(options.fps > 0 && options.fps <= 1000)) throw UsageError("--fps must be in (0, 1000]");
  const long long seed = args.get_int("seed", 0);
  if (seed < 0) throw UsageError("--seed must be >= 0");
  options.synthesis.seed = static_cast<std::uint64_t>(seed);
  OutputTarget target;
  try {
    target = parse_output_target(args.get("out", "-"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const std::string input = args.get("input", "-");
  const bool device = input == "device" || input.rfind("device:", 0) == 0;
  const bool raw = input == "-" || device;  // both give interleaved samples at --rate
  const RawFormat format = parse_format(args.get("format", "s16le"));
  const double rate = args.get_double("rate", 16000);
  const long long channels = args.get_int("channels", 1);
  if (raw && !(rate > 0 && std::isfinite(rate))) throw UsageError("--rate must be > 0");
  if (channels < 1 || channels > 64) throw UsageError("--channels must be in 1..64");
  const double chunk_s = args.get_double("chunk-ms", 10) / 1000;
  if (!(chunk_s > 0 && chunk_s <= 1)) throw UsageError("--chunk-ms must be in (0, 1000]");
  const double seconds = args.get_double("seconds", 0);
  const double margin_s = args.get_double("margin-ms", stream::kSendMarginSeconds * 1000) / 1000;
  if (!(margin_s >= 0 && margin_s <= 1)) throw UsageError("--margin-ms must be in [0, 1000]");
  if (!(seconds >= 0)) throw UsageError("--seconds must be >= 0");
  const double metres = args.get_double("metres-per-unit", 0.01);
  if (!(metres > 0)) throw UsageError("--metres-per-unit must be > 0");

  const model::CoverbalModel model = model::CoverbalModel::load(model_path);
  stream::Session session(model, options);
  for (const std::string& w : session.warnings()) io.err << "coverbal stream: warning: " << w << "\n";
  const std::string map_name = args.get("bone-map", target.kind == OutputTarget::kVmc ? "vmc" : "skeleton");
  const stream::BoneFrames bones(model, stream::bone_map(map_name, model), target.space(), metres, map_name);
  const std::string audio_path = args.get("audio-out");
  if (!audio_path.empty() && audio_path == "-" && target.kind == OutputTarget::kJsonLines && target.path == "-")
    throw UsageError("--audio-out - and JSON lines on standard output would mix: send one of them elsewhere");
  std::unique_ptr<std::ofstream> audio_file;
  std::ostream* audio_out = nullptr;
  if (!audio_path.empty()) {
    if (audio_path == "-") {
      audio_out = &io.out;
    } else {
      audio_file = std::make_unique<std::ofstream>(audio_path, std::ios::binary);
      if (!*audio_file) throw InputError(audio_path, "cannot write");
      audio_out = audio_file.get();
    }
  }
  std::unique_ptr<PoseSink> sink = open_sink(target, io.out);
  const bool realtime = args.has("realtime");
  PacedSink* paced = nullptr;  // frames sent at their times (owned by sink)
  if (args.has("pace") || realtime || device) {
    auto wrapper = std::make_unique<PacedSink>(std::move(sink));
    paced = wrapper.get();
    sink = std::move(wrapper);
  }
  if (device && !device::sound_input_built())
    throw UsageError("this build of coverbal has no sound-device input (built without PortAudio): pipe raw samples "
                     "into --input -");
  std::unique_ptr<device::SoundInput> mic;
  if (device)
    mic = std::make_unique<device::SoundInput>(input == "device" ? "" : input.substr(7), rate, static_cast<int>(channels));
  io.err << "coverbal stream: " << (mic ? "device '" + mic->name() + "'" : raw ? "raw samples on standard input" : input)
         << " -> " << args.get("out", "-") << "\n";
  // Live input sent paced: this thread, which reads the input and computes the poses, runs ahead of ordinary work
  // too (one step below the sender), or under load a pose is not computed when it is due (cli/thread_priority.h).
  std::optional<ThreadPriority> compute_priority;
  const bool live = mic || raw || realtime;  // input arrives as it is spoken (a file without --realtime runs ahead)
  if (paced && live) {
    compute_priority.emplace(ThreadRole::kCompute);
    io.err << "coverbal stream: reading and computing at " << compute_priority->description() << "\n";
  }

#ifdef _WIN32
  if (raw) _setmode(_fileno(stdin), _O_BINARY);
#endif
  ProgressDisplay signals(ProgressMode::kNone, io);  // Ctrl-C ends the stream after the poses of what was read
  std::unique_ptr<audio::SampleSource> file;
  double push_rate = rate;
  int push_channels = static_cast<int>(channels);
  if (!raw) {
    push_rate = model.features.analysis_rate;
    push_channels = 1;
    file = audio::open_file_source(input, push_rate);
  }
  const std::size_t frames = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(chunk_s * push_rate)));
  const std::size_t bytes_per_frame = static_cast<std::size_t>(channels) * (format == RawFormat::kS16le ? 2 : 4);
  std::vector<unsigned char> bytes(frames * bytes_per_frame);
  std::vector<float> samples(frames * static_cast<std::size_t>(push_channels));
  std::vector<stream::BonePose> pose_bones;
  stream::SessionPoses out;
  auto start = std::chrono::steady_clock::now();
  double read_s = 0;
  std::size_t carried = 0;  // bytes of an incomplete sample frame kept for the next read
  auto emit = [&] {
    const std::size_t D = static_cast<std::size_t>(session.dimension());
    for (std::size_t i = 0; i < out.size(); ++i) {
      bones.convert(out.poses.data() + i * D, pose_bones);
      sink->send({out.frames[i], static_cast<double>(out.frames[i]) / options.fps, out.labels[i], out.decided_s[i]},
                 pose_bones);
    }
    out.clear();
  };
  long overflows = 0, bad_pushes = 0;
  double slowest_push_s = 0;  // the longest a push took: what the margin must cover
  bool latency_said = false, silence_said = false;
  while (!ProgressDisplay::interrupted() && !(seconds > 0 && read_s >= seconds - 1e-9)) {
    std::size_t n = 0;
    if (mic) {
      n = frames;
      if (seconds > 0) n = std::min<std::size_t>(n, static_cast<std::size_t>(std::llround((seconds - read_s) * push_rate)));
      if (n == 0) break;
      overflows = mic->read(samples.data(), n);
      if (!silence_said && mic->silent()) {
        io.err << "coverbal stream: warning: " << mic->silence_warning() << "\n";
        silence_said = true;
      }
    } else if (raw) {
      if (seconds > 0)  // never read past the requested length
        bytes.resize(std::min(frames, static_cast<std::size_t>(std::llround((seconds - read_s) * push_rate))) *
                     bytes_per_frame);
      if (bytes.size() <= carried) break;
      bool eof = false;
      const std::size_t got = carried + read_stdin(bytes.data() + carried, bytes.size() - carried, eof);
      n = got / bytes_per_frame;
      decode_raw(bytes.data(), n * static_cast<std::size_t>(channels), format, samples.data());
      carried = got - n * bytes_per_frame;
      if (carried) std::memmove(bytes.data(), bytes.data() + n * bytes_per_frame, carried);
      if (n == 0 && (eof || ProgressDisplay::interrupted())) break;
      if (n == 0) continue;
    } else {
      n = file->read(samples.data(), seconds > 0 ? std::min<std::size_t>(frames, static_cast<std::size_t>(std::llround(
                                                                            (seconds - read_s) * push_rate)))
                                                 : frames);
      if (n == 0) break;
    }
    if (read_s == 0) start = std::chrono::steady_clock::now();  // the clock starts with the first samples
    if (realtime) std::this_thread::sleep_until(start + std::chrono::duration<double>(read_s));
    read_s += static_cast<double>(n) / push_rate;
    const std::string source = mic ? "device:" + mic->name() : raw ? "standard input" : input;
    const auto push_start = std::chrono::steady_clock::now();
    try {
      session.push(samples.data(), n, push_channels, push_rate, out, source.c_str());
    } catch (const InputError& e) {
      // A live stream goes on: the bad samples become silence of the same length, so the clock keeps time.
      if (bad_pushes++ == 0) io.err << "coverbal stream: warning: " << e.what() << " (read as silence)\n";
      std::fill(samples.begin(), samples.begin() + static_cast<long>(n) * push_channels, 0.0f);
      session.push(samples.data(), n, push_channels, push_rate, out, source.c_str());
    }
    slowest_push_s = std::max(slowest_push_s,
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - push_start).count());
    if (!latency_said) {  // known once the first samples set the rate (the converter's hold counts)
      io.err << "coverbal stream: latency " << session.latency_seconds() << " s; paced poses leave "
             << session.send_delay_seconds(margin_s) << " s after their time (" << margin_s * 1000
             << " ms more for compute): delay the sound by that to line up\n";
      latency_said = true;
      if (paced) paced->start(start, session.send_delay_seconds(margin_s));
      if (audio_out) {  // the sound delayed as the poses are: that much silence first
        const auto silence = static_cast<std::size_t>(std::llround(session.send_delay_seconds(margin_s) * push_rate));
        write_s16(*audio_out, std::vector<float>(silence * static_cast<std::size_t>(push_channels), 0.0f).data(),
                  silence * static_cast<std::size_t>(push_channels), audio_path);
      }
    }
    if (audio_out) write_s16(*audio_out, samples.data(), n * static_cast<std::size_t>(push_channels), audio_path);
    emit();
  }
  if (bad_pushes > 1) io.err << "coverbal stream: warning: " << bad_pushes << " reads held bad samples (read as silence)\n";
  if (carried) io.err << "coverbal stream: warning: the input ended inside a sample frame (" << carried << " bytes left out)\n";
  if (overflows) io.err << "coverbal stream: warning: the device dropped input " << overflows << " time(s) (not read in time)\n";
  if (paced && !latency_said) paced->start(start, session.send_delay_seconds(margin_s));  // no input at all
  session.flush(out);
  emit();
  sink->finish();
  if (paced) {
    const PacingStats p = paced->stats();
    char line[256];
    std::snprintf(line, sizeof line,
                  "coverbal stream: %ld frames paced (%s): sent late by %.2f ms median, %.2f ms p99, %.2f ms at most; "
                  "interval off by %.2f ms p99, %.2f ms at most\n",
                  p.frames, p.priority.c_str(), p.late_p50_s * 1e3, p.late_p99_s * 1e3, p.late_max_s * 1e3,
                  p.interval_p99_s * 1e3, p.interval_max_s * 1e3);
    io.err << line;
    std::snprintf(line, sizeof line, "coverbal stream: the slowest push took %.2f ms (margin %.2f ms)\n",
                  slowest_push_s * 1e3, margin_s * 1e3);
    io.err << line;
    if (live && slowest_push_s > margin_s)  // the poses it decided may have left late by the rest, less their slack
      io.err << "coverbal stream: warning: a push took longer than the margin for compute, so poses may have gone "
                "out late (raise --margin-ms)\n";
  }
  const auto& c = session.counts();
  io.err << "coverbal stream: " << read_s << " s of speech, " << c.frames << " model frames, " << c.transitions
         << " transitions, " << c.fallbacks << " fallbacks\n";
  return ProgressDisplay::interrupted() ? kCancelled : kOk;
}

std::string preset_help() {
  std::string s;
  for (const model::StreamPreset& p : model::stream_presets())
    s += std::string(s.empty() ? "" : "; ") + p.name + ": " + p.description;
  return s;
}

const CommandRegistration reg({
    "stream",
    "live gestures: speech in as it arrives, poses out (JSON lines, VMC, OSC)",
    "MODEL [--input -|device[:NAME]|SPEECH] [--format s16le|f32le] [--rate HZ] [--channels N] [--preset P]\n"
    "                         [--out -|FILE|vmc://HOST:PORT|osc://HOST:PORT] [--bone-map vmc|skeleton|FILE]",
    "Reads speech as it arrives and sends each pose as soon as it is final, never revised: the speech model's\n"
    "labels decided with a bounded lookahead, segments joined forward only (stream/session.h). Standard input\n"
    "takes raw little-endian samples, e.g.\n"
    "  arecord -f S16_LE -r 16000 -c 1 -t raw | coverbal stream MODEL --out vmc://127.0.0.1:39539\n"
    "  ffmpeg -i talk.mp3 -f s16le -ac 1 -ar 16000 - | coverbal stream MODEL > poses.jsonl\n"
    "  coverbal stream MODEL --input device --rate 48000 --out vmc://127.0.0.1:39539   (a microphone)\n"
    "  tts ... | coverbal stream MODEL --out vmc://HOST:39539 --audio-out - | aplay -f S16_LE -r 16000   (TTS in sync)\n"
    "Ends at the end of the input, or on Ctrl-C after the poses of what was read. The latency (how far a pose\n"
    "leaves after its time) and the delay paced poses are sent at (the latency and --margin-ms for compute) are\n"
    "printed once the first samples arrived: a TTS player delays its sound by the second to line sound and motion\n"
    "up. A read holding bad samples (NaN, out of range) is taken as silence, with a warning.",
    {
        {"input", 'i', true, false,
         "raw samples on standard input (-, the default), a sound device (device: the default input, device:NAME one "
         "of --list-devices; at --rate with --channels" + std::string(device::sound_input_built() ? ")" : "; not in this build: no PortAudio)") +
             ", or a sound file", "-|device[:NAME]|SPEECH"},
        {"list-devices", 0, false, false, "list the sound input devices and exit", ""},
        {"seconds", 0, true, false, "stop after this much input (default 0: at its end, or on Ctrl-C)", "S"},
        {"format", 0, true, false, "raw sample format: s16le (default) or f32le", "F"},
        {"rate", 0, true, false, "raw sample rate in Hz (default 16000; any, e.g. 48000)", "HZ"},
        {"channels", 0, true, false, "raw channels, interleaved (default 1; mixed down)", "N"},
        {"chunk-ms", 0, true, false, "how much input is read per push, ms (default 10)", "MS"},
        {"preset", 0, true, false, preset_help(), "P"},
        {"fps", 0, true, false, "output frame rate (default 30)", "FPS"},
        {"gesture-amount", 0, true, false, "more (up to 1) or fewer (down to -1) gesture frames than the speech model's "
                                           "own decision (0), as a running bias over the speech so far", "X"},
        {"seed", 0, true, false, "variation seed (default 0)", "N"},
        {"out", 'o', true, false,
         "- (JSON lines on standard output, the default), a JSON lines file, vmc://HOST:PORT (VMC receivers listen on "
         "39539) or osc://HOST:PORT" + std::string(osc_available() ? "" : " (not in this build: no liblo)"), "TARGET"},
        {"bone-map", 0, true, false,
         "joint names sent: vmc (Unity humanoid names, the default for vmc://), skeleton (the training skeleton's, "
         "the default otherwise) or a file of 'JOINT NAME' lines", "MAP"},
        {"metres-per-unit", 0, true, false, "skeleton units to metres for positions (default 0.01: centimetres)", "S"},
        {"audio-out", 0, true, false, "also write the input, delayed as paced poses are (the latency and --margin-ms), as raw s16le at its rate and "
                                      "channels (a file, a FIFO, or - when the poses go elsewhere): played as it "
                                      "comes (e.g. | aplay -f S16_LE -r RATE), sound and motion line up", "PATH|-"},
        {"realtime", 0, false, false, "read a sound file at the pace it would be spoken (standard input is read as "
                                      "it comes); implies --pace", ""},
        {"pace", 0, false, false, "send each pose at its time plus the latency and the margin after the first sample "
                                  "arrived: a steady frame rate instead of the bursts poses are decided in (on for "
                                  "devices)", ""},
        {"margin-ms", 0, true, false, "what paced poses and --audio-out wait beyond the latency, for the compute of "
                                      "the push that makes a pose final, ms (default " +
                                      std::to_string(static_cast<int>(std::lround(stream::kSendMarginSeconds * 1000))) +
                                      ")", "MS"},
    },
    run,
});

}  // namespace
}  // namespace coverbal::cli
