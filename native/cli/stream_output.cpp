// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/stream_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <ostream>
#include <stdexcept>

#include "cli/thread_priority.h"
#include "common/error.h"

#ifdef COVERBAL_HAVE_LIBLO
#include <lo/lo.h>
#endif

namespace coverbal::cli {
namespace {

class JsonLines final : public PoseSink {
 public:
  explicit JsonLines(std::ostream& out) : out_(out) {}
  JsonLines(const std::string& path) : file_(std::make_unique<std::ofstream>(path, std::ios::binary)), out_(*file_) {
    if (!*file_) throw InputError(path, "cannot write");
  }
  void send(const StreamFrame& f, const std::vector<stream::BonePose>& bones) override {
    line_ = "{\"frame\": " + std::to_string(f.frame) + ", \"time_s\": " + number(f.time_s, 6) + ", \"label\": " +
            std::to_string(f.label) + ", \"decided_s\": " + number(f.decided_s, 6) + ", \"bones\": {";
    for (std::size_t b = 0; b < bones.size(); ++b) {
      const stream::BonePose& p = bones[b];
      line_ += (b ? ", " : "") + quoted(*p.name) + ": [";
      const double v[7] = {p.position.x(), p.position.y(), p.position.z(), p.rotation.x(), p.rotation.y(),
                           p.rotation.z(), p.rotation.w()};
      for (int k = 0; k < 7; ++k) line_ += (k ? ", " : "") + number(v[k], k < 3 ? 6 : 9);
      line_ += "]";
    }
    line_ += "}}\n";
    out_ << line_;
    out_.flush();  // a reader downstream sees each frame as it is final
    if (!out_) throw InputError(file_ ? "JSON lines output" : "standard output", "write failed");
  }

 private:
  // %.Ng, or null for what JSON has no number for.
  static std::string number(double v, int digits) {
    if (!std::isfinite(v)) return "null";
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return buf;
  }
  // A JSON string: a bone map may name a bone anything.
  static std::string quoted(const std::string& s) {
    std::string q = "\"";
    for (unsigned char c : s) {
      if (c == '"' || c == '\\') {
        q += '\\';
        q += static_cast<char>(c);
      } else if (c < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        q += buf;
      } else {
        q += static_cast<char>(c);
      }
    }
    return q + "\"";
  }
  std::unique_ptr<std::ofstream> file_;
  std::ostream& out_;
  std::string line_;
};

#ifdef COVERBAL_HAVE_LIBLO
class OscSink final : public PoseSink {
 public:
  OscSink(const OutputTarget& t) : vmc_(t.kind == OutputTarget::kVmc), where_(t.host + ":" + t.port) {
    address_ = lo_address_new_with_proto(LO_UDP, t.host.c_str(), t.port.c_str());
    if (!address_) throw InputError(where_, "cannot open an OSC address");
  }
  ~OscSink() override { lo_address_free(address_); }
  void send(const StreamFrame& f, const std::vector<stream::BonePose>& bones) override {
    lo_bundle bundle = lo_bundle_new(LO_TT_IMMEDIATE);
    auto add = [&](const char* path, lo_message m) { lo_bundle_add_message(bundle, path, m); };
    auto bone = [&](const std::string& name, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
      lo_message m = lo_message_new();
      lo_message_add_string(m, name.c_str());
      for (double v : {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()}) lo_message_add_float(m, static_cast<float>(v));
      return m;
    };
    if (vmc_) {
      lo_message ok = lo_message_new();
      lo_message_add_int32(ok, 1);
      add("/VMC/Ext/OK", ok);
      lo_message t = lo_message_new();
      lo_message_add_float(t, static_cast<float>(f.time_s));
      add("/VMC/Ext/T", t);
      add("/VMC/Ext/Root/Pos", bone("root", Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()));
      for (const stream::BonePose& b : bones) add("/VMC/Ext/Bone/Pos", bone(*b.name, b.position, b.rotation));
    } else {
      lo_message m = lo_message_new();
      lo_message_add_int32(m, static_cast<int32_t>(f.frame));
      lo_message_add_float(m, static_cast<float>(f.time_s));
      lo_message_add_int32(m, f.label);
      lo_message_add_float(m, static_cast<float>(f.decided_s));
      add("/coverbal/frame", m);
      for (const stream::BonePose& b : bones) add("/coverbal/bone", bone(*b.name, b.position, b.rotation));
    }
    const int sent = lo_send_bundle(address_, bundle);
    lo_bundle_free_recursive(bundle);
    if (sent < 0) throw InputError(where_, std::string("OSC send failed: ") + lo_address_errstr(address_));
  }

