#include "apps/common/track_csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/atomic_output.h"
#include "core/error.h"

namespace disc {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> Split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(Trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(Trim(cur));
  return out;
}

}  // namespace

bool ParseFiniteDouble(const std::string& token, double* value) {
  if (token.empty()) return false;
  const char* b = token.data();
  const char* e = b + token.size();
  if (*b == '+') ++b;  // from_chars rejects a leading '+'
  const auto res = std::from_chars(b, e, *value);
  return res.ec == std::errc() && res.ptr == e && std::isfinite(*value);
}

int TrackTable::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<double> TrackTable::Values(const std::string& name) const {
  const int c = Column(name);
  if (c < 0) throw InputError(source, 0, "missing column " + name);
  std::vector<double> v;
  v.reserve(rows.size());
  for (const auto& r : rows) v.push_back(r[c]);
  return v;
}

std::string TrackTable::Meta(const std::string& key, const std::string& fallback) const {
  for (const auto& kv : metadata) {
    if (kv.first == key) return kv.second;
  }
  return fallback;
}

void TrackTable::SetMeta(const std::string& key, const std::string& value) {
  for (auto& kv : metadata) {
    if (kv.first == key) {
      kv.second = value;
      return;
    }
  }
  metadata.emplace_back(key, value);
}

TrackTable ReadTrackCsv(std::istream& in, const std::string& name) {
  TrackTable t;
  t.source = name;
  std::string line;
  long ln = 0;
  bool have_header = false;
  char sep = ',';
  // OSP Tracker's data export starts with a line holding only the track's name ("mass A"): a
  // first line without a separator that is not a number, followed by a line with separators.
  std::string pending_name;
  long pending_line = 0;
  const auto set_header = [&](const std::string& s, long at) {
    sep = s.find('\t') != std::string::npos ? '\t' : ',';
    t.columns = Split(s, sep);
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      if (t.columns[i].empty()) throw InputError(name, at, "empty column name in header");
      // A tab-separated header (a Tracker export) may hold commas in a name; the track CSV
      // format cannot write such a name back (found by fuzz_tracker_export).
      if (t.columns[i].find(',') != std::string::npos) {
        throw InputError(name, at,
                         "column name \"" + t.columns[i] +
                             "\" holds a comma (tab-separated header): rename the column");
      }
      for (std::size_t j = 0; j < i; ++j) {
        if (t.columns[i] == t.columns[j]) {
          throw InputError(name, at, "duplicate column " + t.columns[i]);
        }
      }
    }
    have_header = true;
  };
  const auto add_row = [&](const std::string& s, long at) {
    const std::vector<std::string> f = Split(s, sep);
    if (f.size() != t.columns.size()) {
      throw InputError(name, at,
                       "expected " + std::to_string(t.columns.size()) + " fields, got " +
                           std::to_string(f.size()) +
                           (sep == '\t' ? " (tab-separated)" : " (comma-separated)"));
    }
    std::vector<double> row(f.size());
    for (std::size_t j = 0; j < f.size(); ++j) {
      if (!ParseFiniteDouble(f[j], &row[j])) {
        throw InputError(
            name, at,
            "column " + t.columns[j] + ": expected a finite number, got \"" + f[j] + "\"");
      }
    }
    t.rows.push_back(std::move(row));
    t.row_lines.push_back(at);
  };
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::string s = Trim(line);
    // A UTF-8 BOM before the header is no content: on line 1, and also repeated, after blank
    // lines or spaces (fuzz_tracker_export: kept, it started the first column's name, and the
    // file written back lost it).
    while (!have_header && s.rfind("\xEF\xBB\xBF", 0) == 0) s = Trim(s.substr(3));
    if (s.empty()) continue;
    if (s[0] == '#') {
      if (have_header) continue;  // comments after the header are ignored
      const std::string body = Trim(s.substr(1));
      // "key: value", also without the space ("spin_hz:500"); the key is one word.
      const auto colon = body.find(':');
      const std::string key = colon == std::string::npos ? "" : Trim(body.substr(0, colon));
      if (!key.empty() && key.find_first_of(" \t") == std::string::npos) {
        t.metadata.emplace_back(key, Trim(body.substr(colon + 1)));
      }
      continue;
    }
    const bool separated = s.find_first_of(",\t") != std::string::npos;
    if (!have_header && pending_name.empty()) {
      double v = 0;
      if (!separated && !ParseFiniteDouble(s, &v) && t.rows.empty()) {
        pending_name = s;  // a name line, or the header of a one-column table
        pending_line = ln;
        continue;
      }
      set_header(s, ln);
      continue;
    }
    if (!have_header) {  // the line after a candidate name line
      if (separated) {
        t.SetMeta("track_name", pending_name);
        set_header(s, ln);
        continue;
      }
      set_header(pending_name, pending_line);  // one column: the first line was its header
    }
    add_row(s, ln);
  }
  if (in.bad()) throw InputError(name, ln, "read error");
  if (!have_header && !pending_name.empty()) set_header(pending_name, pending_line);
  if (!have_header) throw InputError(name, 0, "no header row (file empty?)");
  return t;
}

TrackTable ReadTrackCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  return ReadTrackCsv(in, path);
}

void ValidateTrack(const TrackTable& t, std::size_t min_points) {
  for (const char* c : {"t_s", "x_m", "y_m"}) {
    if (!t.HasColumn(c)) throw InputError(t.source, 0, std::string("missing column ") + c);
  }
  if (t.rows.size() < min_points) {
    throw InputError(t.source, 0,
                     "too few points: " + std::to_string(t.rows.size()) + " (need at least " +
                         std::to_string(min_points) + ")");
  }
  const int ct = t.Column("t_s");
  for (std::size_t i = 1; i < t.rows.size(); ++i) {
    if (!(t.rows[i][ct] > t.rows[i - 1][ct])) {
      throw InputError(t.source, t.row_lines.empty() ? 0 : t.row_lines[i],
                       "t_s must increase strictly (" + FormatDouble(t.rows[i][ct]) + " after " +
                           FormatDouble(t.rows[i - 1][ct]) + ")");
    }
  }
}

void WriteTrackCsv(std::ostream& out, const TrackTable& t) {
  for (const auto& kv : t.metadata) out << "# " << kv.first << ": " << kv.second << "\n";
  for (std::size_t j = 0; j < t.columns.size(); ++j) out << (j ? "," : "") << t.columns[j];
  out << "\n";
  for (const auto& r : t.rows) {
    for (std::size_t j = 0; j < r.size(); ++j) out << (j ? "," : "") << FormatDouble(r[j]);
    out << "\n";
  }
}

void WriteTrackCsv(const std::string& path, const TrackTable& t) {
  AtomicFile f(path);
  WriteTrackCsv(f.stream(), t);
  f.Commit();
}

bool IsSummaryTable(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int k = 0; k < 5 && std::getline(in, line); ++k) {
    if (line.rfind("# format:", 0) == 0) return line.find(kSummaryFormat) != std::string::npos;
    if (line.empty() || line[0] != '#') break;
  }
  return false;
}

}  // namespace disc
