#pragma once
// A third-party parser run on an untrusted file in a child process (fork), so that a crash or
// heap corruption inside it becomes an error naming the file instead of the end of inkpass
// (issue 18: a malformed PLY made Assimp 5.2 free a pointer it never allocated, and
// `inkpass render` died of SIGSEGV). The child runs the work and sends its bytes back through
// a pipe; the parent never executes the parser on the file's bytes. Browsers isolate their
// image and font decoders the same way.

#include <functional>
#include <string>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass::render {

struct IsolatedOutput {
  std::string bytes;                 // what the work produced, handed to the parent whole
  std::vector<Diagnostic> warnings;  // its recoverable problems, passed on as they are
};

// Runs `work` in a forked child and returns what it produced. A Failure the work throws is
// thrown again here, with the same diagnostic and exit code. When the child dies instead (a
// signal, an abort, std::bad_alloc, any other exception) this throws
// Failure(malformed_input) for `file` with code "scene-import-crashed", naming `parser` and
// how it died. The work must not use threads the parent started (TBB workers do not survive
// fork); it runs single-threaded in the child.
IsolatedOutput run_isolated(const std::string& file, const std::string& parser,
                            const std::function<IsolatedOutput()>& work);

}  // namespace inkpass::render
