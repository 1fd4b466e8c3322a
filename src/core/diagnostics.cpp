#include "core/diagnostics.h"

namespace inkpass {

const char* to_string(Severity severity) {
  switch (severity) {
    case Severity::note:
      return "note";
    case Severity::warning:
      return "warning";
    case Severity::error:
      return "error";
  }
  return "error";
}

std::string Diagnostic::format() const {
  std::string out;
  if (!where.file.empty()) {
    out += where.file;
    if (where.line > 0) {
      out += ':' + std::to_string(where.line);
      if (where.column > 0) out += ':' + std::to_string(where.column);
    }
    out += ": ";
  }
  out += to_string(severity);
  if (!code.empty()) out += '[' + code + ']';
  out += ": " + message;
  if (!hint.empty()) out += "\n  hint: " + hint;
  return out;
}

void fail_malformed(const std::string& file, std::string code, std::string message,
                    std::string hint) {
  throw Failure({Severity::error, std::move(code), std::move(message), {file}, std::move(hint)},
                ExitCode::malformed_input);
}

void fail_usage(std::string code, std::string message, std::string hint) {
  throw Failure({Severity::error, std::move(code), std::move(message), {}, std::move(hint)},
                ExitCode::usage);
}

}  // namespace inkpass
