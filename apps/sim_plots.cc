#include "apps/sim_plots.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <ostream>
#include <set>
#include <sstream>

#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "core/error.h"
#include "core/format.h"

namespace disc {
namespace {

std::string Common(const std::string& title) {
  return "set title " + GnuplotText(title) +
         " noenhanced\nset grid\nset key outside right top box opaque noenhanced\n"
         "set datafile missing 'NaN'\n";
}

}  // namespace

std::vector<std::string> PlotFlight(const FlightResult& r, double mass_kg,
                                    const std::string& title_in, const std::string& prefix,
                                    const PlotOptions& opt, std::ostream& log,
                                    const FlightOverlay& overlay) {
  if (r.trajectory.size() < 2) throw InvalidArgument("--plot: the flight has no trajectory");
  FigureWriter fw(prefix, opt);
  std::ostringstream d;
  d << "# t_s x_m y_m z_m | lift, drag, magnus, aerodynamic total accelerations (m/s^2) x y z"
       " | alpha_deg phi_deg\n";
  for (const Sample& s : r.trajectory) {
    const auto a = (s.lift + s.drag + s.magnus) / mass_kg;
    d << FormatDouble(s.t_s) << ' ' << FormatDouble(s.r.x()) << ' ' << FormatDouble(s.r.y()) << ' '
      << FormatDouble(s.r.z());
    for (const auto& f : {s.lift / mass_kg, s.drag / mass_kg, s.magnus / mass_kg}) {
      d << ' ' << FormatDouble(f.x()) << ' ' << FormatDouble(f.y()) << ' ' << FormatDouble(f.z());
    }
    d << ' ' << FormatDouble(a.x()) << ' ' << FormatDouble(a.y()) << ' ' << FormatDouble(a.z())
      << ' ' << FormatDouble(s.alpha_rad * 180 / kPi) << ' ' << FormatDouble(s.phi_rad * 180 / kPi)
      << '\n';
  }
  // The lateral extent drawn in the 3-D view: the path's, but at least a tenth of the downrange
  // extent (a planar flight has none), centred on the path.
  double x_lo = r.trajectory.front().r.x(), x_hi = x_lo;
  double z_lo = r.trajectory.front().r.z(), z_hi = z_lo;
  for (const Sample& s : r.trajectory) {
    x_lo = std::min(x_lo, s.r.x());
    x_hi = std::max(x_hi, s.r.x());
    z_lo = std::min(z_lo, s.r.z());
    z_hi = std::max(z_hi, s.r.z());
  }
  const bool observed = !overlay.observed.empty();
  if (observed) {
    d << "\n\n# index 1: observed points t_s x_m y_m z_m (" << overlay.observed_label << ")\n";
    for (const FlightOverlay::Point& p : overlay.observed) {
      d << FormatDouble(p.t_s) << ' ' << FormatDouble(p.x_m) << ' ' << FormatDouble(p.y_m) << ' '
        << FormatDouble(p.z_m) << '\n';
      x_lo = std::min(x_lo, p.x_m);
      x_hi = std::max(x_hi, p.x_m);
      z_lo = std::min(z_lo, p.z_m);
      z_hi = std::max(z_hi, p.z_m);
    }
  }
  const double z_mid = 0.5 * (z_lo + z_hi);
  const double z_half = std::max(0.55 * (z_hi - z_lo), 0.05 * (x_hi - x_lo));
  // Lateral tics 1, 2 or 5 times a power of ten, about three of them: the short axis of an
  // equal-scale view has no room for more.
  const double raw_step = std::max(2 * z_half / 3, 1e-9);
  const double decade = std::pow(10.0, std::floor(std::log10(raw_step)));
  const double lateral_step = decade * (raw_step <= decade       ? 1
                                        : raw_step <= 2 * decade ? 2
                                        : raw_step <= 5 * decade ? 5
                                                                 : 10);
  // The top and 3-D views share the lateral range, so that rounding noise of a planar flight
  // (1e-12 m) is not blown up to fill the top view.
  const std::string lateral_range =
      "set yrange [" + FormatDouble(z_mid - z_half) + ":" + FormatDouble(z_mid + z_half) + "]\n";
  const std::string data = d.str();
  const std::string title = overlay.note.empty() ? title_in : title_in + "\n" + overlay.note;
  const std::string land = r.landed ? "landed after " + TitleNumber(r.flight_time_s) +
                                          " s, range " + TitleNumber(r.range_m) + " m"
                                    : "did not land: " + r.status;
  const std::string obs_title = GnuplotQuote(overlay.observed_label);
  const std::string ground = FormatDouble(overlay.ground_y_m);
  fw.Write("side", data,
           Common("Side view\n" + title + "\n" + land) +
               "set xlabel 'downrange x (m)'\nset ylabel 'height y (m)'\n"
               "plot @DATA@ index 0 using 2:3 with lines lw 2 lc rgb '#1f77b4' title "
               "'trajectory', " +
               ground + " with lines lc rgb 'gray40' dt 2 title 'ground'" +
               (observed ? ", @DATA@ index 1 using 2:3 with points pt 7 ps 0.6 lc rgb '#ff7f0e' "
                           "title " +
                               obs_title
                         : std::string()) +
               "\n");
  fw.Write("top", data,
           Common("Top view\n" + title + "\n" + land) +
               "set xlabel 'downrange x (m)'\nset ylabel 'lateral z (m)'\n" + lateral_range +
               "plot @DATA@ index 0 using 2:4 with lines lw 2 lc rgb '#d62728' title "
               "'trajectory'" +
               (observed ? ", @DATA@ index 1 using 2:4 with points pt 7 ps 0.6 lc rgb '#ff7f0e' "
                           "title " +
                               obs_title
                         : std::string()) +
               "\n");
  // Equal scales on all three axes (`set view equal xyz`): metres against metres.
  fw.Write("3d", data,
           Common("3-D trajectory (equal axis scales)\n" + title + "\n" + land) +
               "set xlabel 'x (m)'\nset ylabel 'z (m)'\nset zlabel 'y (m)' rotate parallel\n"
               "set ticslevel 0\nset view 65,25,1.6\nset view equal xyz\nset yrange [" +
               FormatDouble(z_mid - z_half) + ":" + FormatDouble(z_mid + z_half) + "]\nset ytics " +
               FormatDouble(lateral_step) + "\nset zrange [" + ground +
               ":*]\n"
               "splot @DATA@ index 0 using 2:4:3 with lines lw 2 lc rgb '#2ca02c' title "
               "'trajectory', @DATA@ index 0 using 2:4:(" +
               ground + ") with lines lc rgb 'gray60' title 'ground track'" +
               (observed ? ", @DATA@ index 1 using 2:4:3 with points pt 7 ps 0.5 lc rgb '#ff7f0e' "
                           "title " +
                               obs_title
                         : std::string()) +
               "\n");
  std::string acc = "set multiplot layout 2,2 title " +
                    GnuplotText("Aerodynamic accelerations by force, lab components\n" + title) +
                    " noenhanced\nset grid\nset xlabel 't (s)'\nset ylabel 'a (m/s^2)'\n"
                    "set key below horizontal\nset datafile missing 'NaN'\n";
  const char* names[] = {"lift", "drag", "Magnus", "aerodynamic total"};
  for (int k = 0; k < 4; ++k) {
    const int c = 5 + 3 * k;
    acc += "set title '" + std::string(names[k]) +
           "'\nplot @DATA@ index 0 using 1:" + std::to_string(c) +
           " w l lw 2 title 'x', '' index 0 using 1:" + std::to_string(c + 1) +
           " w l lw 2 title 'y', '' index 0 using 1:" + std::to_string(c + 2) +
           " w l lw 2 title 'z'\n";
  }
  acc += "unset multiplot\n";
  fw.Write("accel", data, acc);
  fw.Write(
      "angles", data,
      "set multiplot layout 2,1 title " + GnuplotText("Orientation of the spin axis\n" + title) +
          " noenhanced\nset grid\nset xlabel 't (s)'\nset key off\n"
          "set ylabel 'alpha (deg)'\nplot @DATA@ index 0 using 1:17 w l lw 2 lc rgb '#9467bd'\n"
          "set ylabel 'phi (deg)'\nplot @DATA@ index 0 using 1:18 w l lw 2 lc rgb '#8c564b'\n"
          "unset multiplot\n");
  if (!fw.gnuplot()) log << "discsim: warning: " << fw.MissingGnuplotNote() << "\n";
  return fw.pictures();
}

namespace {

struct SweepData {
  std::vector<double> heights, phis, spins, betas, speeds;
  // (height, phi, spin, beta, speed) -> range (NaN when not landed)
  std::map<std::tuple<double, double, double, double, double>, double> range;
  std::string model, preset, coefficients;
};

SweepData LoadSweep(const std::string& path) {
  const TrackTable t = ReadTrackCsv(path);
  if (t.Meta("format") != "discflight-sweep 1") {
    throw InputError(path, 0, "not a discsim sweep file (no '# format: discflight-sweep 1')");
  }
  SweepData s;
  s.model = t.Meta("model");
  s.preset = t.Meta("preset");
  // The file keeps every digit; a title needs four.
  const auto coefficient = [&t](const char* key) {
    const std::string text = t.Meta(key, "?");
    double v = 0;
    return ParseFiniteDouble(text, &v) ? TitleNumber(v) : text;
  };
  s.coefficients =
      "C_D " + coefficient("c_d") + ", C_M " + coefficient("c_m") + ", e " + coefficient("e");
  std::set<double> h, p, w, b, v;
  const int ih = t.Column(keys::kHeight), ip = t.Column(keys::kPhi0), iw = t.Column(keys::kSpin),
            ib = t.Column(keys::kBeta0), iv = t.Column(keys::kLaunchSpeed), il = t.Column("landed"),
            ir = t.Column("range_m");
  if (std::min({ih, ip, iw, ib, iv, il, ir}) < 0)
    throw InputError(path, 0, "missing sweep columns");
  for (const auto& row : t.rows) {
    h.insert(row[ih]);
    p.insert(row[ip]);
    w.insert(row[iw]);
    b.insert(row[ib]);
    v.insert(row[iv]);
    s.range[{row[ih], row[ip], row[iw], row[ib], row[iv]}] = row[il] == 1 ? row[ir] : std::nan("");
  }
  s.heights.assign(h.begin(), h.end());
  s.phis.assign(p.begin(), p.end());
  s.spins.assign(w.begin(), w.end());
  s.betas.assign(b.begin(), b.end());
  s.speeds.assign(v.begin(), v.end());
  if (s.range.empty()) throw InputError(path, 0, "the sweep has no rows");
  return s;
}

// A map over a regular grid: the viridis colour scale and black contour lines, each labelled with
// its value (gnuplot draws contour labels with `with labels` on the same data).
std::string ContourMap(int levels, const std::string& label_format) {
  return "set view map\nset pm3d map interpolate 0,0\nset autoscale fix\n"
         "set contour base\nset cntrparam levels " +
         std::to_string(levels) + "\nset cntrlabel onecolor format " + GnuplotQuote(label_format) +
         " font ',9' start 5 interval 60\nset style textbox opaque noborder\n" + ViridisPalette() +
         "set key off\n"
         "splot @DATA@ using 1:2:3 with pm3d notitle, @DATA@ using 1:2:3 with lines "
         "lc rgb 'black' nosurface notitle, @DATA@ using 1:2:3 with labels boxed nosurface "
         "notitle\n";
}

double Nearest(const std::vector<double>& v, double x) {
  return *std::min_element(v.begin(), v.end(),
                           [x](double a, double b) { return std::abs(a - x) < std::abs(b - x); });
}

double Get(const SweepData& s, double h, double p, double w, double b, double v) {
  const auto it = s.range.find({h, p, w, b, v});
  return it == s.range.end() ? std::nan("") : it->second;
}

}  // namespace

std::vector<std::string> PlotSweep(const std::string& sweep_csv, const std::string& prefix,
                                   const PlotOptions& opt, std::ostream& log) {
  const SweepData s = LoadSweep(sweep_csv);
  FigureWriter fw(prefix, opt);
  const double speed = s.speeds.front();
  const double h_map = Nearest(s.heights, 1.0);  // Figs 4.31-4.33 use h = 1 m
  const std::string who = "model " + s.model + ", preset " + s.preset + ", " + s.coefficients;
  // Spins for the maps: those nearest 500, 1000, 1500 Hz (Figs 4.31-4.33).
  std::set<double> map_spins;
  for (double target : {500.0, 1000.0, 1500.0}) map_spins.insert(Nearest(s.spins, target));
  if (s.phis.size() >= 2 && s.betas.size() >= 2) {
    for (double w : map_spins) {
      std::ostringstream d;
      d << "# phi0_deg beta0_deg range_m  (spin " << FormatDouble(w) << " Hz, height "
        << FormatDouble(h_map) << " m, speed " << FormatDouble(speed) << " m/s)\n";
      for (double p : s.phis) {
        for (double b : s.betas)
          d << FormatDouble(p) << ' ' << FormatDouble(b) << ' '
            << FormatDouble(Get(s, h_map, p, w, b, speed)) << '\n';
        d << '\n';
      }
      const std::string name = "range_map_spin" + FormatDouble(w) + "_h" + FormatDouble(h_map);
      fw.Write(name, d.str(),
               Common("Range over launch orientation and angle: spin " + TitleNumber(w) +
                      " Hz, h = " + TitleNumber(h_map) + " m\n" + who) +
                   "set xlabel 'phi_0 (deg)'\nset ylabel 'beta_0 (deg)'\n"
                   "set cblabel 'range (m)'\n" +
                   ContourMap(10, "%.3g m"));
    }
  } else {
    log << "discsim: note: range maps need at least two phi0 and two beta0 values; skipped\n";
  }
  // Best phi0 over (beta0, spin), Fig. 4.34 (h = 0.75 m there).
  const double h_best = Nearest(s.heights, 0.75);
  if (s.phis.size() >= 2) {
    std::ostringstream d;
    d << "# beta0_deg spin_hz best_phi0_deg max_range_m  (height " << FormatDouble(h_best)
      << " m; first strict maximum scanning phi0 upwards, MODEL.md §8)\n";
    for (double b : s.betas) {
      for (double w : s.spins) {
        double best = 0, best_phi = std::nan("");
        for (double p : s.phis) {
          const double r = Get(s, h_best, p, w, b, speed);
          if (r > best) {
            best = r;
            best_phi = p;
          }
        }
        d << FormatDouble(b) << ' ' << FormatDouble(w) << ' ' << FormatDouble(best_phi) << ' '
          << FormatDouble(best) << '\n';
      }
      d << '\n';
    }
    std::string body = Common("Range-maximising phi0, h = " + TitleNumber(h_best) + " m\n" + who);
    if (s.betas.size() >= 2 && s.spins.size() >= 2) {
      body +=
          "set xlabel 'beta_0 (deg)'\nset ylabel 'spin (Hz)'\nset cblabel 'best phi_0 (deg)'\n" +
          ContourMap(8, "%.0f");
    } else {
      body +=
          "set xlabel 'beta_0 (deg)'\nset ylabel 'best phi_0 (deg)'\n"
          "plot @DATA@ using 1:3 with linespoints lw 2 title 'best phi_0'\n";
    }
    fw.Write("best_phi", d.str(), body);
  }
  // Range against phi0 at beta0 nearest 40 degrees (Figs 4.26, 4.29), one line per spin.
  if (s.phis.size() >= 2) {
    const double b = Nearest(s.betas, 40.0);
    std::vector<double> spins = s.spins;
    if (spins.size() > 8) {
      std::vector<double> pick;
      for (int i = 0; i < 8; ++i) pick.push_back(spins[i * (spins.size() - 1) / 7]);
      spins = pick;
    }
    std::ostringstream d;
    d << "# phi0_deg then range_m for spin_hz =";
    for (double w : spins) d << ' ' << FormatDouble(w);
    d << "  (beta0 " << FormatDouble(b) << " deg, height " << FormatDouble(h_map) << " m)\n";
    for (double p : s.phis) {
      d << FormatDouble(p);
      for (double w : spins) d << ' ' << FormatDouble(Get(s, h_map, p, w, b, speed));
      d << '\n';
    }
    std::string body = Common("Range against phi0: beta0 = " + TitleNumber(b) +
                              " deg, h = " + TitleNumber(h_map) + " m\n" + who) +
                       "set xlabel 'phi_0 (deg)'\nset ylabel 'range (m)'\nplot ";
    for (std::size_t i = 0; i < spins.size(); ++i) {
      body += std::string(i ? ", " : "") + "@DATA@ using 1:" + std::to_string(i + 2) +
              " with linespoints lw 2 pt 7 ps 0.5 title '" + TitleNumber(spins[i]) + " Hz'";
    }
    fw.Write("range_vs_phi", d.str(), body + "\n");
  }
  if (!fw.gnuplot()) log << "discsim: warning: " << fw.MissingGnuplotNote() << "\n";
  return fw.pictures();
}

}  // namespace disc
