#pragma once
// A TAM folder, read and written here only (issue 11, "owned formats"): `inkpass tam -o DIR`
// writes it and Hatch's tam_dir reads it. tam.json lists every (tone, level) image
// with its measured tone, and the threshold maps, by file name inside the folder. The
// folder is untrusted input (a TAM shared between shows or downloaded): every count, index,
// size and file name is checked before anything is allocated or read.

#include <filesystem>
#include <functional>
#include <string>

#include "tam/tam.h"

namespace inkpass::tam {

// Reads and checks a TAM folder. Throws Failure: usage ("tam-dir") when tam.json cannot be
// opened, malformed_input ("tam-manifest", "tam-image") naming the file for anything wrong
// in it. The result's params hold the tones and sizes; its tones and levels pass validate().
Tam read_tam_folder(const std::filesystem::path& dir);

struct FolderSummary {
  size_t strokes = 0;
  double max_tone_error = 0;   // over every image: |measured - target|
  double mean_uniformity = 0;  // of every image's local tone std (tam/metrics.h)
};

// Writes `t` as a TAM folder into the existing folder `dir`: each (tone, level) image and
// each threshold map (`format` "png": 8-bit, thresholds 16-bit; "exr": float), a contact sheet
// with `sheet_tiles` copies per side, and tam.json last, each file atomically; `saved` is
// told each file written. On failure, removes what it wrote and rethrows: a folder with a
// tam.json is complete.
FolderSummary write_tam_folder(const Tam& t, const TamParams& params,
                               const std::filesystem::path& dir, const std::string& format,
                               int sheet_tiles,
                               const std::function<void(const std::filesystem::path&)>& saved);

}  // namespace inkpass::tam
