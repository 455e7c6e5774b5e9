// Output files that appear complete or not at all (STYLE.md: write to a temporary file in the
// target folder, rename on success).
#pragma once

#include <fstream>
#include <string>

namespace disc {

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

// Writes `content` to `path` atomically.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Creates a directory (and parents) if missing; throws InputError on failure.
void EnsureDirectory(const std::string& dir);

}  // namespace disc