 private:
  bool vmc_;
  std::string where_;
  lo_address address_ = nullptr;
};
#endif

}  // namespace

PacedSink::PacedSink(std::unique_ptr<PoseSink> inner)
    : inner_(std::move(inner)), late_hist_(kPacingBins, 0), interval_hist_(kPacingBins, 0) {}

PacedSink::~PacedSink() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finishing_ = true;
    queue_.clear();  // destroyed without finish(): an error is on its way, nothing more is sent
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PacedSink::start(std::chrono::steady_clock::time_point clock_start, double delay_s) {
  start_ = clock_start;
  delay_s_ = delay_s;
  started_ = true;
  thread_ = std::thread([this] { run(); });
}

void PacedSink::send(const StreamFrame& frame, const std::vector<stream::BonePose>& bones) {
  if (!started_) throw std::logic_error("PacedSink: send before start");
  std::lock_guard<std::mutex> lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  queue_.push_back({frame, bones});
  wake_.notify_all();
}

void PacedSink::run() {
  const ThreadPriority priority;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    priority_ = priority.description();
  }
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return finishing_ || !queue_.empty(); });
      if (queue_.empty()) return;
      item = std::move(queue_.front());
      queue_.pop_front();
    }
    const auto due = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(item.frame.time_s + delay_s_));
    std::this_thread::sleep_until(due);  // (yielding the last 1.5 ms instead doubled the jitter under load)
    const double late = std::chrono::duration<double>(std::chrono::steady_clock::now() - due).count();
    try {
      inner_->send(item.frame, item.bones);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      queue_.clear();
      return;
    }
    const auto bin = [](double seconds) {
      return static_cast<std::size_t>(std::clamp(seconds / kPacingBin, 0.0, static_cast<double>(kPacingBins - 1)));
    };
    std::lock_guard<std::mutex> lock(mutex_);
    ++late_hist_[bin(late)];
    late_max_ = std::max(late_max_, late);
    if (sent_ > 0) {
      const double deviation = std::abs(late - previous_late_);
      ++interval_hist_[bin(deviation)];
      interval_max_ = std::max(interval_max_, deviation);
    }
    previous_late_ = late;
    ++sent_;
  }
}

void PacedSink::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finishing_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (error_) std::rethrow_exception(error_);
  inner_->finish();
}

PacingStats PacedSink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  // The upper edge of the bin holding the q-quantile (a bound, to kPacingBin); in the last bin, which holds
  // everything beyond, infinity (the caller's min with the maximum then gives the maximum).
  const auto quantile = [](const std::vector<long>& hist, double q) {
    long total = 0;
    for (long c : hist) total += c;
    if (total == 0) return 0.0;
    const auto rank = static_cast<long>(std::ceil(q * static_cast<double>(total)));
    long seen = 0;
    for (std::size_t k = 0; k + 1 < hist.size(); ++k) {
      seen += hist[k];
      if (seen >= rank) return static_cast<double>(k + 1) * kPacingBin;
    }
    return std::numeric_limits<double>::infinity();
  };
  PacingStats s;
  s.frames = sent_;
  s.late_p50_s = std::min(quantile(late_hist_, 0.5), late_max_);
  s.late_p99_s = std::min(quantile(late_hist_, 0.99), late_max_);
  s.late_max_s = late_max_;
  s.interval_p99_s = std::min(quantile(interval_hist_, 0.99), interval_max_);
  s.interval_max_s = interval_max_;
  s.priority = priority_;
  return s;
}

bool osc_available() {
#ifdef COVERBAL_HAVE_LIBLO
  return true;
#else
  return false;
#endif
}

OutputTarget parse_output_target(const std::string& text) {
  OutputTarget t;
  for (auto [scheme, kind] : {std::pair{"vmc://", OutputTarget::kVmc}, std::pair{"osc://", OutputTarget::kOsc}}) {
    const std::string s = scheme;
    if (text.compare(0, s.size(), s) != 0) continue;
    const std::string rest = text.substr(s.size());
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == rest.size())
      throw std::invalid_argument("--out " + text + ": expected " + s + "HOST:PORT");
    t.kind = kind;
    t.host = rest.substr(0, colon);
    t.port = rest.substr(colon + 1);
    for (char c : t.port)
      if (c < '0' || c > '9') throw std::invalid_argument("--out " + text + ": the port must be a number");
    return t;
  }
  t.path = text.empty() ? "-" : text;
  return t;
}

std::unique_ptr<PoseSink> open_sink(const OutputTarget& target, std::ostream& standard_output) {
  if (target.kind == OutputTarget::kJsonLines) {
    if (target.path == "-") return std::make_unique<JsonLines>(standard_output);
    return std::make_unique<JsonLines>(target.path);
  }
#ifdef COVERBAL_HAVE_LIBLO
  return std::make_unique<OscSink>(target);
#else
  throw std::invalid_argument("this build of coverbal has no OSC output (built without liblo): use JSON lines");
#endif
}

}  // namespace coverbal::cli
