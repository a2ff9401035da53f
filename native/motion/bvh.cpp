// SPDX-License-Identifier: GPL-3.0-or-later
#include "motion/bvh.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <istream>
#include <map>
#include <sstream>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/path.h"

namespace coverbal::motion {
namespace {

// Line-oriented tokenizer over an istream that remembers line numbers for error messages.
class Tokenizer {
 public:
  Tokenizer(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}

  // Next whitespace-separated token, or "" at end of input.
  std::string next() {
    while (pos_ >= tokens_.size()) {
      if (!read_line()) return {};
    }
    return tokens_[pos_++];
  }
  std::string expect_any(const char* what) {
    std::string t = next();
    if (t.empty()) fail(std::string("unexpected end of file, expected ") + what);
    return t;
  }
  void expect(const char* keyword) {
    std::string t = expect_any(keyword);
    if (t != keyword) fail(std::string("expected '") + keyword + "', found '" + t + "'");
  }
  double number(const char* what) {
    std::string t = expect_any(what);
    return parse_number(t, what);
  }
  double parse_number(const std::string& t, const char* what) const {
    const char* s = t.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0') fail(std::string("expected a number (") + what + "), found '" + t + "'");
    if (!std::isfinite(v)) fail(std::string("non-finite value '") + t + "' (" + what + ")");
    return v;
  }
  // Remaining tokens of the current line (after those consumed).
  std::vector<std::string> rest_of_line() {
    std::vector<std::string> out(tokens_.begin() + static_cast<long>(pos_), tokens_.end());
    pos_ = tokens_.size();
    return out;
  }
  // Reads the next non-empty line raw; false at EOF.
  bool raw_line(std::string& line) {
    while (std::getline(in_, line)) {
      ++line_no_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") != std::string::npos) return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& problem) const { throw InputError(source_, line_no_, problem); }
  long line() const { return line_no_; }
  bool at_line_end() const { return pos_ >= tokens_.size(); }

 private:
  bool read_line() {
    std::string line;
    if (!std::getline(in_, line)) return false;
    ++line_no_;
    tokens_.clear();
    pos_ = 0;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      size_t j = i;
      while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
      if (j > i) tokens_.push_back(line.substr(i, j - i));
      i = j;
    }
    return true;
  }

  std::istream& in_;
  std::string source_;
  long line_no_ = 0;
  std::vector<std::string> tokens_;
  size_t pos_ = 0;
};

Channel parse_channel(Tokenizer& tok, const std::string& t) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (t == names[i]) return static_cast<Channel>(i);
  tok.fail("unknown channel '" + t + "' (expected Xposition..Zrotation)");
}

// Line of each joint name seen so far: bone mapping is by name, so a name used twice is refused.
using JointLines = std::map<std::string, long>;

void note_joint_name(Tokenizer& tok, JointLines& lines, const std::string& name) {
  const auto [it, inserted] = lines.emplace(name, tok.line());
  if (!inserted)
    tok.fail("joint name '" + name + "' is used twice (lines " + std::to_string(it->second) + " and " +
             std::to_string(tok.line()) + "); bones are mapped by name, so every joint needs its own");
}

// Parses "{ OFFSET x y z CHANNELS n ... (JOINT ...|End Site ...)* }" after the joint name.
void parse_joint_body(Tokenizer& tok, Skeleton& sk, JointLines& names, int index, int depth) {
  if (depth > 1000) tok.fail("hierarchy nested too deeply");
  tok.expect("{");
  tok.expect("OFFSET");
  for (int a = 0; a < 3; ++a) sk.joints[static_cast<size_t>(index)].offset[a] = tok.number("OFFSET component");
  const bool end_site = sk.joints[static_cast<size_t>(index)].end_site;
  std::string t = tok.expect_any("CHANNELS, JOINT, End Site or '}'");
  if (!end_site) {
    if (t != "CHANNELS") tok.fail("expected 'CHANNELS' after OFFSET of joint '" + sk.joints[static_cast<size_t>(index)].name + "', found '" + t + "'");
    const double n = tok.number("channel count");
    if (n < 0 || n > 6 || n != std::floor(n)) tok.fail("channel count must be an integer 0..6");
    std::vector<Channel> chans;
    for (int c = 0; c < static_cast<int>(n); ++c) {
      Channel ch = parse_channel(tok, tok.expect_any("a channel name"));
      for (Channel prev : chans)
        if (prev == ch) tok.fail(std::string("channel ") + channel_name(ch) + " listed twice");
      chans.push_back(ch);
    }
    int rotations = 0;
    for (Channel ch : chans) rotations += is_rotation(ch);
    if (rotations != 0 && rotations != 3)
      tok.fail("joint '" + sk.joints[static_cast<size_t>(index)].name + "' has " + std::to_string(rotations) +
               " rotation channels (expected 0 or 3)");
    sk.joints[static_cast<size_t>(index)].channels = chans;
    t = tok.expect_any("JOINT, End Site or '}'");
  }
  while (t != "}") {
    if (end_site) tok.fail("expected '}' to close End Site, found '" + t + "'");
    if (t == "JOINT") {
      Joint j;
      j.name = tok.expect_any("joint name");
      if (j.name == "{" || j.name == "}") tok.fail("expected a joint name after JOINT");
      note_joint_name(tok, names, j.name);
      j.parent = index;
      sk.joints.push_back(j);
      parse_joint_body(tok, sk, names, static_cast<int>(sk.joints.size()) - 1, depth + 1);
    } else if (t == "End") {
      tok.expect("Site");
      Joint j;
      j.name = sk.joints[static_cast<size_t>(index)].name + "_end";
      j.parent = index;
      j.end_site = true;
      sk.joints.push_back(j);
      parse_joint_body(tok, sk, names, static_cast<int>(sk.joints.size()) - 1, depth + 1);
    } else if (t == "MOTION" || t == "ROOT") {
      tok.fail("unbalanced braces: '" + t + "' inside joint '" + sk.joints[static_cast<size_t>(index)].name + "'");
    } else {
      tok.fail("expected JOINT, End Site or '}', found '" + t + "'");
    }
    t = tok.expect_any("'}'");
  }
}

Motion parse_stream(std::istream& in, const std::string& source) {
  Tokenizer tok(in, source);
  Motion m;
  std::string t = tok.next();
  // Editors on Windows may start the file with a UTF-8 byte order mark.
  static const std::string kBom = "\xEF\xBB\xBF";
  if (t.compare(0, kBom.size(), kBom) == 0) t = t.size() == kBom.size() ? tok.next() : t.substr(kBom.size());
  if (t.empty()) throw InputError(source, "empty file (not a BVH file)");
  if (t != "HIERARCHY") tok.fail("expected 'HIERARCHY' at the start of a BVH file, found '" + t.substr(0, 40) + "'");
  tok.expect("ROOT");
  Joint root;
  root.name = tok.expect_any("root joint name");
  JointLines names;
  note_joint_name(tok, names, root.name);
  m.skeleton.joints.push_back(root);
  parse_joint_body(tok, m.skeleton, names, 0, 0);
  t = tok.expect_any("MOTION");
  if (t == "ROOT") tok.fail("several ROOT hierarchies are not supported");
  if (t != "MOTION") tok.fail("expected 'MOTION' after the hierarchy (unbalanced braces?), found '" + t + "'");
  m.skeleton.assign_channel_columns();
  for (const Joint& j : m.skeleton.joints)
    if (!j.end_site && j.channels.empty() && j.parent == -1 && m.skeleton.joints.size() == 1)
      tok.fail("skeleton has no channels");

  tok.expect("Frames:");
  const double frames_d = tok.number("frame count");
  if (frames_d < 0 || frames_d != std::floor(frames_d) || frames_d > 2e9) tok.fail("frame count must be a non-negative integer");
  tok.expect("Frame");
  tok.expect("Time:");
  const double ft = tok.number("frame time");
  if (!(ft > 0)) tok.fail("Frame Time must be positive");
  m.frame_time = ft;
  if (!tok.at_line_end()) tok.fail("unexpected text after Frame Time");

  const long frames = static_cast<long>(frames_d);
  const int cols = m.skeleton.channel_count;
  // The header's count is a claim, not a size to allocate: rows are read into a buffer that grows with what the
  // file really holds (a reservation of at most 4096 rows), so a count of billions fails as truncated, not as
  // an allocation of hundreds of GB.
  std::vector<double> values;
  values.reserve(static_cast<size_t>(std::min(frames, 4096L)) * static_cast<size_t>(cols));
  std::string line;
  for (long f = 0; f < frames; ++f) {
    if (!tok.raw_line(line))
      tok.fail("truncated motion: header says " + std::to_string(frames) + " frames, found " + std::to_string(f));
    const char* p = line.c_str();
    for (int c = 0; c < cols; ++c) {
      while (*p == ' ' || *p == '\t') ++p;
      if (*p == '\0')
        tok.fail("frame " + std::to_string(f) + " has " + std::to_string(c) + " values, expected " + std::to_string(cols));
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p || (*end != ' ' && *end != '\t' && *end != '\0')) {
        const char* e = p;
        while (*e && *e != ' ' && *e != '\t') ++e;
        tok.fail("expected a number in frame " + std::to_string(f) + ", found '" + std::string(p, e) + "'");
      }
      if (!std::isfinite(v)) tok.fail("non-finite value in frame " + std::to_string(f) + ", channel " + std::to_string(c));
      values.push_back(v);
      p = end;
    }
    while (*p == ' ' || *p == '\t') ++p;
    if (*p != '\0')
      tok.fail("frame " + std::to_string(f) + " has more than the " + std::to_string(cols) + " values the hierarchy declares");
  }
  if (tok.raw_line(line)) tok.fail("more motion lines than the " + std::to_string(frames) + " frames declared");
  m.channels = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      values.data(), frames, cols);
  return m;
}

