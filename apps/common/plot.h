// Figures through gnuplot (issue 4). Each figure is three files beside each other:
// PREFIX_NAME.dat (the data), PREFIX_NAME.gp (the script, which reads the .dat by its file name
// so a user can restyle and rerun it: `cd DIR && gnuplot PREFIX_NAME.gp`) and the picture
// PREFIX_NAME.png|svg|pdf.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace disc {

struct PlotOptions {
  std::string format = "png";  // png, svg or pdf
  int width_px = 1200, height_px = 800;
  void Validate() const;  // throws InvalidArgument
};

// True when a gnuplot executable is on PATH.
bool GnuplotAvailable();

class FigureWriter {
 public:
  // `prefix` may contain a folder ("figs/run1"); the folder is created.
  FigureWriter(const std::string& prefix, const PlotOptions& opt);

  // Writes PREFIX_name.dat with `data` and PREFIX_name.gp with the terminal setup followed by
  // `body`; inside `body` the token @DATA@ stands for the data file name. Runs gnuplot when it
  // is available. Returns the picture path (or the script path without gnuplot). Throws
  // InputError when a file cannot be written or gnuplot fails.
  std::string Write(const std::string& name, const std::string& data, const std::string& body);

  const std::vector<std::string>& pictures() const { return pictures_; }
  bool gnuplot() const { return gnuplot_; }
  // Message for users without gnuplot (empty when it is installed).
  std::string MissingGnuplotNote() const;

 private:
  std::string dir_, base_;
  PlotOptions opt_;
  bool gnuplot_;
  std::vector<std::string> pictures_;
};

// Quotes text for a gnuplot string literal (single quotes: no escapes).
std::string GnuplotQuote(const std::string& s);
// A double-quoted gnuplot string whose '\n' characters become line breaks (for titles).
std::string GnuplotText(const std::string& s);

// A number for a figure title: 4 significant digits (FormatSig), so that titles stay short.
std::string TitleNumber(double v);

// A perceptual colour map (viridis, sampled at ten points) as gnuplot commands; maps and figures
// with many tracks use it instead of gnuplot's default rainbow.
std::string ViridisPalette();

// Figures with many tracks (issue 9): from kManyTracks tracks on there is no per-track legend;
// each track is coloured by its number along the viridis palette (a colour box "track number")
// and only a few are labelled.
constexpr std::size_t kManyTracks = 10;
struct TrackStyle {
  explicit TrackStyle(std::size_t n_tracks);
  // Commands before `plot`: with many tracks the palette, `unset key`, cbrange [1:n] and the
  // colour box label; nothing otherwise.
  std::string Setup() const;
  // `lc ...` for track i (from 0).
  std::string Colour(std::size_t i) const;
  // `title '...'` with few tracks, `notitle` with many.
  std::string Title(const std::string& label) const;
  // Whether track i gets a text label (with many tracks: every k-th, at most 8, the first and
  // the last); always false with few tracks (the legend names them).
  bool Labelled(std::size_t i) const;
  // A `set label` command naming track i at (x, y), in its colour; empty unless Labelled(i).
  std::string Label(std::size_t i, const std::string& text, double x, double y) const;
  bool many() const { return n_ >= kManyTracks; }

 private:
  std::size_t n_, every_;
};

// Short, distinct names for track files: the file name, or the last two path components when file
// names repeat (a batch's per-video folders each hold track_1.csv).
std::vector<std::string> ShortTrackNames(const std::vector<std::string>& paths);

}  // namespace disc
