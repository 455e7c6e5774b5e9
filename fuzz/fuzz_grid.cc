// libFuzzer target: the sweep grid parser (apps/discsim.h ParseGrid): start:stop:step, a,b,c or
// one value. Any input gives finite values in bounded number or disc::InvalidArgument.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "apps/discsim.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 256) return 0;  // a grid is one command-line word
  try {
    const std::vector<double> v =
        disc::ParseGrid(std::string(reinterpret_cast<const char*>(data), size), "phi-deg");
    if (v.empty() || v.size() > 10000001) __builtin_trap();
    for (double x : v) {
      if (!std::isfinite(x)) __builtin_trap();
    }
  } catch (const disc::InvalidArgument&) {
  }
  return 0;
}
