// Grey video of more than 8 bits per pixel read with libavformat/libavcodec directly: FFV1
// gray16le, raw 16-bit grey (rawvideo gray16le/be) in MKV or AVI, and the 9..14-bit grey
// formats. OpenCV's FFmpeg backend converts these to 8-bit BGR and loses the low bits; this
// reader hands out CV_16UC1 frames with the stored values (a 12-bit stream gives 0..4095, not
// rescaled).
#pragma once

#include <memory>
#include <string>

#include "tracking/frame_source.h"

namespace disc {

// Probes `path` with libavformat. Returns a reader (frame 0 decoded, info() filled: size,
// CV_16U, 1 channel, container_fps, frame_count, codec such as "ffv1 gray16le", reader) when
// its best video stream is grey with 9..16 bits per pixel; nullptr for every other file (not a
// container FFmpeg opens, colour, 8-bit), which the OpenCV reader then takes with its own
// errors. Throws VideoError when such a stream cannot be decoded or holds no frame.
std::unique_ptr<FrameSource> OpenHighDepthGreyVideo(const std::string& path);

}  // namespace disc
