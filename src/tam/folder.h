#pragma once
// A TAM folder as `inkpass tam -o DIR` writes it: tam.json lists every (tone, level) image
// with its measured tone, and the threshold maps, by file name inside the folder. The
// folder is untrusted input (a TAM shared between shows or downloaded): every count, index,
// size and file name is checked before anything is allocated or read.

#include <filesystem>

#include "tam/tam.h"

namespace inkpass::tam {

// Reads and checks a TAM folder. Throws Failure: usage ("tam-dir") when tam.json cannot be
// opened, malformed_input ("tam-manifest", "tam-image") naming the file for anything wrong
// in it. The result's params hold the tones and sizes; its tones and levels pass validate().
Tam read_tam_folder(const std::filesystem::path& dir);

}  // namespace inkpass::tam
