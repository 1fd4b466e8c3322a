#pragma once
// A third-party parser run on an untrusted file in a separate process, so that a crash or
// heap corruption inside it becomes an error naming the file instead of the end of inkpass
// (issue 18: a malformed PLY made Assimp 5.2 free a pointer it never allocated, and
// `inkpass render` died of SIGSEGV). The helper program runs the work and sends its bytes
// back through a pipe; the parent never executes the parser on the file's bytes. Browsers
// isolate their image and font decoders the same way.

#include <functional>
#include <string>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass::render {

struct IsolatedOutput {
  std::string bytes;                 // what the work produced, handed to the parent whole
  std::vector<Diagnostic> warnings;  // its recoverable problems, passed on as they are
};

// Parent side. Starts `command` (a program path, then its arguments) with its stdout on a
// pipe, reads what it writes, and waits for it. A Failure it reports is thrown again here,
// with the same diagnostic and exit code. When it dies instead (a signal, an abort,
// std::bad_alloc, an incomplete result) this throws Failure(malformed_input) for `file` with
// code "scene-import-crashed", naming `parser` and how it died. A fresh program, not a
// fork: a forked child of a threaded process can deadlock on a lock another thread held (as
// ASan's allocator did, issue 18).
// `timeout_seconds` (> 0) bounds the child's wall time: past it the child is killed and this
// throws Failure(malformed_input) with code "scene-import-timeout" (Assimp 5.2's PLY reader
// loops forever on some damaged face lists). 0 waits as long as the child runs.
IsolatedOutput run_isolated(const std::string& file, const std::string& parser,
                            const std::vector<std::string>& command, double timeout_seconds);

// Child side: the whole of such a program's main. Runs `work` and writes its result (or the
// Failure it throws) to stdout; returns the exit status for main to return.
int serve_isolated(const std::function<IsolatedOutput()>& work);

// Where a helper program of inkpass is: $INKPASS_HELPER_DIR, else the folder of the running
// program (an installed inkpass), else the build tree's src/app (tests, fuzz targets).
std::string helper_executable(const std::string& name);

}  // namespace inkpass::render
