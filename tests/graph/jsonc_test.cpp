// The JSONC parser: values, positions of keys and values, comments, and every syntax error
// with its line and column.

#include "graph/jsonc.h"

#include <gtest/gtest.h>

namespace inkpass::graph {
namespace {

struct Parsed {
  bool ok;
  JsonDocument doc;
  std::vector<Diagnostic> diagnostics;
};

Parsed parse(std::string_view text) {
  Parsed p;
  p.ok = parse_jsonc(text, "g.jsonc", p.doc, p.diagnostics);
  return p;
}

std::string first_error(std::string_view text) {
  Parsed p = parse(text);
  EXPECT_FALSE(p.ok) << text;
  return p.diagnostics.empty() ? "" : p.diagnostics.front().format();
}

TEST(Jsonc, ParsesValuesInFileOrderWithComments) {
  Parsed p = parse(R"(// a graph
{
  "b": 1, /* block
  comment */ "a": [true, false, null, -2.5e1, "x\n\u00e9\ud83d\ude00"],
  "c": {"z": 0, "y": 9007199254740993}
})");
  ASSERT_TRUE(p.ok);
  const Json& v = p.doc.value;
  EXPECT_EQ(v.begin().key(), "b");  // ordered: as written
  EXPECT_EQ(v["a"][3].get<double>(), -25.0);
  EXPECT_EQ(v["a"][4].get<std::string>(), "x\n\xc3\xa9\xf0\x9f\x98\x80");
  EXPECT_TRUE(v["c"]["y"].is_number_integer());
  EXPECT_EQ(v["c"]["y"].get<int64_t>(), 9007199254740993);  // not rounded through double
}

TEST(Jsonc, GivesPositionsOfKeysAndValues) {
  Parsed p = parse("{\n  \"nodes\": {\n    \"ink\": { \"width\": 2 }\n  }\n}");
  ASSERT_TRUE(p.ok);
  SourceLocation value = p.doc.where("/nodes/ink/width");
  EXPECT_EQ(value.line, 3);
  EXPECT_EQ(value.column, 23);
  SourceLocation key = p.doc.where("/nodes/ink/width", true);
  EXPECT_EQ(key.line, 3);
  EXPECT_EQ(key.column, 14);
  // An absent member falls back to the nearest enclosing value.
  SourceLocation absent = p.doc.where("/nodes/ink/params/x");
  EXPECT_EQ(absent.line, 3);
  EXPECT_EQ(absent.column, 12);
}

TEST(Jsonc, PointerEscapesSlashAndTilde) {
  EXPECT_EQ(pointer_child("/nodes", "a/b~c"), "/nodes/a~1b~0c");
  Parsed p = parse(R"({"a/b": 1})");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.doc.where("/a~1b").column, 9);
}

TEST(Jsonc, ReportsEveryDuplicateKeyAndKeepsTheFirst) {
  Parsed p = parse("{\n \"a\": 1,\n \"b\": {\"x\": 1, \"x\": 2},\n \"a\": 3\n}");
  EXPECT_FALSE(p.ok);
  ASSERT_EQ(p.diagnostics.size(), 2u);
  EXPECT_EQ(
      p.diagnostics[0].format(),
      "g.jsonc:3:16: error[duplicate-key]: duplicate key \"x\" (first at line 3); JSON "
      "readers would silently keep only one of them\n  hint: remove or rename one of the two");
  EXPECT_EQ(p.diagnostics[1].where.line, 4);
  EXPECT_EQ(p.doc.value["a"], 1);
  EXPECT_EQ(p.doc.where("/a").line, 2);  // the kept value's position
}

TEST(Jsonc, SyntaxErrorsNameLineAndColumn) {
  EXPECT_EQ(first_error(""),
            "g.jsonc:1:1: error[syntax]: the file is empty; expected a JSON object");
  EXPECT_EQ(first_error("{\"a\": 1,}"),
            "g.jsonc:1:9: error[syntax]: trailing comma before '}'\n  hint: remove the comma after "
            "the last member");
  EXPECT_EQ(first_error("[1, 2,]"),
            "g.jsonc:1:7: error[syntax]: trailing comma before ']'\n  hint: remove the comma after "
            "the last element");
  EXPECT_EQ(first_error("{\n  \"a\" 1}"),
            "g.jsonc:2:7: error[syntax]: expected ':' after member name \"a\", found '1'");
  EXPECT_EQ(first_error("{'a': 1}"),
            "g.jsonc:1:2: error[syntax]: expected a member name in double quotes, found '''");
  EXPECT_EQ(first_error("{\"a\": 01}"),
            "g.jsonc:1:8: error[syntax]: numbers may not have leading zeros");
  EXPECT_EQ(first_error("{\"a\": \"x\ny\"}"),
            "g.jsonc:1:9: error[syntax]: line break inside a string\n  hint: close the string with "
            "'\"' on the same line");
  EXPECT_EQ(first_error("{\"a\": tru}"),
            "g.jsonc:1:7: error[syntax]: expected a value (object, array, string, number, true, "
            "false or null), found 't'");
  EXPECT_EQ(first_error("{} x"),
            "g.jsonc:1:4: error[syntax]: unexpected text after the end of the document");
  EXPECT_EQ(first_error("{\"a\": 1} /* open"),
            "g.jsonc:1:10: error[syntax]: unterminated /* comment");
  EXPECT_EQ(first_error("{\"a\": 1e999}"),
            "g.jsonc:1:12: error[syntax]: number 1e999 is out of range");
  EXPECT_EQ(first_error("{\"a\": \"\\ud800\"}"),
            "g.jsonc:1:14: error[syntax]: unpaired UTF-16 surrogate in \\u escape");
}

TEST(Jsonc, DeepNestingIsAnErrorNotAStackOverflow) {
  std::string text(100000, '[');
  EXPECT_EQ(first_error(text), "g.jsonc:1:202: error[syntax]: nesting is deeper than 200 levels");
}

}  // namespace
}  // namespace inkpass::graph
