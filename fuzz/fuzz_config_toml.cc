// libFuzzer target: --config FILE.toml (apps/cli/vocabulary.h ApplyConfigFile over CLI11's
// ConfigTOML), on an app with discsim's kinds of options: quantities, a string, an integer, a
// flag. Every fault must be disc::InvalidArgument naming the file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "apps/cli/vocabulary.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/disc_fuzz_config_" + std::to_string(getpid()) + ".toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  CLI::App app{"fuzz"};
  std::string config, preset = "ruellia", phi_grid;
  int threads = 0;
  bool resume = false;
  disc::cli::AddConfigOption(&app, &config);
  app.add_option("--preset", preset, "preset");
  disc::cli::AddThreadsOption(&app, &threads);
  app.add_flag("--resume", resume, "flag");
  disc::cli::AddQuantityGrid(&app, "phi-deg", &phi_grid);
  disc::cli::QuantityOptions q;
  disc::cli::AddQuantities(&app, {"speed", "height", "cd", "e", "mass"}, &q);
  char arg0[] = "fuzz";
  char* argv[] = {arg0};
  app.parse(1, argv);
  try {
    disc::cli::ApplyConfigFile(&app, path);
    (void)q.Given();
  } catch (const disc::InvalidArgument&) {
  }
  return 0;
}
