// inkpass-import-scene FILE [--all-formats]: the program SceneFile::load starts to run
// Assimp on an untrusted scene file (assimp_import.h). It writes the imported scene to
// stdout in isolated_import.h's message format; a person has no use for it.

#include <cstring>
#include <iostream>

#include "render/assimp_import.h"
#include "render/isolated_import.h"

int main(int argc, char** argv) {
  using namespace inkpass::render;
  const bool all_formats = argc == 3 && std::strcmp(argv[2], "--all-formats") == 0;
  if (argc < 2 || argc > 3 || (argc == 3 && !all_formats)) {
    std::cerr << "usage: inkpass-import-scene FILE [--all-formats] (started by inkpass render)\n";
    return 2;
  }
  return serve_isolated([&] { return import_for_parent(argv[1], all_formats); });
}
