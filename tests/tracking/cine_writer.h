// The test suite's writer of Phantom .cine files (Vision Research cine file format), written
// independently of tracking/cine_source.cc from the published layout: CINEFILEHEADER (44 bytes),
// BITMAPINFOHEADER (40), SETUP (packed, `setup_length` bytes, "ST" mark), the table of 64-bit
// image offsets, then per image an annotation block (AnnotationSize, annotation bytes, ImageSize)
// and the pixels, rows bottom-up when biHeight > 0. Little-endian. The field offsets are the
// format's; kCine* name the ones the bad-header tests patch.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace disc::testing {

// Offsets in the file of the fields the tests corrupt (CINEFILEHEADER at 0, BITMAPINFOHEADER at
// 44, SETUP at 84).
constexpr std::size_t kCineCompression = 4, kCineImageCount = 20, kCineOffImageOffsets = 32;
constexpr std::size_t kCineBitmap = 44, kCineBiBitCount = 44 + 14, kCineBiCompression = 44 + 16;
constexpr std::size_t kCineSetup = 84;

struct CineWriteOptions {
  bool bottom_up = true;  // biHeight > 0 (the cameras' default); false: biHeight < 0
  std::uint32_t frame_rate = 2000;
  std::uint32_t shutter_ns = 200000;    // SETUP.ShutterNs (0: not set)
  std::uint32_t shutter_us = 200;       // SETUP.Shutter (older field, microseconds)
  std::uint32_t real_bpp = 0;           // SETUP.RealBPP; 0: the stored depth
  std::uint16_t setup_length = 7240;    // SETUP of software 702; shorter: an older SETUP
  std::uint32_t trigger_seconds = 0;    // TIME64 seconds since 1970 UTC
  std::uint32_t trigger_fractions = 0;  // TIME64 fractions x 2^32
  std::int32_t first_image_no = 0;      // CINEFILEHEADER.FirstImageNo
  std::uint32_t serial = 12345;         // SETUP.Serial
  std::uint32_t annotation_size = 24;   // AnnotationSize (>= 8: includes itself and ImageSize)
};

namespace cine_detail {
inline void Put(std::vector<unsigned char>* b, std::size_t at, std::uint64_t v, int bytes) {
  if (b->size() < at + bytes) b->resize(at + bytes, 0);
  for (int i = 0; i < bytes; ++i) (*b)[at + i] = static_cast<unsigned char>(v >> (8 * i));
}
}  // namespace cine_detail

