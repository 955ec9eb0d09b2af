#pragma once
// Videos through the ffmpeg program (Debian package `ffmpeg`): frames are piped as raw RGB.
//   .mp4  H.264 (libx264, yuv420p, +faststart: plays in browsers and players)
//   .gif  palette-optimised, looping
// Writes are atomic: the encoder writes into a staging folder and the file is renamed into
// place only when ffmpeg succeeded.
#include <filesystem>
#include <functional>
#include <string_view>

#include "voxrig/core/progress.hpp"
#include "voxrig/render/image.hpp"

namespace voxrig {

/// Path of the ffmpeg program (VOXRIG_FFMPEG, else the first on PATH), or empty when it is not
/// installed.
std::filesystem::path find_ffmpeg();

/// What every front end says when ffmpeg is missing.
inline constexpr std::string_view kFfmpegMissing =
    "ffmpeg not found: install the Debian package 'ffmpeg' (apt-get install ffmpeg)";

/// IoError(kFfmpegMissing) unless ffmpeg is installed: the check made before any work.
void require_ffmpeg();

/// Encodes `frames` images produced by `frame(i)` (all of one size) at `fps`.
/// Throws IoError when ffmpeg is missing (naming the package) or fails; InvalidArgument for an
/// extension other than .mp4/.gif or no frames.
void encode_video(const std::filesystem::path& path, int frames, double fps,
                  const std::function<Image(int)>& frame, Progress& progress = null_progress());

}  // namespace voxrig
