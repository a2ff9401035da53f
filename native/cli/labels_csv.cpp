// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/labels_csv.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace coverbal::cli {

std::string format_labels_csv(const std::vector<int>& labels, double fps, const std::vector<std::string>& names,
                              const Eigen::MatrixXd& marginals) {
  std::ostringstream os;
  os << "frame,time_s,label,name";
  const bool with_p = marginals.rows() == static_cast<Eigen::Index>(labels.size()) && marginals.cols() == static_cast<Eigen::Index>(names.size());
  if (with_p)
    for (const auto& n : names) os << ",p_" << n;
  os << "\n";
  char buf[64];
  for (size_t t = 0; t < labels.size(); ++t) {
    std::snprintf(buf, sizeof buf, "%.6f", t / fps);
    os << t << ',' << buf << ',' << labels[t] << ',' << names.at(static_cast<size_t>(labels[t]));
    if (with_p)
      for (Eigen::Index k = 0; k < marginals.cols(); ++k) {
        std::snprintf(buf, sizeof buf, "%.4f", marginals(static_cast<Eigen::Index>(t), k));
        os << ',' << buf;
      }
    os << "\n";
  }
  return os.str();
}

namespace {

// One CSV record split on `sep`; a cell may be quoted ("a,b", "" for a quote). Surrounding blanks and a
// trailing CR are dropped.
std::vector<std::string> split_cells(const std::string& line, char sep) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false, was_quoted = false;
  auto finish = [&] {
    if (!was_quoted) {
      const size_t b = cell.find_first_not_of(" \t\r");
      const size_t e = cell.find_last_not_of(" \t\r");
      cell = b == std::string::npos ? std::string() : cell.substr(b, e - b + 1);
    }
    cells.push_back(cell);
    cell.clear();
    was_quoted = false;
  };
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"' && cell.find_first_not_of(" \t") == std::string::npos) {
      cell.clear();
      quoted = was_quoted = true;
    } else if (c == sep) {
      finish();
    } else if (!(was_quoted && (c == ' ' || c == '\t' || c == '\r'))) {
      cell += c;
    }
  }
  finish();
  return cells;
}

// A whole-cell integer in [lo, hi], or false.
bool parse_int(const std::string& text, long long lo, long long hi, long long& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size() || errno == ERANGE || v < lo || v > hi) return false;
  out = v;
  return true;
}

}  // namespace

std::vector<int> parse_labels_csv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  long line_no = 0;
  if (!std::getline(in, line)) throw InputError(source, "empty label file (expected a header with a 'label' column)");
  ++line_no;
  if (line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // spreadsheet exports start with a BOM
  // Spreadsheets in many locales write ';' or tabs: take the separator the header uses.
  char sep = ',';
  if (line.find(',') == std::string::npos) {
    if (line.find(';') != std::string::npos) sep = ';';
    else if (line.find('\t') != std::string::npos) sep = '\t';
  }
  const auto header = split_cells(line, sep);
  int col = -1, frame_col = -1;
  for (size_t i = 0; i < header.size(); ++i) {
    for (auto [name, slot] : {std::pair<const char*, int*>{"label", &col}, {"frame", &frame_col}}) {
      if (header[i] != name) continue;
      if (*slot >= 0)
        throw InputError(source, 1, std::string("header has two '") + name + "' columns (" +
                                        std::to_string(*slot + 1) + " and " + std::to_string(i + 1) + ")");
      *slot = static_cast<int>(i);
    }
  }
  if (col < 0)
    throw InputError(source, 1, "header has no 'label' column (found: " + printable_text(line.substr(0, 80)) + ")");
  std::vector<int> labels;
  const size_t needed = static_cast<size_t>(std::max(col, frame_col)) + 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \r\t") == std::string::npos) continue;
    const auto cells = split_cells(line, sep);
    if (cells.size() < needed)
      throw InputError(source, line_no, "row has " + std::to_string(cells.size()) + " cells, the header needs " +
                                            std::to_string(needed));
    long long v = 0;
    const std::string& cell = cells[static_cast<size_t>(col)];
    if (!parse_int(cell, 0, 1 << 20, v))
      throw InputError(source, line_no, "label '" + printable_text(cell.substr(0, 40)) +
                                            "' is not a label number (an integer 0, 1, ...)");
    if (frame_col >= 0) {
      long long f = 0;
      const std::string& fc = cells[static_cast<size_t>(frame_col)];
      if (!parse_int(fc, 0, 1LL << 40, f) || f != static_cast<long long>(labels.size()))
        throw InputError(source, line_no, "frame '" + printable_text(fc.substr(0, 40)) +
                                              "': frames must be in order without gaps (expected frame " +
                                              std::to_string(labels.size()) + ")");
    }
    labels.push_back(static_cast<int>(v));
  }
  if (labels.empty()) throw InputError(source, "no label rows");
  return labels;
}

std::vector<int> read_labels_csv(const std::string& path) { return parse_labels_csv(read_file(path), path); }

}  // namespace coverbal::cli
