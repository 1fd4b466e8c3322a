// Writing edited values back into a graph file (graph_edit.h): only the edited values' text
// changes, byte for byte, and the result reads back to the original with the edits applied.
// Also the value spans the JSONC parse records for it (jsonc.h).

#include "graph/graph_edit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "graph/graph.h"
#include "nodes/all_nodes.h"

namespace inkpass::graph {
namespace {

std::string read_sample(const std::string& name) {
  std::string path = std::string(INKPASS_SOURCE_DIR) + "/samples/graphs/" + name;
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

JsonDocument parse_ok(std::string_view text, const std::string& file = "toon.jsonc") {
  JsonDocument doc;
  std::vector<Diagnostic> diagnostics;
  EXPECT_TRUE(parse_jsonc(text, file, doc, diagnostics)) << text;
  for (const auto& d : diagnostics) ADD_FAILURE() << d.format();
  return doc;
}

// `text` with its one occurrence of `needle` replaced.
std::string replaced(const std::string& text, std::string_view needle,
                     std::string_view replacement) {
  size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  EXPECT_EQ(text.find(needle, at + 1), std::string::npos) << "not unique: " << needle;
  if (at == std::string::npos) return text;
  return text.substr(0, at) + std::string(replacement) + text.substr(at + needle.size());
}

// Applies the edits to the parsed value itself, as the saved file must read back.
Json edited_value(Json value, const std::vector<GraphEdit>& edits) {
  for (const auto& e : edits) {
    Json& node = value["nodes"][e.node];
    if (e.member == "position")
      node["position"] = e.value;
    else
      node["params"][e.param] = e.value;
  }
  return value;
}

// Applies the edits and checks that the output parses to the original value with the edits
// applied (members in the same order too: ordered_json compares in order).
std::string apply(const std::string& text, const std::vector<GraphEdit>& edits,
                  const std::string& file = "toon.jsonc") {
  JsonDocument doc = parse_ok(text, file);
  std::string out = apply_graph_edits(text, doc, edits);
  JsonDocument again = parse_ok(out, file);
  EXPECT_EQ(again.value, edited_value(doc.value, edits)) << out;
  return out;
}

GraphEdit param(std::string node, std::string name, Json value) {
  return GraphEdit{std::move(node), "params", std::move(name), std::move(value)};
}

GraphEdit position(std::string node, Json value) {
  return GraphEdit{std::move(node), "position", "", std::move(value)};
}

TEST(GraphEdit, ParseRecordsTheByteSpanOfEveryValue) {
  std::string text =
      "{ \"a\": [1, \"x\\\"y\"] /* c */, \"b\": { \"c\": true }, \"e\": {},\n"
      "  \"d\": -2.5e1, \"a\": 99 }";
  JsonDocument doc;
  std::vector<Diagnostic> diagnostics;
  parse_jsonc(text, "g.jsonc", doc, diagnostics);  // a duplicate key: reported, first kept
  ASSERT_EQ(diagnostics.size(), 1u);
  auto span_text = [&](const std::string& pointer) {
    auto it = doc.value_span.find(pointer);
    if (it == doc.value_span.end()) return std::string("<none>");
    return text.substr(it->second.first, it->second.second - it->second.first);
  };
  EXPECT_EQ(span_text(""), text);
  EXPECT_EQ(span_text("/a"), "[1, \"x\\\"y\"]");  // the first "a", not the duplicate
  EXPECT_EQ(span_text("/a/0"), "1");
  EXPECT_EQ(span_text("/a/1"), "\"x\\\"y\"");
  EXPECT_EQ(span_text("/b"), "{ \"c\": true }");
  EXPECT_EQ(span_text("/b/c"), "true");
  EXPECT_EQ(span_text("/e"), "{}");
  EXPECT_EQ(span_text("/d"), "-2.5e1");
  // An object's span ends one past its closing '}'.
  EXPECT_EQ(doc.value_span.at("").second, text.size());
  EXPECT_EQ(text[doc.value_span.at("/b").second - 1], '}');
  EXPECT_EQ(doc.value_span.at("/e").second - 1, text.find("{}") + 1);
}

TEST(GraphEdit, EverySpanOfTheSampleGraphsReadsBackToItsValue) {
  for (const char* name : {"toon.jsonc", "cel_only.jsonc", "hatch_only.jsonc", "ink_over.jsonc",
                           "outline_only.jsonc"}) {
    std::string text = read_sample(name);
    JsonDocument doc = parse_ok(text, name);
    EXPECT_EQ(doc.value_span.size(), doc.value_at.size()) << name;
    for (const auto& [pointer, span] : doc.value_span) {
      ASSERT_LE(span.second, text.size());
      JsonDocument part =
          parse_ok(std::string_view(text).substr(span.first, span.second - span.first));
      EXPECT_EQ(part.value, doc.value.at(Json::json_pointer(pointer))) << name << " " << pointer;
    }
  }
}

TEST(GraphEdit, ChangesOnlyTheEditedNumberInTheSampleFile) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {param("ink", "width_px", 3.5)});
  EXPECT_EQ(out, replaced(text, "\"width_px\": 2 }", "\"width_px\": 3.5 }"));
  // Everything before and after the number is the original, byte for byte.
  size_t at = text.find("\"width_px\": 2") + std::string("\"width_px\": ").size();
  EXPECT_EQ(out.substr(0, at), text.substr(0, at));
  EXPECT_EQ(out.substr(at, 3), "3.5");
  EXPECT_EQ(out.substr(at + 3), text.substr(at + 1));
  EXPECT_NE(out.find("// toon.jsonc: the paper's Figure 5"), std::string::npos);
}

TEST(GraphEdit, ReplacesAColourArray) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {param("hatch", "paper_color", Json::array({1, 0.5, 0}))});
  EXPECT_EQ(out,
            replaced(text, "\"paper_color\": [1.0, 0.97, 0.9]", "\"paper_color\": [1, 0.5, 0]"));
}

