// Figures through gnuplot (issue 4). Each figure is three files beside each other:
// PREFIX_NAME.dat (the data), PREFIX_NAME.gp (the script, which reads the .dat by its file name
// so a user can restyle and rerun it: `cd DIR && gnuplot PREFIX_NAME.gp`) and the picture
// PREFIX_NAME.png|svg|pdf.
#pragma once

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

}  // namespace disc
