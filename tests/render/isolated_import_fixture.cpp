// isolated_import_fixture MODE: a helper program for run_isolated's tests
// (isolated_import_test.cpp), one way of ending per MODE.

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include "render/isolated_import.h"

int main(int argc, char** argv) {
  using namespace inkpass;
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "hang") {  // as Assimp's PLY reader on a damaged face list: never ends
    for (;;) ::pause();
  }
  if (mode == "incomplete") {
    std::fputs("O\x03", stdout);  // a message cut short
    return 0;
  }
  return render::serve_isolated([&]() -> render::IsolatedOutput {
    if (mode == "bytes") {
      // Larger than a pipe's buffer, with bytes a text protocol would lose.
      std::string bytes(8 << 20, '\0');
      for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = char(i * 2654435761u >> 13);
      const Diagnostic warning{
          Severity::warning, "scene-index", "mesh '\xff\x01' drops 3", {"a.glb", 4, 2}, "a hint"};
      return {bytes, {warning, warning}};
    }
    if (mode == "failure")
      throw Failure({Severity::error, "graph-cycle", "a loop", {"x.jsonc", 7, 3}, "cut it"},
                    ExitCode::usage);
    if (mode == "abort") std::abort();
    if (mode == "bad_alloc") throw std::bad_alloc();
    return {"ok", {}};
  });
}