TEST(GraphEdit, InsertsAnAbsentParameterAfterTheLastOne) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {param("ink", "color_threshold", 0.25)});
  EXPECT_EQ(out,
            replaced(text, "\"width_px\": 2 }", "\"width_px\": 2, \"color_threshold\": 0.25 }"));
}

TEST(GraphEdit, GivesANodeWithoutParamsTheMember) {
  std::string text = read_sample("toon.jsonc");
  // Two new parameters make one "params" object, in the order edited.
  std::string out = apply(text, {param("shade", "gain", 2), param("shade", "note", "x")});
  EXPECT_EQ(out, replaced(text, "\"inputs\": { \"a\": \"cel\", \"b\": \"hatch\" } }",
                          "\"inputs\": { \"a\": \"cel\", \"b\": \"hatch\" }, \"params\": { "
                          "\"gain\": 2, \"note\": \"x\" } }"));
}

TEST(GraphEdit, GivesANodeWithoutPositionOne) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {position("comp", Json::array({120, 40}))});
  EXPECT_EQ(out, replaced(text, "\"fg\": \"ink\", \"bg\": \"shade\" } }",
                          "\"fg\": \"ink\", \"bg\": \"shade\" }, \"position\": [120, 40] }"));
}

TEST(GraphEdit, NewMembersOfOneNodeFollowTheOrderOfTheEdits) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {position("shade", Json::array({0, 1})), param("shade", "gain", 2),
                                 position("shade", Json::array({3, 4}))});
  EXPECT_EQ(out,
            replaced(text, "\"b\": \"hatch\" } }",
                     "\"b\": \"hatch\" }, \"position\": [3, 4], \"params\": { \"gain\": 2 } }"));
}

TEST(GraphEdit, ReplacesAnExistingPositionAndTheLastEditWins) {
  std::string text =
      "{\n  \"nodes\": {\n    \"a\": { \"type\": \"Blur\", \"position\": [ 1,2 ] // moved\n    }\n "
      " "
      "}\n}\n";
  std::string out =
      apply(text, {position("a", Json::array({5, 6})), position("a", Json::array({-7.25, 8}))});
  EXPECT_EQ(out, replaced(text, "[ 1,2 ]", "[-7.25, 8]"));
}

