// Output that appears complete or not at all (STYLE.md): everything discflight writes goes to a
// temporary name beside its target and is renamed into place on success, so a failed run never
// leaves a truncated file and never destroys the previous good one. This is the one writer for
// every output file and folder.
#pragma once

#include <fstream>
#include <string>
#include <vector>

namespace disc {

// A text or binary file written through a stream.
class AtomicFile {
 public:
  // Opens a temporary file beside `path`. Throws InputError if it cannot be created.
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();  // removes the temporary file unless Commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  // Flushes, checks for write errors and renames over `path`. Throws InputError.
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

// A file or folder that another library writes by name (a video writer, gnuplot, an image
// sequence): tmp() is a hidden name beside `path` with the same extension, so writers that pick
// the format from the name still do. Commit() renames tmp() over `path` (a folder: moves its
// entries into `path`, which is created when missing). The destructor removes tmp() unless
// committed.
class AtomicPath {
 public:
  enum class Kind { kFile, kFolder };
  explicit AtomicPath(const std::string& path, Kind kind = Kind::kFile);
  ~AtomicPath();
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  const std::string& tmp() const { return tmp_; }
  const std::string& path() const { return path_; }
  void Commit();  // throws InputError

 private:
  std::string path_, tmp_;
  Kind kind_;
  bool committed_ = false;
};

// A temporary name beside `path`: same folder, hidden, same extension, unique to this process.
std::string TempSibling(const std::string& path);

// Writes `content` to `path` atomically.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Creates a directory (and parents) if missing; throws InputError on failure.
void EnsureDirectory(const std::string& dir);

}  // namespace disc
