#include "graph/jsonc.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <unordered_set>

namespace inkpass::graph {

std::string pointer_child(std::string_view parent, std::string_view key) {
  std::string out(parent);
  out += '/';
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

SourceLocation JsonDocument::where(std::string_view pointer, bool key) const {
  std::string p(pointer);
  while (true) {
    const auto& table = key ? key_at : value_at;
    if (auto it = table.find(p); it != table.end()) return it->second;
    if (key) {  // no key position: try the value itself, then parents
      key = false;
      continue;
    }
    if (p.empty()) return SourceLocation{file, 0, 0};
    p.erase(p.rfind('/'));
  }
}

namespace {

constexpr int kMaxDepth = 200;

struct SyntaxError {
  std::string message;
  int line, column;
  std::string hint;
};

class Parser {
 public:
  Parser(std::string_view text, JsonDocument& doc, std::vector<Diagnostic>& diagnostics)
      : text_(text), doc_(doc), diagnostics_(diagnostics) {}

  void parse_document() {
    skip_space();
    if (at_end()) fail("the file is empty; expected a JSON object");
    parse_value(doc_.value, "", 0);
    skip_space();
    if (!at_end()) fail("unexpected text after the end of the document");
  }

 private:
  std::string_view text_;
  JsonDocument& doc_;
  std::vector<Diagnostic>& diagnostics_;
  size_t pos_ = 0;
  int line_ = 1;
  size_t line_start_ = 0;
  bool recording_ = true;  // false while a dropped duplicate is parsed

  bool at_end() const { return pos_ >= text_.size(); }
  char peek() const { return at_end() ? '\0' : text_[pos_]; }
  int column() const { return int(pos_ - line_start_) + 1; }
  SourceLocation here() const { return SourceLocation{doc_.file, line_, column()}; }

  void advance() {
    if (text_[pos_] == '\n') {
      ++line_;
      line_start_ = pos_ + 1;
    }
    ++pos_;
  }

  [[noreturn]] void fail(std::string message, std::string hint = {}) {
    throw SyntaxError{std::move(message), line_, column(), std::move(hint)};
  }

  static std::string describe(char c) {
    if (c == '\0') return "the end of the file";
    if (c == '\n') return "a line break";
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f)
      return "a control or non-ASCII character";
    return std::string("'") + c + "'";
  }

  void skip_space() {
    while (!at_end()) {
      char c = peek();
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        advance();
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '/') {
        while (!at_end() && peek() != '\n') advance();
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '*') {
        int open_line = line_, open_column = column();
        advance();
        advance();
        while (!at_end() && !(peek() == '*' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '/'))
          advance();
        if (at_end()) throw SyntaxError{"unterminated /* comment", open_line, open_column, {}};
        advance();
        advance();
      } else {
        return;
      }
    }
  }

  void parse_value(Json& out, const std::string& pointer, int depth) {
    if (depth > kMaxDepth) fail("nesting is deeper than 200 levels");
    // std::map keeps references valid across insertions, so the span is found once and its
    // end written when the value is done (children insert their own entries meanwhile).
    std::pair<size_t, size_t>* span = nullptr;
    if (recording_) {
      doc_.value_at[pointer] = here();
      span = &doc_.value_span[pointer];
      *span = {pos_, pos_};
    }
    parse_value_text(out, pointer, depth);
    if (span != nullptr) span->second = pos_;
  }

  void parse_value_text(Json& out, const std::string& pointer, int depth) {
    char c = peek();
    if (c == '{') {
      parse_object(out, pointer, depth);
    } else if (c == '[') {
      parse_array(out, pointer, depth);
    } else if (c == '"') {
      out = parse_string();
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      out = parse_number();
    } else if (text_.substr(pos_, 4) == "true") {
      for (int i = 0; i < 4; ++i) advance();
      out = true;
    } else if (text_.substr(pos_, 5) == "false") {
      for (int i = 0; i < 5; ++i) advance();
      out = false;
    } else if (text_.substr(pos_, 4) == "null") {
      for (int i = 0; i < 4; ++i) advance();
      out = nullptr;
    } else if (c == '\'') {
      fail("strings need double quotes, not single quotes");
    } else {
      fail("expected a value (object, array, string, number, true, false or null), found " +
           describe(c));
    }
  }

  void parse_object(Json& out, const std::string& pointer, int depth) {
    out = Json::object();
    // The ordered object finds keys by a linear scan; a graph of 100,000 nodes must not pay
    // that per member (issue 18: 43.8 s at 50,000), so keys are checked in a hash set and
    // members appended directly.
    Json::object_t& members = out.get_ref<Json::object_t&>();
    std::unordered_set<std::string> keys;
    advance();  // {
    skip_space();
    if (peek() == '}') {
      advance();
      return;
    }
    while (true) {
      skip_space();
      if (peek() != '"') {
        if (peek() == '}')
          fail("trailing comma before '}'", "remove the comma after the last member");
        fail("expected a member name in double quotes, found " + describe(peek()));
      }
      SourceLocation key_location = here();
      std::string key = parse_string();
      skip_space();
      if (peek() != ':')
        fail("expected ':' after member name \"" + key + "\", found " + describe(peek()));
      advance();
      skip_space();
      std::string child = pointer_child(pointer, key);
      if (!keys.insert(key).second) {
        auto first = doc_.key_at.find(child);
        int first_line = first == doc_.key_at.end() ? 0 : first->second.line;
        diagnostics_.push_back(Diagnostic{
            Severity::error, "duplicate-key",
            "duplicate key \"" + key + "\" (first at line " + std::to_string(first_line) +
                "); JSON readers would silently keep only one of them",
            key_location, "remove or rename one of the two"});
        // Parse and drop the duplicate, keeping the positions of the first.
        Json ignored;
        bool was_recording = recording_;
        recording_ = false;
        parse_value(ignored, child, depth + 1);
        recording_ = was_recording;
      } else {
        if (recording_) doc_.key_at[child] = key_location;
        Json value;
        parse_value(value, child, depth + 1);
        members.Container::emplace_back(std::move(key), std::move(value));
      }
      skip_space();
      if (peek() == ',') {
        advance();
        continue;
      }
      if (peek() == '}') {
        advance();
        return;
      }
      fail("expected ',' or '}' after a member of an object, found " + describe(peek()));
    }
  }

  void parse_array(Json& out, const std::string& pointer, int depth) {
    out = Json::array();
    advance();  // [
    skip_space();
    if (peek() == ']') {
      advance();
      return;
    }
    while (true) {
      skip_space();
      if (peek() == ']')
        fail("trailing comma before ']'", "remove the comma after the last element");
      Json element;
      parse_value(element, pointer_child(pointer, std::to_string(out.size())), depth + 1);
      out.push_back(std::move(element));
      skip_space();
      if (peek() == ',') {
        advance();
        continue;
      }
      if (peek() == ']') {
        advance();
        return;
      }
      fail("expected ',' or ']' after an element of an array, found " + describe(peek()));
    }
  }

  static void append_utf8(std::string& s, uint32_t cp) {
    if (cp < 0x80) {
      s += char(cp);
    } else if (cp < 0x800) {
      s += char(0xC0 | (cp >> 6));
      s += char(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      s += char(0xE0 | (cp >> 12));
      s += char(0x80 | ((cp >> 6) & 0x3F));
      s += char(0x80 | (cp & 0x3F));
    } else {
      s += char(0xF0 | (cp >> 18));
      s += char(0x80 | ((cp >> 12) & 0x3F));
      s += char(0x80 | ((cp >> 6) & 0x3F));
      s += char(0x80 | (cp & 0x3F));
    }
  }

  uint32_t parse_hex4() {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      char c = peek();
      int d = (c >= '0' && c <= '9')   ? c - '0'
              : (c >= 'a' && c <= 'f') ? c - 'a' + 10
              : (c >= 'A' && c <= 'F') ? c - 'A' + 10
                                       : -1;
      if (d < 0) fail("\\u must be followed by four hex digits");
      v = v * 16 + uint32_t(d);
      advance();
    }
    return v;
  }

  std::string parse_string() {
    advance();  // "
    std::string s;
    while (true) {
      if (at_end()) fail("unterminated string");
      char c = peek();
      if (c == '"') {
        advance();
        return s;
      }
      if (c == '\n')
        fail("line break inside a string", "close the string with '\"' on the same line");
      if (static_cast<unsigned char>(c) < 0x20) fail("control character inside a string");
      if (c != '\\') {
        s += c;
        advance();
        continue;
      }
      advance();
      char e = peek();
      switch (e) {
        case '"':
          s += '"';
          break;
        case '\\':
          s += '\\';
          break;
        case '/':
          s += '/';
          break;
        case 'b':
          s += '\b';
          break;
        case 'f':
          s += '\f';
          break;
        case 'n':
          s += '\n';
          break;
        case 'r':
          s += '\r';
          break;
        case 't':
          s += '\t';
          break;
        case 'u': {
          advance();
          uint32_t cp = parse_hex4();
          if (cp >= 0xD800 && cp < 0xDC00) {
            if (peek() != '\\' || pos_ + 1 >= text_.size() || text_[pos_ + 1] != 'u')
              fail("unpaired UTF-16 surrogate in \\u escape");
            advance();
            advance();
            uint32_t low = parse_hex4();
            if (low < 0xDC00 || low >= 0xE000) fail("unpaired UTF-16 surrogate in \\u escape");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
          } else if (cp >= 0xDC00 && cp < 0xE000) {
            fail("unpaired UTF-16 surrogate in \\u escape");
          }
          append_utf8(s, cp);
          continue;  // parse_hex4 advanced past the digits
        }
        default:
          fail("unknown escape '\\" + std::string(1, e) + "' in a string");
      }
      advance();
    }
  }

  Json parse_number() {
    size_t start = pos_;
    bool integral = true;
    if (peek() == '-') advance();
    if (peek() == '0') {
      advance();
      if (peek() >= '0' && peek() <= '9') fail("numbers may not have leading zeros");
    } else if (peek() >= '1' && peek() <= '9') {
      while (peek() >= '0' && peek() <= '9') advance();
    } else {
      fail("expected a digit after '-'");
    }
    if (peek() == '.') {
      integral = false;
      advance();
      if (!(peek() >= '0' && peek() <= '9')) fail("expected a digit after the decimal point");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    if (peek() == 'e' || peek() == 'E') {
      integral = false;
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (!(peek() >= '0' && peek() <= '9')) fail("expected a digit in the exponent");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    std::string_view digits = text_.substr(start, pos_ - start);
    if (integral) {
      int64_t v = 0;
      auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      if (ec == std::errc() && end == digits.data() + digits.size()) return Json(v);
    }
    double d = std::strtod(std::string(digits).c_str(), nullptr);
    if (!std::isfinite(d)) fail("number " + std::string(digits) + " is out of range");
    return Json(d);
  }
};

}  // namespace

bool parse_jsonc(std::string_view text, const std::string& file, JsonDocument& out,
                 std::vector<Diagnostic>& diagnostics) {
  out = JsonDocument{};
  out.file = file;
  size_t before = diagnostics.size();
  try {
    Parser(text, out, diagnostics).parse_document();
  } catch (const SyntaxError& e) {
    diagnostics.push_back(Diagnostic{Severity::error, "syntax", e.message,
                                     SourceLocation{file, e.line, e.column}, e.hint});
    return false;
  }
  return diagnostics.size() == before;
}

}  // namespace inkpass::graph
