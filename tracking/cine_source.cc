#include "tracking/cine_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/error.h"
#include "core/format.h"

namespace disc {
namespace {

// Byte offsets of the fields read, from the Vision Research cine file format (structures packed
// at 1 byte, little-endian).
constexpr std::uint64_t kFileHeaderSize = 44;  // CINEFILEHEADER
constexpr std::uint64_t kBitmapHeaderSize = 40;
// SETUP fields (offsets inside SETUP).
constexpr std::uint64_t kSetupFrameRate16 = 0, kSetupShutter16 = 2;  // WORD, frames/s and us
constexpr std::uint64_t kSetupMark = 140, kSetupLength = 142;        // "ST", WORD
constexpr std::uint64_t kSetupSerial = 743;                          // DWORD
constexpr std::uint64_t kSetupFrameRate = 768, kSetupShutter = 772;  // DWORD, frames/s and us
constexpr std::uint64_t kSetupRealBpp = 896;                         // DWORD
constexpr std::uint64_t kSetupShutterNs = 1568;                      // DWORD, ns
constexpr std::uint64_t kMinSetup = 4;  // FrameRate16 and Shutter16: the oldest SETUP

std::uint32_t U16(const unsigned char* p) { return p[0] | (p[1] << 8); }
std::uint32_t U32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::int32_t I32(const unsigned char* p) {
  const std::uint32_t u = U32(p);
  std::int32_t v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
std::int64_t I64(const unsigned char* p) {
  const std::uint64_t u = U32(p) | (static_cast<std::uint64_t>(U32(p + 4)) << 32);
  std::int64_t v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

// TIME64 (fractions of a second x 2^32, seconds since 1970 UTC) as ISO 8601 UTC with
// microseconds. The two lowest bits of the fractions are IRIG flags, not time.
std::string Time64Text(std::uint32_t fractions, std::uint32_t seconds) {
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  const long us = std::min(999999L, std::lround((fractions & ~3u) / 4294967296.0 * 1e6));
  char frac[32];
  std::snprintf(frac, sizeof frac, ".%06ldZ", us);
  return std::string(buf) + frac;
}

class CineSource : public FrameSource {
 public:
  explicit CineSource(const std::string& path) : in_(path, std::ios::binary) {
    info_.path = path;
    if (!in_) throw VideoError(path, "cannot open the cine file for reading");
    std::error_code ec;
    file_size_ = std::filesystem::file_size(path, ec);
    if (ec) throw VideoError(path, "cannot read the file size: " + ec.message());
    ReadHeaders();
  }

  bool Read(cv::Mat* frame) override {
    if (position_ >= static_cast<long>(offsets_.size())) return false;
    ReadImage(static_cast<std::size_t>(position_), frame);
    CheckFrame(*frame);
    ++position_;
    return true;
  }

  bool Skip() override {
    if (position_ >= static_cast<long>(offsets_.size())) return false;
    ++position_;
    return true;
  }

  void Rewind() override { position_ = 0; }

 private:
  [[noreturn]] void Bad(const std::string& what) const { throw VideoError(info_.path, what); }

  // Reads `n` bytes at `offset`; `what` names the structure in the error when the file ends.
  std::vector<unsigned char> Bytes(std::uint64_t offset, std::uint64_t n, const std::string& what) {
    std::vector<unsigned char> b;
    BytesInto(offset, n, what, &b);
    return b;
  }
  void BytesInto(std::uint64_t offset, std::uint64_t n, const std::string& what,
                 std::vector<unsigned char>* b) {
    if (offset > file_size_ || n > file_size_ - offset) {
      Bad("truncated or corrupt cine: " + what + " (" + std::to_string(n) + " bytes at offset " +
          std::to_string(offset) + ") lies beyond the end of the " + std::to_string(file_size_) +
          "-byte file");
    }
    b->resize(n);
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    if (n > 0 && !in_.read(reinterpret_cast<char*>(b->data()), static_cast<std::streamsize>(n))) {
      Bad("cannot read " + what + " at offset " + std::to_string(offset));
    }
  }

  void ReadHeaders() {
    if (file_size_ < 2) Bad("not a Phantom cine file (shorter than its 2-byte magic \"CI\")");
    const auto magic = Bytes(0, 2, "magic");
    if (magic[0] != 'C' || magic[1] != 'I') {
      std::string got;
      for (unsigned char c : magic) {
        got += std::isprint(c) ? std::string(1, static_cast<char>(c)) : "\\x" + FormatHex(c);
      }
      Bad("not a Phantom cine file (magic \"" + got + "\", expected \"CI\")");
    }
    const auto h = Bytes(0, kFileHeaderSize, "CINEFILEHEADER");
    const std::uint32_t header_size = U16(h.data() + 2), compression = U16(h.data() + 4);
    if (header_size < kFileHeaderSize) {
      Bad("CINEFILEHEADER.Headersize = " + std::to_string(header_size) + ": must be >= 44");
    }
    if (compression == 1) Bad("JPEG-compressed cine (Compression = 1) is not supported");
    if (compression == 2) {
      Bad("raw colour cine (Compression = 2, uninterpolated sensor data) is not supported; save "
          "it as grey or interpolated 16-bit in the camera software");
    }
    if (compression != 0) {
      Bad("CINEFILEHEADER.Compression = " + std::to_string(compression) + ": unknown (0 = grey)");
    }
    first_image_no_ = I32(h.data() + 16);
    const std::uint32_t image_count = U32(h.data() + 20);
    const std::uint32_t off_bitmap = U32(h.data() + 24), off_setup = U32(h.data() + 28);
    const std::uint32_t off_offsets = U32(h.data() + 32);
    const std::uint32_t trig_frac = U32(h.data() + 36), trig_sec = U32(h.data() + 40);
    if (image_count == 0) Bad("cine holds no image (CINEFILEHEADER.ImageCount = 0)");

    const auto b = Bytes(off_bitmap, kBitmapHeaderSize, "BITMAPINFOHEADER");
    const std::int32_t width = I32(b.data() + 4), height = I32(b.data() + 8);
    const std::uint32_t bit_count = U16(b.data() + 14), bi_compression = U32(b.data() + 16);
    if (width <= 0 || height == 0 || width > 65536 || std::abs(height) > 65536) {
      Bad("BITMAPINFOHEADER gives an image of " + std::to_string(width) + " x " +
          std::to_string(height) + " pixels (corrupt header)");
    }
    if (bit_count == 24 || bit_count == 48) {
      Bad("colour cine (" + std::to_string(bit_count) +
          " bits per pixel) is not supported; only grey 8 or 16 bit");
    }
    if (bi_compression != 0) {
      Bad("packed pixels (BITMAPINFOHEADER.biCompression = " + std::to_string(bi_compression) +
          ", 10/12-bit packed) are not supported; save the cine as 16-bit uncompressed");
    }
    if (bit_count != 8 && bit_count != 16) {
      Bad("BITMAPINFOHEADER.biBitCount = " + std::to_string(bit_count) +
          ": unsupported (grey 8 or 16 bits per pixel)");
    }
    bottom_up_ = height > 0;  // the BMP convention the cine format keeps
    info_.size = cv::Size(width, std::abs(height));
    info_.depth = bit_count == 16 ? CV_16U : CV_8U;
    info_.channels = 1;
    image_bytes_ = static_cast<std::uint64_t>(info_.size.area()) * (bit_count / 8);

    // SETUP: its Length says which fields this software version wrote.
    std::uint64_t setup_len = kMinSetup;
    if (off_setup + kSetupLength + 2 <= file_size_) {
      const auto mark = Bytes(off_setup + kSetupMark, 4, "SETUP.Mark");
      if (mark[0] == 'S' && mark[1] == 'T') setup_len = U16(mark.data() + 2);
    }
    const auto s = Bytes(off_setup, std::max<std::uint64_t>(setup_len, kMinSetup), "SETUP");
    auto has = [&](std::uint64_t off, std::uint64_t n) { return off + n <= s.size(); };
    double fps = U16(s.data() + kSetupFrameRate16);
    if (has(kSetupFrameRate, 4)) fps = U32(s.data() + kSetupFrameRate);
    double exposure_s = U16(s.data() + kSetupShutter16) * 1e-6;
    std::string exposure_source = "SETUP.Shutter16 (microseconds)";
    if (has(kSetupShutter, 4)) {
      exposure_s = U32(s.data() + kSetupShutter) * 1e-6;
      exposure_source = "SETUP.Shutter (microseconds)";
    }
    if (has(kSetupShutterNs, 4) && U32(s.data() + kSetupShutterNs) > 0) {
      exposure_s = U32(s.data() + kSetupShutterNs) * 1e-9;
      exposure_source = "SETUP.ShutterNs";
    }
    unsigned real_bpp = bit_count;
    if (has(kSetupRealBpp, 4) && U32(s.data() + kSetupRealBpp) > 0) {
      real_bpp = U32(s.data() + kSetupRealBpp);
      if (real_bpp > bit_count) {
        Bad("SETUP.RealBPP = " + std::to_string(real_bpp) + " exceeds the stored " +
            std::to_string(bit_count) + " bits per pixel (corrupt header)");
      }
    }

    // The image offsets table: one 64-bit offset per image, each inside the file.
    const auto t = Bytes(off_offsets, 8ull * image_count, "image offsets table");
    offsets_.resize(image_count);
    for (std::uint32_t i = 0; i < image_count; ++i) {
      const std::int64_t off = I64(t.data() + 8ull * i);
      // Each image needs at least an 8-byte annotation block and its pixels.
      const std::uint64_t need = 8 + image_bytes_;
      if (off < 0 || static_cast<std::uint64_t>(off) > file_size_ ||
          need > file_size_ - static_cast<std::uint64_t>(off)) {
        Bad("image " + std::to_string(i) + " of " + std::to_string(image_count) + " (at offset " +
            std::to_string(off) + ", at least " + std::to_string(need) +
            " bytes with its annotation) lies beyond the end of the " + std::to_string(file_size_) +
            "-byte file (truncated or corrupt cine)");
      }
      offsets_[i] = static_cast<std::uint64_t>(off);
    }

    info_.frame_count = image_count;
    info_.container_fps = std::isfinite(fps) && fps > 0 ? fps : 0.0;
    info_.fps_from_camera = info_.container_fps > 0;
    info_.codec = "cine";
    info_.reader = "Phantom cine, " + std::to_string(bit_count) + "-bit grey (" +
                   std::to_string(real_bpp) + " bits used)";
    info_.camera = {{"camera_fps", FormatDouble(fps)},
                    {"exposure_s", FormatSig(exposure_s, 9)},
                    {"exposure_source", exposure_source},
                    {"trigger_time_utc", Time64Text(trig_frac, trig_sec)},
                    {"first_image_no", std::to_string(first_image_no_)},
                    {"trigger_t_s", fps > 0 ? FormatSig(-first_image_no_ / fps, 12) : "unknown"},
                    {"bit_depth", std::to_string(real_bpp)}};
    if (has(kSetupSerial, 4)) {
      info_.camera.emplace_back("camera_serial", std::to_string(U32(s.data() + kSetupSerial)));
    }
    cv::Mat first;
    ReadImage(0, &first);  // a bad first image is an error at open, as for the other readers
  }

  // Image i: the annotation block (AnnotationSize, annotation, ImageSize), then the pixels.
  void ReadImage(std::size_t i, cv::Mat* frame) {
    const std::string name = "image " + std::to_string(i);
    const std::uint64_t off = offsets_[i];
    const auto a = Bytes(off, 4, name + " annotation size");
    const std::uint32_t annotation_size = U32(a.data());
    if (annotation_size < 8) {
      Bad(name + ": AnnotationSize = " + std::to_string(annotation_size) +
          " (must be >= 8; corrupt cine)");
    }
    const auto sz = Bytes(off + annotation_size - 4, 4, name + " image size");
    const std::uint32_t image_size = U32(sz.data());
    if (image_size != image_bytes_) {
      Bad(name + ": ImageSize = " + std::to_string(image_size) + " bytes, but " +
          std::to_string(info_.size.width) + " x " + std::to_string(info_.size.height) +
          " pixels need " + std::to_string(image_bytes_) + " (corrupt cine)");
    }
    BytesInto(off + annotation_size, image_size, name + " pixels", &pixels_);
    const std::vector<unsigned char>& px = pixels_;
    // A fresh image per frame: callers may keep earlier frames (background samples).
    *frame = cv::Mat(info_.size, info_.depth == CV_16U ? CV_16UC1 : CV_8UC1);
    const std::size_t row = frame->cols * frame->elemSize();
    for (int y = 0; y < frame->rows; ++y) {
      const int src = bottom_up_ ? frame->rows - 1 - y : y;
      unsigned char* dst = frame->ptr<unsigned char>(y);
      const unsigned char* from = px.data() + static_cast<std::size_t>(src) * row;
      if (info_.depth == CV_16U) {
        auto* d16 = reinterpret_cast<std::uint16_t*>(dst);
        for (int x = 0; x < frame->cols; ++x) {
          d16[x] = static_cast<std::uint16_t>(U16(from + 2 * x));  // little-endian in the file
        }
      } else {
        std::memcpy(dst, from, row);
      }
    }
  }

  static std::string FormatHex(unsigned char c) {
    char buf[4];
    std::snprintf(buf, sizeof buf, "%02x", c);
    return buf;
  }

  std::ifstream in_;
  std::uint64_t file_size_ = 0;
  std::vector<std::uint64_t> offsets_;
  std::vector<unsigned char> pixels_;  // the file's bytes of the image being read
  std::uint64_t image_bytes_ = 0;
  bool bottom_up_ = true;
  std::int32_t first_image_no_ = 0;
};

}  // namespace

bool IsCinePath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".cine" || ext == ".cin";
}

std::unique_ptr<FrameSource> OpenCineSource(const std::string& path) {
  return std::make_unique<CineSource>(path);
}

}  // namespace disc
