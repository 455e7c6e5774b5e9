// The project's track CSV format, the one owner of it (STYLE.md "Data formats"). Used by
// disctrack (writes), discsim fly --trajectory (writes) and discfit (reads).
//
//   # key: value          metadata lines (tool, version, source, fps, calibration, parameters)
//   t_s,x_m,y_m,...       one header row, unit-suffixed column names
//   0,0.0,1.0,...         one row per sample, all numeric, finite
//
// Readers are locale-independent, consume every token fully and report path:line.
//
// The reader also takes OSP Tracker's data exports (File > Export > Data): a first line with the
// track's name only (kept as metadata `track_name`), then a header such as `t x y` and the rows,
// separated by tabs or commas (the header's separator: a tab if it holds one, else a comma).
// Units are the user's to state (discfit --units cm).
#pragma once

#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "core/format.h"

namespace disc {

struct TrackTable {
  std::vector<std::pair<std::string, std::string>> metadata;  // in file order
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;  // rows[i][j] is column j of sample i
  std::vector<long> row_lines;            // 1-based source line of each row (0 if not read)

  int Column(const std::string& name) const;  // -1 when absent
  bool HasColumn(const std::string& name) const { return Column(name) >= 0; }
  // Values of a column; throws InputError(source, 0, "missing column NAME") when absent.
  std::vector<double> Values(const std::string& name) const;
  // Metadata lookup (first match); `fallback` when absent.
  std::string Meta(const std::string& key, const std::string& fallback = "") const;
  void SetMeta(const std::string& key, const std::string& value);  // replaces or appends
  std::string source;  // path it was read from (for messages)
};

// Parses a track table. Throws InputError naming `name:line` on malformed content: no header,
// a row with the wrong number of fields, a field that is not a finite number, duplicate columns.
TrackTable ReadTrackCsv(std::istream& in, const std::string& name);
TrackTable ReadTrackCsv(const std::string& path);

// Checks the rules for a track: columns t_s, x_m, y_m present, at least `min_points` rows,
// t_s strictly increasing. Throws InputError with the offending line.
void ValidateTrack(const TrackTable& t, std::size_t min_points = 2);

// Writes with full double precision (17 significant digits, shortest round-trip form).
void WriteTrackCsv(std::ostream& out, const TrackTable& t);
void WriteTrackCsv(const std::string& path, const TrackTable& t);  // atomic

// Locale-independent full-token number parsing; returns false unless the whole token is a
// finite number.
bool ParseFiniteDouble(const std::string& token, double* value);

// The `# format:` metadata of disctrack's summary.csv (one row per seed, not a track): readers
// of tracks skip such a file when a glob such as tracks/*.csv picks it up.
inline constexpr const char* kSummaryFormat = "discflight-summary 1";
// True when the file's metadata says it is such a summary (reads only its leading lines).
bool IsSummaryTable(const std::string& path);

}  // namespace disc
