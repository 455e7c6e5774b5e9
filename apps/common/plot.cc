#include "apps/common/plot.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"

namespace disc {

void PlotOptions::Validate() const {
  if (format != "png" && format != "svg" && format != "pdf") {
    throw InvalidArgument("--plot-format '" + format + "': expected png, svg or pdf");
  }
  if (width_px < 200 || height_px < 150 || width_px > 10000 || height_px > 10000) {
    throw InvalidArgument("--plot-size " + std::to_string(width_px) + "x" +
                          std::to_string(height_px) + ": expected 200..10000 x 150..10000 pixels");
  }
}

bool GnuplotAvailable() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string GnuplotQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string GnuplotText(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '\n')
      q += "\\n";
    else if (c == '"' || c == '\\')
      q += std::string("\\") + c;
    else
      q += c;
  }
  return q + "\"";
}

std::string TitleNumber(double v) { return FormatSig(v, 4); }

std::string ViridisPalette() {
  // matplotlib's viridis at 0, 1/9, ..., 1.
  return "set palette defined (0 '#440154', 1 '#482878', 2 '#3e4989', 3 '#31688e', "
         "4 '#26828e', 5 '#1f9e89', 6 '#35b779', 7 '#6ece58', 8 '#b5de2b', 9 '#fde725')\n";
}

TrackStyle::TrackStyle(std::size_t n_tracks)
    : n_(n_tracks), every_(n_tracks < kManyTracks ? 1 : (n_tracks + 7) / 8) {}

std::string TrackStyle::Setup() const {
  if (!many()) return "";
  return ViridisPalette() + "unset key\nset cbrange [1:" + std::to_string(n_) +
         "]\nset cblabel 'track number'\nset colorbox\n";
}

std::string TrackStyle::Colour(std::size_t i) const {
  if (!many()) return "lc " + std::to_string(i + 1);
  return "lc palette cb " + std::to_string(i + 1);
}

std::string TrackStyle::Title(const std::string& label) const {
  return many() ? std::string("notitle") : "title " + GnuplotQuote(label);
}

bool TrackStyle::Labelled(std::size_t i) const {
  return many() && (i % every_ == 0 || i + 1 == n_);
}

std::string TrackStyle::Label(std::size_t i, const std::string& text, double x, double y) const {
  if (!Labelled(i)) return "";
  return "set label " + GnuplotQuote(text) + " at first " + FormatDouble(x) + "," +
         FormatDouble(y) + " offset char 0.5,0.5 noenhanced font ',9' tc palette cb " +
         std::to_string(i + 1) + " front\n";
}

std::vector<std::string> ShortTrackNames(const std::vector<std::string>& paths) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  bool repeated = false;
  for (const std::string& p : paths) {
    names.push_back(std::filesystem::path(p).filename().string());
    repeated = repeated || !seen.insert(names.back()).second;
  }
  if (!repeated) return names;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const std::filesystem::path p(paths[i]);
    const std::string parent = p.parent_path().filename().string();
    if (!parent.empty()) names[i] = parent + "/" + names[i];
  }
  return names;
}

FigureWriter::FigureWriter(const std::string& prefix, const PlotOptions& opt) : opt_(opt) {
  opt_.Validate();
  const std::filesystem::path p(prefix);
  dir_ = p.has_parent_path() ? p.parent_path().string() : ".";
  base_ = p.filename().string();
  if (base_.empty()) throw InvalidArgument("--plot '" + prefix + "': needs a file name prefix");
  EnsureDirectory(dir_);
  gnuplot_ = GnuplotAvailable();
}

std::string FigureWriter::MissingGnuplotNote() const {
  if (gnuplot_) return "";
  return "gnuplot is not installed: wrote the data and scripts only; install it with "
         "`sudo apt-get install gnuplot-nox` and run `cd " +
         dir_ + " && gnuplot " + base_ + "_*.gp`";
}

std::string FigureWriter::Write(const std::string& name, const std::string& data,
                                const std::string& body) {
  const std::string stem = base_ + "_" + name;
  const std::string dat = stem + ".dat", gp = stem + ".gp", pic = stem + "." + opt_.format;
  std::string script = body;
  for (std::size_t pos; (pos = script.find("@DATA@")) != std::string::npos;) {
    script.replace(pos, 6, GnuplotQuote(dat));
  }
  std::ostringstream head;
  const std::string size = std::to_string(opt_.width_px) + "," + std::to_string(opt_.height_px);
  if (opt_.format == "png") {
    head << "set terminal pngcairo size " << size << " enhanced font 'Sans,12'\n";
  } else if (opt_.format == "svg") {
    head << "set terminal svg size " << size << " enhanced font 'Sans,12' background rgb 'white'\n";
  } else {
    // pdfcairo takes inches; 100 px per inch keeps the aspect ratio of the pixel size.
    head << "set terminal pdfcairo size " << opt_.width_px / 100.0 << "in,"
         << opt_.height_px / 100.0 << "in enhanced font 'Sans,10'\n";
  }
  head << "set output " << GnuplotQuote(pic) << "\nset encoding utf8\n";
  const std::string dir = dir_;
  WriteFileAtomically(dir + "/" + dat, data);
  WriteFileAtomically(dir + "/" + gp, head.str() + script + "\nunset output\n");
  if (!gnuplot_) return dir + "/" + gp;
  // Render to a temporary name (core/atomic_output.h), so a failed run never leaves a broken
  // picture; the script that renders it is temporary too. gnuplot runs in `dir`, so names are
  // relative to it.
  AtomicPath picture(dir + "/" + pic), run_script(dir + "/" + gp);
  const auto base_name = [](const std::string& p) {
    return std::filesystem::path(p).filename().string();
  };
  std::string run = head.str();
  run.replace(run.find(GnuplotQuote(pic)), GnuplotQuote(pic).size(),
              GnuplotQuote(base_name(picture.tmp())));
  {
    std::ofstream f(run_script.tmp());
    f << run << script << "\nunset output\n";
    if (!f.flush()) throw InputError(run_script.tmp(), 0, "cannot write the gnuplot script");
  }
  const std::string log = dir + "/" + stem + ".log";
  const std::string cmd = "cd " + GnuplotQuote(dir) + " && gnuplot " +
                          GnuplotQuote(base_name(run_script.tmp())) + " >/dev/null 2>" +
                          GnuplotQuote(stem + ".log");
  if (std::system(cmd.c_str()) != 0) {
    std::ostringstream msg;
    msg << "gnuplot failed on " << gp << " (see " << log << ")";
    throw InputError(dir + "/" + gp, 0, msg.str());
  }
  std::filesystem::remove(log);
  picture.Commit();  // the run script is removed when run_script goes out of scope
  pictures_.push_back(dir + "/" + pic);
  return dir + "/" + pic;
}

}  // namespace disc