void format_number(std::string& out, double v, int precision) {
  char buf[64];
  if (std::abs(v) < 0.5 * std::pow(10.0, -precision)) v = 0.0;  // no "-0.000000"
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  out += buf;
}

void format_joint(std::string& out, const Skeleton& sk, int j, int depth, int precision) {
  const Joint& jt = sk.joints[static_cast<size_t>(j)];
  const std::string pad(static_cast<size_t>(depth), '\t');
  if (jt.end_site) {
    out += pad + "End Site\n";
  } else {
    out += pad + (jt.parent < 0 ? "ROOT " : "JOINT ") + jt.name + "\n";
  }
  out += pad + "{\n" + pad + "\tOFFSET";
  for (int a = 0; a < 3; ++a) {
    out += ' ';
    format_number(out, jt.offset[a], precision);
  }
  out += "\n";
  if (!jt.end_site) {
    out += pad + "\tCHANNELS " + std::to_string(jt.channels.size());
    for (Channel c : jt.channels) out += std::string(" ") + channel_name(c);
    out += "\n";
    for (int c : sk.children(j)) format_joint(out, sk, c, depth + 1, precision);
  }
  out += pad + "}\n";
}

}  // namespace

Motion parse_bvh(const std::string& text, const std::string& source_name) {
  std::istringstream in(text);
  return parse_stream(in, source_name);
}