TEST(GraphEdit, AppliesTwoEditsOnOneLine) {
  std::string text = read_sample("toon.jsonc");
  std::string expected = replaced(
      text, "{ \"shades_s\": 0, \"shades_l\": 4, \"softness_px\": 1, \"min_lightness\": 0.12 }",
      "{ \"shades_s\": 0, \"shades_l\": 5, \"softness_px\": 2.5, \"min_lightness\": 0.12, "
      "\"rounding\": 1 }");
  EXPECT_EQ(apply(text, {param("cel", "shades_l", 5), param("cel", "softness_px", 2.5),
                         param("cel", "rounding", 1)}),
            expected);
  // The order of the edits in the call does not matter for values at different places.
  EXPECT_EQ(apply(text, {param("cel", "rounding", 1), param("cel", "softness_px", 2.5),
                         param("cel", "shades_l", 5)}),
            expected);
}

TEST(GraphEdit, InsertsIntoAnEmptyParamsObject) {
  std::string text =
      "{ \"nodes\": { \"a\": { \"params\": {} }, \"b\": { \"params\": { } }, "
      "\"c\": { \"params\": { // none yet\n } }, \"d\": {} } }";
  std::string out = apply(text, {param("a", "x", 1), param("b", "y", 2), param("b", "z", 3),
                                 param("c", "w", 4), position("d", Json::array({1, 2}))});
  EXPECT_EQ(out,
            "{ \"nodes\": { \"a\": { \"params\": { \"x\": 1 } }, \"b\": { \"params\": { "
            "\"y\": 2, \"z\": 3 } }, \"c\": { \"params\": { \"w\": 4 // none yet\n } }, "
            "\"d\": { \"position\": [1, 2] } } }");
}

TEST(GraphEdit, AnUnknownNodeIsAFailure) {
  std::string text = read_sample("toon.jsonc");
  JsonDocument doc = parse_ok(text, "samples/graphs/toon.jsonc");
  try {
    apply_graph_edits(text, doc, {param("ink", "width_px", 3), param("inq", "width_px", 3)});
    FAIL() << "no Failure";
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::usage);
    EXPECT_EQ(f.diagnostic().code, "graph-edit");
    EXPECT_EQ(f.diagnostic().format(),
              "samples/graphs/toon.jsonc:16:3: error[graph-edit]: cannot write parameter "
              "'inq.width_px': the graph has no node 'inq'\n  hint: did you mean 'ink'?");
  }
  EXPECT_THROW(apply_graph_edits(text, doc, {position("nope", Json::array({1, 2}))}), Failure);
  JsonDocument no_nodes = parse_ok("{}");
  EXPECT_THROW(apply_graph_edits("{}", no_nodes, {position("a", Json::array({1, 2}))}), Failure);
}

TEST(GraphEdit, BadEditsAreFailures) {
  std::string text = read_sample("toon.jsonc");
  JsonDocument doc = parse_ok(text);
  auto code = [&](const GraphEdit& e) {
    try {
      apply_graph_edits(text, doc, {e});
    } catch (const Failure& f) {
      return f.diagnostic().code;
    }
    return std::string("no failure");
  };
  EXPECT_EQ(code(param("ink", "width_px", std::numeric_limits<double>::quiet_NaN())), "graph-edit");
  EXPECT_EQ(code(param("ink", "width_px", std::numeric_limits<double>::infinity())), "graph-edit");
  EXPECT_EQ(code(GraphEdit{"ink", "inputs", "depth", "aovs.z"}), "graph-edit");
  EXPECT_EQ(code(GraphEdit{"ink", "params", "", 1}), "graph-edit");
  EXPECT_EQ(code(GraphEdit{"ink", "position", "x", 1}), "graph-edit");
  Json deep = 1;
  for (int i = 0; i < 150; ++i) deep = Json::array({deep});
  EXPECT_EQ(code(param("ink", "width_px", deep)), "graph-edit");
  JsonDocument bad = parse_ok("{ \"nodes\": { \"a\": { \"params\": 5 }, \"b\": 1 } }");
  EXPECT_THROW(apply_graph_edits("{ \"nodes\": { \"a\": { \"params\": 5 }, \"b\": 1 } }", bad,
                                 {param("a", "x", 1)}),
               Failure);
  EXPECT_THROW(apply_graph_edits("{ \"nodes\": { \"a\": { \"params\": 5 }, \"b\": 1 } }", bad,
                                 {param("b", "x", 1)}),
               Failure);
}

