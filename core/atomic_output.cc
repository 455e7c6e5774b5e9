#include "core/atomic_output.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <random>
#include <system_error>

#include "core/error.h"

namespace disc {
namespace fs = std::filesystem;

std::string TempSibling(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  std::random_device rd;
  const fs::path p(path);
  const std::string tag = ".tmp" + std::to_string(getpid()) + "_" + std::to_string(rd() % 100000) +
                          "_" + std::to_string(counter++);
  const std::string name = "." + p.stem().string() + tag + p.extension().string();
  return (p.parent_path() / name).string();
}

AtomicFile::AtomicFile(const std::string& path) : path_(path), tmp_(TempSibling(path)) {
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
  fs::rename(tmp_, path_, ec);
  if (ec) throw InputError(path_, 0, "cannot rename temporary output into place: " + ec.message());
  committed_ = true;
}

AtomicPath::AtomicPath(const std::string& path, Kind kind)
    : path_(path), tmp_(TempSibling(path)), kind_(kind) {
  if (kind_ == Kind::kFolder) EnsureDirectory(tmp_);
}

AtomicPath::~AtomicPath() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(tmp_, ec);  // best effort: the destructor must not throw
}

void AtomicPath::Commit() {
  std::error_code ec;
  if (kind_ == Kind::kFile) {
    if (!fs::exists(tmp_, ec)) throw InputError(path_, 0, "the output was not written");
    fs::rename(tmp_, path_, ec);
    if (ec) throw InputError(path_, 0, "cannot rename the finished output: " + ec.message());
  } else {
    EnsureDirectory(path_);
    for (const auto& e : fs::directory_iterator(tmp_)) {
      fs::rename(e.path(), fs::path(path_) / e.path().filename(), ec);
      if (ec) {
        throw InputError((fs::path(path_) / e.path().filename()).string(), 0,
                         "cannot move the finished output into place: " + ec.message());
      }
    }
    fs::remove_all(tmp_, ec);
  }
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
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir, 0, "cannot create directory" + (ec ? ": " + ec.message() : ""));
  }
}

}  // namespace disc
