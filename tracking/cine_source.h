// Phantom .cine reader (Vision Research cine file format): uncompressed grey images of 8 or 16
// bits per pixel. The file is a CINEFILEHEADER (44 bytes: "CI", compression, image count,
// offsets of the BITMAPINFOHEADER, of the SETUP and of the image offsets table, trigger time), a
// BITMAPINFOHEADER (40 bytes: width, height, bits per pixel), the SETUP (camera settings; frame
// rate, exposure, real bit depth), optional tagged information blocks, a table of one 64-bit
// file offset per image, and the images, each preceded by an annotation block of AnnotationSize
// bytes whose last 4 bytes give the image size. Rows are stored bottom-up when biHeight > 0.
//
// Read: Compression 0 (grey), biCompression 0, biBitCount 8 or 16 (16: values in 0 .. 2^RealBPP
// - 1, as the camera wrote them; not rescaled). Refused with a VideoError that names the file
// and the reason: JPEG (Compression 1) and raw colour (2) cines, colour images (24/48 bits),
// packed 10/12-bit pixels (biCompression != 0; save as 16-bit uncompressed instead), wrong magic,
// truncated headers and offsets or image sizes beyond the file.
#pragma once

#include <memory>
#include <string>

#include "tracking/frame_source.h"

namespace disc {

// True when `path` names a cine file by its extension (.cine or .cin, any case).
bool IsCinePath(const std::string& path);

// Opens a cine file and checks its headers and the whole image offsets table; frames are read in
// the file's order (frame 0 is image FirstImageNo relative to the trigger). info().container_fps
// is SETUP.FrameRate (fps_from_camera = true; 0 when the header stores none) and info().camera
// holds, as text: camera_fps, exposure_s (SETUP.ShutterNs, else the tagged exposure block,
// else SETUP.Shutter in microseconds), exposure_source, trigger_time_utc (ISO 8601, from the
// TIME64 TriggerTime), first_image_no, trigger_t_s (the trigger's time on the t_s = frame / fps
// axis: -first_image_no / camera_fps), bit_depth (SETUP.RealBPP, else biBitCount) and
// camera_serial. Throws VideoError as above.
std::unique_ptr<FrameSource> OpenCineSource(const std::string& path);

}  // namespace disc