TEST(GraphEdit, EscapesQuotesAndBackslashesInStrings) {
  std::string text = read_sample("toon.jsonc");
  std::string value = "C:\\renders\\\"final\"\\toon.####.png\t\x01";
  std::string out = apply(text, {param("out", "path", value)});
  EXPECT_EQ(out, replaced(text, "\"../../out/sample/toon.####.png\"",
                          "\"C:\\\\renders\\\\\\\"final\\\"\\\\toon.####.png\\t\\u0001\""));
  EXPECT_EQ(parse_ok(out).value["nodes"]["out"]["params"]["path"], value);
  EXPECT_EQ(json_value_text("caf\xc3\xa9 /"), "\"caf\xc3\xa9 /\"");  // UTF-8 as it is
}

TEST(GraphEdit, WritesNumbersInTheShortestFormThatReadsBack) {
  EXPECT_EQ(json_value_text(0.1), "0.1");
  EXPECT_EQ(json_value_text(3.0), "3");
  EXPECT_EQ(json_value_text(-2.5), "-2.5");
  EXPECT_EQ(json_value_text(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(json_value_text(1e300), "1e+300");
  EXPECT_EQ(json_value_text(int64_t(-9007199254740993)), "-9007199254740993");
  EXPECT_EQ(json_value_text(Json::array({1, 0.5, 0})), "[1, 0.5, 0]");
  EXPECT_EQ(json_value_text(Json::array()), "[]");
  EXPECT_EQ(json_value_text(Json::object()), "{}");
  EXPECT_EQ(json_value_text(Json{{"b", true}, {"a", nullptr}}), "{ \"b\": true, \"a\": null }");
  for (double d : {0.1, 1.0 / 3.0, 1e-7, 123456.789, 5e-324, 1.7976931348623157e308}) {
    JsonDocument back = parse_ok(json_value_text(d));
    EXPECT_EQ(back.value.get<double>(), d) << json_value_text(d);
  }
  // In a file: 3.0 for an integer parameter (a browser has no integers) reads back as one.
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(text, {param("cel", "shades_s", 3.0), param("cel", "softness_px", 0.1)});
  EXPECT_EQ(out, replaced(text, "\"shades_s\": 0, \"shades_l\": 4, \"softness_px\": 1",
                          "\"shades_s\": 3, \"shades_l\": 4, \"softness_px\": 0.1"));
  EXPECT_TRUE(parse_ok(out).value["nodes"]["cel"]["params"]["shades_s"].is_number_integer());
}

TEST(GraphEdit, TheSavedSampleStillLoads) {
  std::string text = read_sample("toon.jsonc");
  std::string out = apply(
      text, {param("ink", "width_px", 3.5), param("cel", "shades_l", 6.0),
             param("hatch", "paper_color", Json::array({1, 0.5, 0})),
             position("comp", Json::array({120, 40})), position("shade", Json::array({0, 0}))});
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  std::string path = std::string(INKPASS_SOURCE_DIR) + "/samples/graphs/toon.jsonc";
  EXPECT_TRUE(load_graph_text(out, path, nodes::registry(), {}, graph, diagnostics));
  for (const auto& d : diagnostics) ADD_FAILURE() << d.format();
  EXPECT_EQ(graph.find("ink")->params["width_px"], 3.5);
  EXPECT_EQ(graph.find("cel")->params["shades_l"], 6);
}

}  // namespace
}  // namespace inkpass::graph
