// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/container.h"

#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/error.h"
#include "model/json_value.h"
#include "common/path.h"
#include "common/sha256.h"

namespace coverbal::model {
namespace {

static_assert(sizeof(double) == 8 && sizeof(std::int32_t) == 4, "IEEE-754 doubles and 32-bit ints");

std::size_t dtype_size(const std::string& d) {
  if (d == "F64" || d == "I64") return 8;
  if (d == "F32" || d == "I32") return 4;
  if (d == "U8") return 1;
  return 0;
}

}  // namespace

void Container::put(const std::string& name, const Eigen::MatrixXd& m) {
  Tensor t;
  t.dtype = "F64";
  t.shape = {m.rows(), m.cols()};
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
  if (r.size() > 0) t.bytes.assign(reinterpret_cast<const char*>(r.data()), static_cast<std::size_t>(r.size()) * 8);
  tensors[name] = std::move(t);
}

void Container::put(const std::string& name, const std::vector<int>& v) {
  Tensor t;
  t.dtype = "I32";
  t.shape = {static_cast<std::int64_t>(v.size())};
  std::vector<std::int32_t> w(v.begin(), v.end());
  if (!w.empty()) t.bytes.assign(reinterpret_cast<const char*>(w.data()), w.size() * 4);
  tensors[name] = std::move(t);
}

Eigen::MatrixXd Container::matrix(const std::string& name) const {
  auto it = tensors.find(name);
  if (it == tensors.end()) throw InputError(source_, "model has no array '" + printable_text(name) + "'");
  const Tensor& t = it->second;
  if (t.dtype != "F64" || t.shape.size() > 2)
    throw InputError(source_, "array '" + printable_text(name) + "' should be F64 with at most 2 dimensions");
  const Eigen::Index rows = t.shape.empty() ? 1 : t.shape[0];
  const Eigen::Index cols = t.shape.size() < 2 ? 1 : t.shape[1];
  if (t.bytes.size() != static_cast<std::size_t>(rows * cols) * 8)
    throw InputError(source_, "array '" + printable_text(name) + "' size does not match its shape");
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r(rows, cols);
  if (!t.bytes.empty()) std::memcpy(r.data(), t.bytes.data(), t.bytes.size());  // empty: data() may be null
  return r;
}

std::vector<int> Container::ints(const std::string& name) const {
  auto it = tensors.find(name);
  if (it == tensors.end()) throw InputError(source_, "model has no array '" + printable_text(name) + "'");
  const Tensor& t = it->second;
  if (t.dtype != "I32" || t.shape.size() != 1) {
    throw InputError(source_, "array '" + printable_text(name) + "' should be I32 [n]");
  }
  if (t.bytes.size() != static_cast<std::size_t>(t.shape[0]) * 4)
    throw InputError(source_, "array '" + printable_text(name) + "' size does not match its shape");
  std::vector<std::int32_t> w(static_cast<std::size_t>(t.shape[0]));
  if (!t.bytes.empty()) std::memcpy(w.data(), t.bytes.data(), t.bytes.size());
  return std::vector<int>(w.begin(), w.end());
}

const std::string& Container::meta(const std::string& key) const {
  auto it = metadata.find(key);
  if (it == metadata.end()) throw InputError(source_, "model metadata has no '" + printable_text(key) + "'");
  return it->second;
}

std::string Container::to_bytes() const {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  std::string data;
  std::size_t total = 0;
  for (const auto& [name, t] : tensors) total += t.bytes.size();
  data.reserve(total);
  for (const auto& [name, t] : tensors) {
    const std::size_t begin = data.size();
    data += t.bytes;
    header[name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {begin, data.size()}}};
  }
  nlohmann::ordered_json meta = nlohmann::ordered_json::object();
  for (const auto& [k, v] : metadata)
    if (k != "coverbal.data_sha256") meta[k] = v;
  meta["coverbal.data_sha256"] = sha256_hex(data);
  header["__metadata__"] = meta;
  std::string h = header.dump();
  while ((8 + h.size()) % 8) h += ' ';  // safetensors pads the header with spaces to 8-byte alignment
  std::string out(8, '\0');
  std::uint64_t n = h.size();
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += h;
  out += data;
  return out;
}

namespace {
// What a file that is not a model seems to be, from its first bytes, for the message that refuses it.
std::string describe_non_model(std::string_view bytes) {
  struct Magic {
    std::string_view prefix;
    const char* what;
  };
  static constexpr Magic kMagics[] = {
      {"RIFF", "it is a RIFF file: WAV audio?"}, {"FORM", "it is an IFF file: AIFF audio?"},
      {"fLaC", "it is FLAC audio"},            {"OggS", "it is an Ogg file: Vorbis or Opus audio?"},
      {"ID3", "it is MP3 audio"},              {"HIERARCHY", "it is a BVH motion file"},
      {"BLENDER", "it is a Blender .blend file"}, {"PK\x03\x04", "it is a zip archive"},
      {"\x1f\x8b", "it is gzip-compressed"},  {"\x89PNG", "it is a PNG image"},
  };
  for (const Magic& m : kMagics)
    if (bytes.substr(0, m.prefix.size()) == m.prefix) return m.what;
  return "it does not start with a Coverbal model header";
}
}  // namespace