// Writes `frames` (all CV_8UC1 or all CV_16UC1, one size) as an uncompressed grey cine.
inline void WriteCine(const std::string& path, const std::vector<cv::Mat>& frames,
                      const CineWriteOptions& o = {}) {
  using cine_detail::Put;
  if (frames.empty()) throw std::invalid_argument("WriteCine: no frame");
  const int type = frames[0].type();
  if (type != CV_8UC1 && type != CV_16UC1) throw std::invalid_argument("WriteCine: 8/16-bit grey");
  const int bits = type == CV_16UC1 ? 16 : 8;
  const int w = frames[0].cols, h = frames[0].rows;
  const std::uint64_t image_size = static_cast<std::uint64_t>(w) * h * (bits / 8);
  const std::uint64_t n = frames.size();
  const std::uint64_t off_setup = 84, off_offsets = off_setup + o.setup_length;
  const std::uint64_t first_image = off_offsets + 8 * n;

  std::vector<unsigned char> b;
  b.push_back('C');
  b.push_back('I');
  Put(&b, 2, 44, 2);                                             // Headersize
  Put(&b, 4, 0, 2);                                              // Compression: grey
  Put(&b, 6, 1, 2);                                              // Version
  Put(&b, 8, 0, 4);                                              // FirstMovieImage
  Put(&b, 12, n, 4);                                             // TotalImageCount
  Put(&b, 16, static_cast<std::uint32_t>(o.first_image_no), 4);  // FirstImageNo
  Put(&b, 20, n, 4);                                             // ImageCount
  Put(&b, 24, 44, 4);                                            // OffImageHeader
  Put(&b, 28, off_setup, 4);                                     // OffSetup
  Put(&b, 32, off_offsets, 4);                                   // OffImageOffsets
  Put(&b, 36, o.trigger_fractions, 4);
  Put(&b, 40, o.trigger_seconds, 4);
  // BITMAPINFOHEADER
  Put(&b, 44, 40, 4);
  Put(&b, 48, static_cast<std::uint32_t>(w), 4);
  Put(&b, 52, static_cast<std::uint32_t>(o.bottom_up ? h : -h), 4);
  Put(&b, 56, 1, 2);     // biPlanes
  Put(&b, 58, bits, 2);  // biBitCount
  Put(&b, 60, 0, 4);     // biCompression
  Put(&b, 64, image_size, 4);
  b.resize(84, 0);  // pels per metre, colours used and important: 0
  // SETUP (fields past setup_length are not written: an older software version)
  std::vector<unsigned char> s(o.setup_length, 0);
  auto put_s = [&](std::size_t at, std::uint64_t v, int bytes) {
    if (at + bytes <= s.size()) Put(&s, at, v, bytes);
  };
  put_s(0, std::min<std::uint32_t>(o.frame_rate, 65535), 2);  // FrameRate16
  put_s(2, std::min<std::uint32_t>(o.shutter_us, 65535), 2);  // Shutter16
  put_s(140, 'S' | ('T' << 8), 2);                            // Mark
  put_s(142, o.setup_length, 2);                              // Length
  put_s(737, static_cast<std::uint32_t>(w), 2);               // ImWidth
  put_s(739, static_cast<std::uint32_t>(h), 2);               // ImHeight
  put_s(743, o.serial, 4);                                    // Serial
  put_s(768, o.frame_rate, 4);                                // FrameRate
  put_s(772, o.shutter_us, 4);                                // Shutter (us)
  put_s(896, o.real_bpp ? o.real_bpp : bits, 4);              // RealBPP
  put_s(1568, o.shutter_ns, 4);                               // ShutterNs
  b.insert(b.end(), s.begin(), s.end());
  // Image offsets and images.
  std::uint64_t at = first_image;
  for (std::uint64_t i = 0; i < n; ++i) {
    Put(&b, off_offsets + 8 * i, at, 8);
    at += o.annotation_size + image_size;
  }
  for (std::uint64_t i = 0; i < n; ++i) {
    const cv::Mat& f = frames[i];
    if (f.type() != type || f.cols != w || f.rows != h) {
      throw std::invalid_argument("WriteCine: frames differ in size or type");
    }
    const std::size_t base = b.size();
    Put(&b, base, o.annotation_size, 4);
    for (std::uint32_t k = 4; k + 4 < o.annotation_size; ++k) {
      b.push_back(static_cast<unsigned char>(0xA0 + k));  // annotation payload
    }
    Put(&b, base + o.annotation_size - 4, image_size, 4);
    for (int r = 0; r < h; ++r) {
      const int y = o.bottom_up ? h - 1 - r : r;
      for (int x = 0; x < w; ++x) {
        if (bits == 8) {
          b.push_back(f.at<unsigned char>(y, x));
        } else {
          const std::uint16_t v = f.at<std::uint16_t>(y, x);
          b.push_back(static_cast<unsigned char>(v & 0xff));
          b.push_back(static_cast<unsigned char>(v >> 8));
        }
      }
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!out) throw std::runtime_error("WriteCine: cannot write " + path);
}

// Overwrites `bytes` little-endian bytes of the file at `offset` with `value`.
inline void PatchFile(const std::string& path, std::size_t offset, std::uint64_t value, int bytes) {
  std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
  f.seekp(static_cast<std::streamoff>(offset));
  for (int i = 0; i < bytes; ++i) f.put(static_cast<char>(value >> (8 * i)));
  if (!f) throw std::runtime_error("PatchFile: cannot patch " + path);
}

}  // namespace disc::testing
