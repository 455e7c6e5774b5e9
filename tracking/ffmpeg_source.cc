#include "tracking/ffmpeg_source.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <mutex>

#include "core/error.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/log.h>
#include <libavutil/pixdesc.h>
}

namespace disc {
namespace {

std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

// Grey, one 16-bit word per pixel, 9..16 significant bits at the bottom (gray9..gray16, LE/BE).
bool IsHighDepthGrey(AVPixelFormat fmt) {
  const AVPixFmtDescriptor* d = av_pix_fmt_desc_get(fmt);
  if (d == nullptr || d->nb_components != 1) return false;
  if (d->flags & (AV_PIX_FMT_FLAG_PAL | AV_PIX_FMT_FLAG_HWACCEL | AV_PIX_FMT_FLAG_BITSTREAM |
                  AV_PIX_FMT_FLAG_FLOAT | AV_PIX_FMT_FLAG_RGB)) {
    return false;
  }
  return d->comp[0].depth > 8 && d->comp[0].depth <= 16 && d->comp[0].step == 2 &&
         d->comp[0].shift == 0 && d->comp[0].plane == 0;
}

struct FormatCloser {
  void operator()(AVFormatContext* c) const { avformat_close_input(&c); }
};
struct CodecFreer {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameFreer {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketFreer {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};

// One open demuxer + decoder on the grey stream.
struct Decoder {
  std::unique_ptr<AVFormatContext, FormatCloser> fmt;
  std::unique_ptr<AVCodecContext, CodecFreer> codec;
  std::unique_ptr<AVFrame, FrameFreer> frame{av_frame_alloc()};
  std::unique_ptr<AVPacket, PacketFreer> packet{av_packet_alloc()};
  int stream = -1;
  bool draining = false;
};

// Opens the container and finds its best video stream; false (no error) when FFmpeg cannot open
// it or it has no video stream, so the caller falls back to the OpenCV reader.
bool OpenContainer(const std::string& path, Decoder* d, const AVCodec** codec) {
  // The library never prints: FFmpeg's log (probing notes such as "detected only with low
  // score") is silenced; failures come back as return codes and become VideoErrors.
  static std::once_flag quiet;
  std::call_once(quiet, [] { av_log_set_level(AV_LOG_QUIET); });
  AVFormatContext* raw = nullptr;
  if (avformat_open_input(&raw, path.c_str(), nullptr, nullptr) < 0) return false;
  d->fmt.reset(raw);
  if (avformat_find_stream_info(raw, nullptr) < 0) return false;
  d->stream = av_find_best_stream(raw, AVMEDIA_TYPE_VIDEO, -1, -1, codec, 0);
  return d->stream >= 0 && *codec != nullptr;
}

class FfmpegGreySource : public FrameSource {
 public:
  FfmpegGreySource(const std::string& path, Decoder d) : d_(std::move(d)) {
    info_.path = path;
    OpenCodec();
    const AVStream* st = d_.fmt->streams[d_.stream];
    const AVRational rate = av_guess_frame_rate(d_.fmt.get(), const_cast<AVStream*>(st), nullptr);
    const double fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    info_.container_fps = std::isfinite(fps) && fps > 0 ? fps : 0.0;
    if (st->nb_frames > 0) {
      info_.frame_count = static_cast<long>(st->nb_frames);
    } else if (info_.container_fps > 0) {
      double seconds = -1;
      if (st->duration != AV_NOPTS_VALUE) {
        seconds = st->duration * av_q2d(st->time_base);
      } else if (d_.fmt->duration != AV_NOPTS_VALUE) {
        seconds = static_cast<double>(d_.fmt->duration) / AV_TIME_BASE;
      }
      if (seconds > 0) info_.frame_count = std::lround(seconds * info_.container_fps);
    }
    const AVPixelFormat pf = static_cast<AVPixelFormat>(st->codecpar->format);
    const AVPixFmtDescriptor* desc = av_pix_fmt_desc_get(pf);
    big_endian_ = (desc->flags & AV_PIX_FMT_FLAG_BE) != 0;
    info_.codec = std::string(avcodec_get_name(st->codecpar->codec_id)) + " " + desc->name;
    info_.reader = "FFmpeg (libavcodec) " + info_.codec + ", " +
                   std::to_string(desc->comp[0].depth) + "-bit grey";
    info_.depth = CV_16U;
    info_.channels = 1;
    info_.size = cv::Size(st->codecpar->width, st->codecpar->height);
    if (!DecodeNext()) {
      throw VideoError(path, "holds no frame that can be decoded (empty or corrupt video)");
    }
    info_.size = cv::Size(d_.frame->width, d_.frame->height);
    has_pending_ = true;  // frame 0 is in d_.frame
  }

  bool Read(cv::Mat* frame) override {
    if (has_pending_) {
      has_pending_ = false;
    } else if (!DecodeNext()) {
      return false;
    }
    Convert(frame);
    CheckFrame(*frame);
    ++position_;
    return true;
  }

