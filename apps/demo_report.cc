// demo_report: the last step of scripts/demo.sh. Prints the coefficients used to make the demo
// video against those discfit recovered, and the dispersal range predicted with each.
//
//   demo_report FIT.json C_D C_M E TRUE_FLIGHT.json FITTED_FLIGHT.json
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "apps/common/coefficients_json.h"
#include "apps/common/track_csv.h"
#include "core/error.h"

namespace {

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw disc::InputError(path, 0, "cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw disc::InputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
}

double Arg(const char* s, const char* what) {
  double v;
  if (!disc::ParseFiniteDouble(s, &v)) {
    throw disc::InvalidArgument(std::string(what) + ": expected a number, got '" + s + "'");
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr,
                 "usage: demo_report FIT.json C_D C_M E TRUE_FLIGHT.json FITTED_FLIGHT.json\n");
    return 2;
  }
  try {
    const disc::CoefficientFile fit = disc::ReadCoefficientFile(argv[1]);
    const double truth[3] = {Arg(argv[2], "C_D"), Arg(argv[3], "C_M"), Arg(argv[4], "e")};
    const disc::CoefficientEntry* got[3] = {&fit.c_d, &fit.c_m, &fit.e};
    const char* names[3] = {"C_D", "C_M", "e"};
    std::printf("\n%-5s %10s %12s %12s %22s  %s\n", "", "true", "recovered", "stderr",
                "95% interval", "truth inside?");
    for (int i = 0; i < 3; ++i) {
      const disc::CoefficientEntry& c = *got[i];
      if (!c.fitted) {
        std::printf("%-5s %10.4f %12.4f %12s %22s  fixed (%s)\n", names[i], truth[i], c.value, "-",
                    "-", c.note.c_str());
      } else if (!c.identifiable || c.std_error < 0) {
        std::printf("%-5s %10.4f %12.4f %12s %22s  %s\n", names[i], truth[i], c.value, "-", "-",
                    c.note.c_str());
      } else {
        // The fit file's own 95 % interval (log-scale, bounded for e); value +- 1.96 se only for
        // a file without one.
        const double lo = c.has_ci95 ? c.ci95_low : c.value - 1.96 * c.std_error;
        const double hi = c.has_ci95 ? c.ci95_high : c.value + 1.96 * c.std_error;
        char interval[64];
        std::snprintf(interval, sizeof interval, "[%.4f, %.4f]", lo, hi);
        std::printf("%-5s %10.4f %12.4f %12.4f %22s  %s\n", names[i], truth[i], c.value,
                    c.std_error, interval, truth[i] >= lo && truth[i] <= hi ? "yes" : "NO");
      }
    }
    const nlohmann::json a = ReadJson(argv[5]), b = ReadJson(argv[6]);
    const double ra = a.at("range_m").get<double>(), rb = b.at("range_m").get<double>();
    std::printf("\npredicted dispersal range (%s):\n",
                a.at("parameters").at("model").get<std::string>().c_str());
    std::printf("  with the true coefficients      %8.3f m  (flight time %.3f s)\n", ra,
                a.at("flight_time_s").get<double>());
    std::printf("  with the fitted coefficients    %8.3f m  (flight time %.3f s)\n", rb,
                b.at("flight_time_s").get<double>());
    std::printf("  difference                      %8.3f m  (%.1f %%)\n", rb - ra,
                100 * (rb - ra) / ra);
    return 0;
  } catch (const disc::Error& e) {
    std::fprintf(stderr, "demo_report: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "demo_report: error: %s\n", e.what());
    return 1;
  }
}
