// libFuzzer target: the coefficient JSON reader (apps/common/coefficients_json.h). Every fault
// must come out as disc::InputError naming the file; a library exception escaping is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "apps/common/coefficients_json.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const disc::CoefficientFile f = disc::ParseCoefficientFile(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    (void)disc::ToJson(f).dump();  // what was read can be written again
  } catch (const disc::InputError&) {
  }
  return 0;
}
