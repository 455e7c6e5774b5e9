#include "apps/fit_plots.h"

#include <cmath>
#include <ostream>
#include <sstream>

#include "apps/common/json_keys.h"
#include "core/error.h"
#include "core/format.h"

namespace disc {
namespace {

std::string CoefficientLine(const nlohmann::json& fit) {
  std::string s;
  const std::pair<const char*, const char*> names[] = {
      {keys::kCD, "C_D"}, {keys::kCM, "C_M"}, {keys::kE, "e"}};
  // A per-track fit's top-level values are population means (their spread is in `summary`).
  const bool per_track = fit.value("mode", std::string()) == "per-track";
  for (const auto& [key, label] : names) {
    const auto& c = fit.at("coefficients").at(key);
    s += std::string(s.empty() ? (per_track ? "per-track fits, means: " : "") : ", ") + label +
         " " + TitleNumber(c.at("value").get<double>());
    if (c.contains("stderr") && c.at("stderr").is_number() && c.at("stderr").get<double>() >= 0) {
      s += " ± " + FormatSig(c.at("stderr").get<double>(), 2);
    } else if (!c.value("fitted", false)) {
      s += " (fixed)";
    } else if (per_track && fit.contains("summary") && fit.at("summary").contains(key)) {
      const auto& sum = fit.at("summary").at(key);
      const int n = sum.value("n", 0);
      if (n >= 2 && sum.contains("sd") && sum.at("sd").is_number()) {
        s += " (sd " + FormatSig(sum.at("sd").get<double>(), 2) + ", n " + std::to_string(n) + ")";
      } else if (n == 0) {
        s += " (not identifiable)";
      }
    } else {
      s += " (not identifiable)";
    }
  }
  return s;
}

}  // namespace

std::vector<std::string> PlotFit(const nlohmann::json& fit,
                                 const std::vector<TrackTable>& residuals,
                                 const std::string& prefix, const PlotOptions& opt,
                                 std::ostream& log) {
  if (residuals.empty()) throw InvalidArgument("--plot: no tracks to draw");
  FigureWriter fw(prefix, opt);
  const std::string coef = CoefficientLine(fit);
  const std::string model = fit.value("model", std::string("?"));
  // One data file with a block per track (gnuplot `index`), for the paths and the residuals.
  std::ostringstream d;
  d << "# one block per track (gnuplot index i): t_s x_obs_m y_obs_m x_pred_m y_pred_m "
       "x_res_mm y_res_mm [z_obs_m z_pred_m z_res_mm]\n";
  std::vector<std::string> sources;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    sources.push_back(residuals[i].Meta("source", "track " + std::to_string(i + 1)));
  }
  const std::vector<std::string> names = ShortTrackNames(sources);
  const TrackStyle style(residuals.size());
  // With many tracks a few are named by a label at their last observed point.
  std::string path_labels;
  std::vector<std::string> residual_labels(3);
  bool three_d = false;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const TrackTable& t = residuals[i];
    const bool z = t.HasColumn("z_obs_m");
    three_d = three_d || z;
    const auto ts = t.Values("t_s"), xo = t.Values("x_obs_m"), yo = t.Values("y_obs_m"),
               xp = t.Values("x_pred_m"), yp = t.Values("y_pred_m"), xr = t.Values("x_res_m"),
               yr = t.Values("y_res_m");
    std::vector<double> zo, zp, zr;
    if (z) {
      zo = t.Values("z_obs_m");
      zp = t.Values("z_pred_m");
      zr = t.Values("z_res_m");
    }
    const std::string& name = names[i];
    d << "# track " << i + 1 << ": " << name << "\n";
    if (!ts.empty()) {
      const std::string label = std::to_string(i + 1) + " " + name;
      path_labels += style.Label(i, label, xo.back(), yo.back());
      residual_labels[0] += style.Label(i, label, ts.back(), 1e3 * xr.back());
      residual_labels[1] += style.Label(i, label, ts.back(), 1e3 * yr.back());
      if (z) residual_labels[2] += style.Label(i, label, ts.back(), 1e3 * zr.back());
    }
    for (std::size_t k = 0; k < ts.size(); ++k) {
      d << FormatDouble(ts[k]) << ' ' << FormatDouble(xo[k]) << ' ' << FormatDouble(yo[k]) << ' '
        << FormatDouble(xp[k]) << ' ' << FormatDouble(yp[k]) << ' ' << FormatDouble(1e3 * xr[k])
        << ' ' << FormatDouble(1e3 * yr[k]);
      if (z)
        d << ' ' << FormatDouble(zo[k]) << ' ' << FormatDouble(zp[k]) << ' '
          << FormatDouble(1e3 * zr[k]);
      d << '\n';
    }
    d << "\n\n";
  }
  const std::string data = d.str();
  const std::string head =
      "set grid\nset key outside right top box opaque noenhanced\n" + style.Setup();
  std::string paths =
      "set title " +
      GnuplotText("Observed (points) and fitted (lines) paths of " + std::to_string(names.size()) +
                  (names.size() == 1 ? " track" : " tracks") + ", model " + model + "\n" + coef) +
      " noenhanced\n" + head + path_labels + "set xlabel 'x (m)'\nset ylabel 'y (m)'\nplot ";
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string idx = std::to_string(i), lc = style.Colour(i);
    paths += std::string(i ? ", " : "") + "@DATA@ index " + idx +
             " using 2:3 with points pt 7 ps 0.6 " + lc + " " +
             style.Title(names[i] + " observed") + ", @DATA@ index " + idx +
             " using 4:5 with lines lw 2 " + lc + " " + style.Title(names[i] + " fitted");
  }
  fw.Write("paths", data, paths + "\n");
  const int panels = three_d ? 3 : 2;
  std::string res = "set multiplot layout " + std::to_string(panels) + ",1 title " +
                    GnuplotText("Residuals (fitted - observed) over time\n" + coef) +
                    " noenhanced\n" + head + "set xlabel 't (s)'\n";
  const char* axis[3] = {"x", "y", "z"};
  const int col[3] = {6, 7, 10};
  for (int a = 0; a < panels; ++a) {
    res += "unset label\n" + residual_labels[a] + "set ylabel '" + std::string(axis[a]) +
           " residual (mm)'\nplot ";
    for (std::size_t i = 0; i < names.size(); ++i) {
      res += std::string(i ? ", " : "") + "@DATA@ index " + std::to_string(i) +
             " using 1:" + std::to_string(col[a]) + " with linespoints pt 7 ps 0.4 " +
             style.Colour(i) + " " + style.Title(names[i]);
    }
    res += "\n";
  }
  fw.Write("residuals", data, res + "unset multiplot\n");
  // Correlation of the fitted shared coefficients.
  if (fit.contains("correlation") && fit.at("correlation").contains("matrix") &&
      !fit.at("correlation").at("parameters").empty()) {
    const auto& names_j = fit.at("correlation").at("parameters");
    const auto& m = fit.at("correlation").at("matrix");
    std::ostringstream c;
    c << "# row col correlation  (parameters:";
    for (const auto& n : names_j) c << ' ' << n.get<std::string>();
    c << ")\n";
    const std::size_t n = names_j.size();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < n; ++j) {
        c << i << ' ' << j << ' '
          << FormatDouble(m.at(i).at(j).is_number() ? m.at(i).at(j).get<double>() : NAN) << '\n';
      }
      c << '\n';
    }
    std::string tics;
    for (std::size_t i = 0; i < n; ++i) {
      tics += std::string(i ? ", " : "") + GnuplotQuote(names_j.at(i).get<std::string>()) + " " +
              std::to_string(i);
    }
    std::string body = "set title " +
                       GnuplotText("Correlation of the fitted coefficients\n" + coef) +
                       " noenhanced\nset xtics (" + tics + ")\nset ytics (" + tics +
                       ")\nset xrange [-0.5:" + std::to_string(n - 0.5) + "]\nset yrange [" +
                       std::to_string(n - 0.5) +
                       ":-0.5]\nset cbrange [-1:1]\nset cblabel "
                       "'correlation'\nset palette defined (-1 '#2166ac', 0 'white', 1 '#b2182b')\n"
                       "set size ratio -1\nunset key\n"
                       "plot @DATA@ using 1:2:3 with image, @DATA@ using 1:2:(sprintf('%.3f', $3)) "
                       "with labels font 'Sans,14'\n";
    fw.Write("correlation", c.str(), body);
  } else {
    log << "discfit: note: no fitted coefficients with a covariance: correlation figure skipped\n";
  }
  if (!fw.gnuplot()) log << "discfit: warning: " << fw.MissingGnuplotNote() << "\n";
  return fw.pictures();
}

}  // namespace disc
