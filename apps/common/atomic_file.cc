#include "apps/common/atomic_file.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <system_error>

#include "model/error.h"

namespace disc {

AtomicFile::AtomicFile(const std::string& path) : path_(path) {
  std::random_device rd;
  tmp_ = path + ".tmp" + std::to_string(getpid()) + "_" + std::to_string(rd() % 1000000);
  out_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw InputError(path, 0, "cannot create output file (" + tmp_ + ")");
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::remove(tmp_.c_str());
  }
}

void AtomicFile::Commit() {
  out_.flush();
  if (!out_) throw InputError(path_, 0, "write failed (disk full?)");
  out_.close();
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw InputError(path_, 0, "cannot rename temporary output into place: " + ec.message());
  committed_ = true;
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  AtomicFile f(path);
  f.stream() << content;
  f.Commit();
}

void EnsureDirectory(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    throw InputError(dir, 0, "cannot create directory" + (ec ? ": " + ec.message() : ""));
  }
}

}  // namespace disc