Motion read_bvh(const std::string& path) {
  std::ifstream in(path_from_utf8(path), std::ios::binary);
  if (!in) throw InputError(path, std::string("cannot open BVH file: ") + std::strerror(errno));
  return parse_stream(in, path);
}

std::string format_bvh(const Motion& motion, int precision) {
  if (precision < 0 || precision > 17) throw std::invalid_argument("format_bvh: precision must be 0..17");
  const Skeleton& sk = motion.skeleton;
  if (sk.joints.empty()) throw std::invalid_argument("format_bvh: empty skeleton");
  if (motion.channels.cols() != sk.channel_count) throw std::invalid_argument("format_bvh: channel count mismatch");
  std::string out = "HIERARCHY\n";
  format_joint(out, sk, 0, 0, precision);
  out += "MOTION\nFrames: " + std::to_string(motion.frames()) + "\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "Frame Time: %.9g\n", motion.frame_time);
  out += buf;
  out.reserve(out.size() + static_cast<size_t>(motion.channels.size()) * static_cast<size_t>(precision + 6));
  for (int f = 0; f < motion.frames(); ++f) {
    for (int c = 0; c < sk.channel_count; ++c) {
      if (c) out += ' ';
      format_number(out, motion.channels(f, c), precision);
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::string& path, const Motion& motion, int precision) {
  write_file_atomically(path, format_bvh(motion, precision));
}

}  // namespace coverbal::motion
