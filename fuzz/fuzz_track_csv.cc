// libFuzzer target: the track CSV reader (apps/common/track_csv.h). Any input either parses or
// throws disc::InputError; anything else (a crash, another exception, a sanitizer report) is a
// bug. Run: scripts/fuzz.sh (README, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "apps/common/track_csv.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const disc::TrackTable t = disc::ReadTrackCsv(in, "fuzz.csv");
    for (const auto& row : t.rows) {
      if (row.size() != t.columns.size()) __builtin_trap();  // the reader's promise
    }
    disc::ValidateTrack(t, 2);
  } catch (const disc::InputError&) {
  }
  return 0;
}
