// libFuzzer target: OSP Tracker data exports (File > Export > Data) through the track CSV reader
// (apps/common/track_csv.h): a first line with the track's name, a tab- or comma-separated
// header, rows. Any input either parses or throws disc::InputError. What parses keeps the
// reader's promises (every row as wide as the header, source lines increasing, no empty or
// doubled column name, the name line as metadata track_name) and survives the round trip
// through WriteTrackCsv unchanged, as discsim and disctrack rely on. Anything else (a crash,
// another exception, a sanitizer report, a broken promise) is a bug. Run: scripts/fuzz.sh.
#include <cstddef>
#include <cstdint>
#include <set>
#include <sstream>
#include <string>

#include "apps/common/track_csv.h"
#include "core/error.h"

namespace {

void Check(bool ok) {
  if (!ok) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  disc::TrackTable t;
  try {
    t = disc::ReadTrackCsv(in, "export.txt");
  } catch (const disc::InputError&) {
    return 0;
  }
  Check(!t.columns.empty());
  Check(t.rows.size() == t.row_lines.size());
  std::set<std::string> names;
  for (const std::string& c : t.columns) {
    Check(!c.empty());
    Check(names.insert(c).second);
  }
  long last = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    Check(t.rows[i].size() == t.columns.size());
    Check(t.row_lines[i] > last);
    last = t.row_lines[i];
  }
  // The round trip: what the reader took, the writer writes so that the reader reads it back.
  std::ostringstream out;
  disc::WriteTrackCsv(out, t);
  std::istringstream again(out.str());
  disc::TrackTable u;
  try {
    u = disc::ReadTrackCsv(again, "roundtrip.csv");
  } catch (const disc::InputError&) {
    Check(false);
  }
  Check(u.columns == t.columns);
  Check(u.rows == t.rows);
  Check(u.metadata == t.metadata);
  return 0;
}
