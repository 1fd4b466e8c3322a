#pragma once
// Diagnostics in the compiler style every tool user knows (pbrt-v4, clang):
//   toon.jsonc:12:7: error[param-unknown]: node 'ink' (Outline) has no parameter 'widht'
//     hint: did you mean 'width'?
// A Diagnostic is a value; Failure carries one (and the process exit code it implies)
// through code that cannot continue.

#include <exception>
#include <string>
#include <vector>

namespace inkpass {

// Process exit codes (design.md, CLI contract). `diff` has idiff's own set (app/diff).
enum class ExitCode : int {
  ok = 0,
  frame_failed = 1,     // a frame failed at run time (also with --skip-bad-frames)
  usage = 2,            // bad command line or graph, found before any frame ran
  malformed_input = 3,  // an input file was rejected as malformed
  interrupted = 130,    // SIGINT
};

enum class Severity { note, warning, error };
const char* to_string(Severity severity);

struct SourceLocation {
  std::string file;  // empty: no file
  int line = 0;      // 1-based; 0: unknown
  int column = 0;    // 1-based; 0: unknown
};

struct Diagnostic {
  Severity severity = Severity::error;
  std::string code;  // stable, kebab-case: "exr-truncated", "frame-spec"
  std::string message;
  SourceLocation where;
  std::string hint;  // optional: what to do about it

  // "file:line:col: severity[code]: message" plus "\n  hint: ..." when there is a hint.
  std::string format() const;
};

// Thrown where work cannot go on; caught by the CLI, which prints it and exits.
class Failure : public std::exception {
 public:
  Failure(Diagnostic diagnostic, ExitCode exit_code)
      : diagnostic_(std::move(diagnostic)), exit_code_(exit_code), text_(diagnostic_.format()) {}
  const Diagnostic& diagnostic() const { return diagnostic_; }
  ExitCode exit_code() const { return exit_code_; }
  const char* what() const noexcept override { return text_.c_str(); }

 private:
  Diagnostic diagnostic_;
  ExitCode exit_code_;
  std::string text_;
};

// Shorthands for the common cases.
[[noreturn]] void fail_malformed(const std::string& file, std::string code, std::string message,
                                 std::string hint = {});
[[noreturn]] void fail_usage(std::string code, std::string message, std::string hint = {});

}  // namespace inkpass