  bool Skip() override {
    if (has_pending_) {
      has_pending_ = false;
    } else if (!DecodeNext()) {
      return false;
    }
    ++position_;
    return true;
  }

  void Rewind() override {
    Decoder d;
    const AVCodec* codec = nullptr;
    if (!OpenContainer(info_.path, &d, &codec)) {
      throw VideoError(info_.path, "cannot reopen the video to rewind it");
    }
    d_ = std::move(d);
    OpenCodec();
    position_ = 0;
    has_pending_ = false;
  }

 private:
  void OpenCodec() {
    const AVStream* st = d_.fmt->streams[d_.stream];
    const AVCodec* codec = avcodec_find_decoder(st->codecpar->codec_id);
    if (codec == nullptr) throw VideoError(info_.path, "FFmpeg has no decoder for this stream");
    d_.codec.reset(avcodec_alloc_context3(codec));
    if (!d_.codec || !d_.frame || !d_.packet) throw VideoError(info_.path, "out of memory");
    int rc = avcodec_parameters_to_context(d_.codec.get(), st->codecpar);
    // Slices decode on every core (thread_count 0: one thread per core). FFV1 parallelises only
    // over the slices of a frame (level 3 files, ffmpeg -slices N), not across frames, whose
    // context state carries over from the previous one unless every frame is a key frame.
    // Frame threading is left off: it delays every frame by the thread count and reports a
    // corrupt frame later than the one that failed.
    d_.codec->thread_count = 0;
    d_.codec->thread_type = FF_THREAD_SLICE;
    if (rc >= 0) rc = avcodec_open2(d_.codec.get(), codec, nullptr);
    if (rc < 0) throw VideoError(info_.path, "cannot open the decoder: " + AvError(rc));
  }

  // Decodes the next frame of the stream into d_.frame; false at the end.
  bool DecodeNext() {
    for (;;) {
      const int rc = avcodec_receive_frame(d_.codec.get(), d_.frame.get());
      if (rc == 0) {
        if (!IsHighDepthGrey(static_cast<AVPixelFormat>(d_.frame->format))) {
          throw VideoError(info_.path, "frame " + std::to_string(position_) +
                                           " decodes to a different pixel format from frame 0");
        }
        return true;
      }
      if (rc == AVERROR_EOF) return false;
      if (rc != AVERROR(EAGAIN)) {
        throw VideoError(info_.path, "frame " + std::to_string(position_) +
                                         " cannot be decoded: " + AvError(rc));
      }
      if (d_.draining) return false;
      // Feed the next packet of our stream (or start draining at the end of the file).
      for (;;) {
        const int r = av_read_frame(d_.fmt.get(), d_.packet.get());
        if (r < 0) {
          d_.draining = true;
          avcodec_send_packet(d_.codec.get(), nullptr);
          break;
        }
        if (d_.packet->stream_index != d_.stream) {
          av_packet_unref(d_.packet.get());
          continue;
        }
        const int s = avcodec_send_packet(d_.codec.get(), d_.packet.get());
        av_packet_unref(d_.packet.get());
        if (s < 0 && s != AVERROR(EAGAIN)) {
          throw VideoError(info_.path, "frame " + std::to_string(position_) +
                                           " cannot be decoded: " + AvError(s));
        }
        break;
      }
    }
  }

  void Convert(cv::Mat* out) const {
    const AVFrame* f = d_.frame.get();
    *out = cv::Mat(f->height, f->width, CV_16UC1);
    for (int y = 0; y < f->height; ++y) {
      const std::uint8_t* src = f->data[0] + static_cast<std::ptrdiff_t>(y) * f->linesize[0];
      auto* dst = out->ptr<std::uint16_t>(y);
      if (big_endian_) {
        for (int x = 0; x < f->width; ++x) {
          dst[x] = static_cast<std::uint16_t>((src[2 * x] << 8) | src[2 * x + 1]);
        }
      } else {
        for (int x = 0; x < f->width; ++x) {
          dst[x] = static_cast<std::uint16_t>(src[2 * x] | (src[2 * x + 1] << 8));
        }
      }
    }
  }

  Decoder d_;
  bool has_pending_ = false;
  bool big_endian_ = false;
};

}  // namespace

std::unique_ptr<FrameSource> OpenHighDepthGreyVideo(const std::string& path) {
  Decoder d;
  const AVCodec* codec = nullptr;
  if (!OpenContainer(path, &d, &codec)) return nullptr;
  const AVPixelFormat pf = static_cast<AVPixelFormat>(d.fmt->streams[d.stream]->codecpar->format);
  if (!IsHighDepthGrey(pf)) return nullptr;
  return std::make_unique<FfmpegGreySource>(path, std::move(d));
}

}  // namespace disc