Container Container::from_bytes(std::string_view bytes, const std::string& source) {
  Container c;
  c.source_ = source;
  if (bytes.size() < 9) throw InputError(source, "not a model file (too short: " + std::to_string(bytes.size()) + " bytes)");
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[static_cast<std::size_t>(i)])) << (8 * i);
  if (bytes[8] != '{')  // every model header is a JSON object
    throw InputError(source, "not a model file (" + describe_non_model(bytes) + ")");
  if (n > bytes.size() - 8 || n > (100u << 20))
    throw InputError(source, "model file is truncated: its header says " + std::to_string(n) + " bytes, the file has " +
                                 std::to_string(bytes.size() - 8) + " after the length");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.substr(8, n));
  } catch (const std::exception& e) {
    throw InputError(source, std::string("not a model file (header is not JSON: ") + printable_text(e.what()) + ")");
  }
  if (!header.is_object()) throw InputError(source, "not a model file (header is not a JSON object)");
  const std::string_view data = bytes.substr(8 + n);
  if (header.contains("__metadata__")) {
    const auto& meta = header["__metadata__"];
    if (!meta.is_object()) throw InputError(source, "__metadata__ is not an object");
    for (auto it = meta.begin(); it != meta.end(); ++it) {
      if (!it.value().is_string()) {
        throw InputError(source, "metadata '" + printable_text(it.key()) + "' is not a string");
      }
      c.metadata[it.key()] = it.value().get<std::string>();
    }
  }
  std::size_t covered = 0;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") continue;
    const auto& e = it.value();
    try {
      Tensor t;
      t.dtype = json_value<std::string>(e, "dtype");
      t.shape = json_value<std::vector<std::int64_t>>(e, "shape");
      const auto off = json_value<std::vector<std::uint64_t>>(e, "data_offsets");
      const std::size_t esize = dtype_size(t.dtype);
      if (esize == 0) {
        throw InputError(source, "array '" + printable_text(it.key()) + "' has unsupported dtype " +
                                     printable_text(t.dtype));
      }
      if (off.size() != 2 || off[0] > off[1] || off[1] > data.size())
        throw InputError(source, "array '" + printable_text(it.key()) + "' lies outside the file (truncated?)");
      // The element count may not exceed what the file's data can hold: checked before each product, so a
      // shape like [2^40, 2^40] is refused here instead of wrapping around to a small count.
      bool empty = false;
      for (auto d : t.shape) {
        if (d < 0 || d > (1LL << 40)) {
          throw InputError(source, "array '" + printable_text(it.key()) + "' has a bad shape");
        }
        empty = empty || d == 0;
      }
      const std::uint64_t max_count = data.size() / esize;
      std::uint64_t count = empty ? 0 : 1;
      for (auto d : t.shape) {
        if (empty) break;
        const auto dim = static_cast<std::uint64_t>(d);
        if (count > max_count / dim) {
          throw InputError(source, "array '" + printable_text(it.key()) + "' has a shape larger than the file (" +
                                       std::to_string(data.size()) + " data bytes)");
        }
        count *= dim;
      }
      if (off[1] - off[0] != count * esize)
        throw InputError(source, "array '" + printable_text(it.key()) + "' size does not match its shape");
      t.bytes.assign(data.substr(off[0], off[1] - off[0]));
      covered = std::max<std::size_t>(covered, off[1]);
      c.tensors[it.key()] = std::move(t);
    } catch (const nlohmann::json::exception& ex) {
      throw InputError(source, "array '" + printable_text(it.key()) + "' has a malformed header entry (" +
                                   printable_text(ex.what()) + ")");
    }
  }
  if (data.size() != covered && !c.tensors.empty())
    throw InputError(source, "file has " + std::to_string(data.size() - covered) + " unexpected trailing bytes");
  auto sum = c.metadata.find("coverbal.data_sha256");
  if (sum != c.metadata.end() && sum->second != sha256_hex(data.substr(0, covered)))
    throw InputError(source, "model file is corrupted (data checksum mismatch)");
  return c;
}

void Container::save(const std::string& path) const { write_file_atomically(path, to_bytes()); }

Container Container::load(const std::string& path) { return from_bytes(read_file(path), path); }

std::string sha256_hex(std::string_view bytes) {
  Sha256 h;
  h.update(bytes.data(), bytes.size());
  return h.hex();
}

std::string sha256_file(const std::string& path) {
  std::ifstream in(path_from_utf8(path), std::ios::binary);
  if (!in) throw InputError(path, "cannot open file to hash it");
  Sha256 h;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.update(buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  return h.hex();
}

}  // namespace coverbal::model
