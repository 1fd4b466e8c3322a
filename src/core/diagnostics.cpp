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

namespace {
// Control characters from names in files (a graph key "b\u001f", a channel name with an
// escape sequence) are shown as JSON escapes, so a message is one line that says what the
// file holds and cannot move the cursor or recolour the terminal.
std::string printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      static const char digits[] = "0123456789abcdef";
      out += "\\u00";
      out += digits[byte >> 4];
      out += digits[byte & 15];
    } else {
      out += c;
    }
  }
  return out;
}
}  // namespace

std::string Diagnostic::format() const {
  std::string out;
  if (!where.file.empty()) {
    out += printable(where.file);
    if (where.line > 0) {
      out += ':' + std::to_string(where.line);
      if (where.column > 0) out += ':' + std::to_string(where.column);
    }
    out += ": ";
  }
  out += to_string(severity);
  if (!code.empty()) out += '[' + code + ']';
  out += ": " + printable(message);
  if (!hint.empty()) out += "\n  hint: " + printable(hint);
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
