// inkpass view's server, through a real HTTP client (issue 12): the safety rules, the same
// diagnostics as `inkpass validate`, recomputing only below an edit, pixels equal to the
// batch `comp` output, save that changes one value, and live reload.

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "graph/engine.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "support/test_support.h"
#include "view/display.h"
#include "view/server.h"
#include "view/session.h"

namespace inkpass::view {
namespace {

using test::run_inkpass;

const std::string kSource = INKPASS_SOURCE_DIR;
const std::string kAovs = kSource + "/tests/data/comp/still_life_128x96.exr";

class View : public ::testing::Test {
 protected:
  void SetUp() override {
    // The bundled toon graph on the 128x96 test AOVs, writing into the scratch folder.
    std::string text = test::read_bytes(kSource + "/samples/graphs/toon.jsonc");
    text = std::regex_replace(text, std::regex("../../out/sample/still_life.####.exr"), kAovs);
    text = std::regex_replace(text, std::regex("../../out/sample/toon.####.png"),
                              dir.file("toon.####.png"));
    original = text;
    test::write_bytes(graph_path(), text);
  }
  void TearDown() override {
    if (server) server->stop();
    if (thread.joinable()) thread.join();
  }
  std::string graph_path() const { return dir.file("toon.jsonc"); }

  void start(int watch_ms = 0) {
    session = std::make_unique<Session>(SessionOptions{graph_path(), "", {}});
    ServerOptions options;
    options.watch_interval_ms = watch_ms;
    server = std::make_unique<Server>(*session, options);
    port = server->bind();
    thread = std::thread([this] { server->run(); });
    client = std::make_unique<httplib::Client>("127.0.0.1", port);
    // A first image generates Hatch's TAM: seconds in a sanitizer build.
    client->set_read_timeout(std::chrono::seconds(300));
    headers = {{"X-Inkpass-Token", server->token()}};
  }
  // The response, or one with status -1 (and a test failure) when none came.
  static std::shared_ptr<httplib::Response> answer(httplib::Result r, const std::string& path) {
    if (r) return std::make_shared<httplib::Response>(r.value());
    ADD_FAILURE() << path << ": no response (" << httplib::to_string(r.error()) << ")";
    auto none = std::make_shared<httplib::Response>();
    none->status = -1;
    return none;
  }
  std::shared_ptr<httplib::Response> get(const std::string& path) {
    return answer(client->Get(path.c_str(), headers), path);
  }
  std::shared_ptr<httplib::Response> post(const std::string& path, const Json& body) {
    return answer(client->Post(path.c_str(), headers, body.dump(), "application/json"), path);
  }
  Json state() { return Json::parse(get("/api/state")->body); }
  Json node_stats() {
    Json stats;
    const Json s = state();
    for (const auto& n : s["nodes"]) stats[n["id"].get<std::string>()] = n["stats"]["state"];
    return stats;
  }

  test::ScratchDir dir;
  std::string original;
  std::unique_ptr<Session> session;
  std::unique_ptr<Server> server;
  std::thread thread;
  int port = 0;
  std::unique_ptr<httplib::Client> client;
  httplib::Headers headers;
};

TEST_F(View, RefusesRequestsWithoutTheTokenFromAnotherHostOrOrigin) {
  start();
  auto status = [&](const std::string& path, const httplib::Headers& h) {
    auto r = client->Get(path.c_str(), h);
    return r ? r->status : -1;
  };
  EXPECT_EQ(status("/api/state", {}), 403);
  EXPECT_EQ(status("/", {}), 403);
  EXPECT_EQ(status("/api/state", {{"X-Inkpass-Token", "0123"}}), 403);
  EXPECT_EQ(status("/api/state?token=" + server->token(), {}), 200);
  EXPECT_EQ(status("/api/state", headers), 200);
  // A DNS-rebinding page reaches 127.0.0.1 under its own host name.
  httplib::Headers rebinding = headers;
  rebinding.emplace("Host", "evil.example:" + std::to_string(port));
  EXPECT_EQ(status("/api/state", rebinding), 403);
  httplib::Headers other_site = headers;
  other_site.emplace("Origin", "http://evil.example");
  auto refused =
      answer(client->Post("/api/param", other_site,
                          R"({"node":"ink","param":"width_px","value":3})", "application/json"),
             "/api/param from another origin");
  EXPECT_EQ(refused->status, 403);
  EXPECT_NE(refused->body.find("view-forbidden"), std::string::npos);
  EXPECT_TRUE(state()["edits"].empty());
  // Only its own page: never a file from disk, whatever the path.
  EXPECT_EQ(status("/toon.jsonc", headers), 404);
  EXPECT_EQ(status("/../../etc/passwd", headers), 404);
  auto page = get("/");
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("viewer.js?token=" + server->token()), std::string::npos);
}

// respond(): the fuzz target's way in (tests/fuzz/fuzz_view.cpp) answers a raw request as a
// connection would: the same checks, the same routes, and a body over the cap refused.
TEST_F(View, StopEndsTheServerWhenItComesBeforeDuringOrAfterRunsStart) {
  // httplib's own stop() does nothing before its accept loop runs: a stop() that came first
  // left run() serving for ever (a test's TearDown hung in CI). Here stop() comes before run(),
  // and at once or after a few microseconds of a run() on another thread; every run() returns.
  session = std::make_unique<Session>(SessionOptions{graph_path(), "", {}});
  ServerOptions options;
  options.watch_interval_ms = 1;
  {
    Server early(*session, options);
    early.bind();
    early.stop();
    early.run();  // returns at once
  }
  for (int delay_us = 0; delay_us < 400; delay_us += 20) {
    Server racing(*session, options);
    racing.bind();
    std::thread serving([&] { racing.run(); });
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
    racing.stop();
    serving.join();
  }
}

TEST_F(View, ARawRequestIsAnsweredAsAConnectionWould) {
  start();
  const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
  const std::string token = "X-Inkpass-Token: " + server->token() + "\r\n";
  const std::string state = server->respond("GET /api/state HTTP/1.1\r\n" + host + token + "\r\n");
  EXPECT_EQ(state.rfind("HTTP/1.1 200", 0), 0u) << state.substr(0, 200);
  EXPECT_NE(state.find("\"nodes\""), std::string::npos);
  // A browser accepts Brotli and gzip, but compressing costs more than loopback saves
  // (33 ms for this state, 107 ms for viewer.js): the viewer sends every body as it is.
  for (const std::string path : {"/api/state", "/viewer.js", "/"}) {
    const std::string sent = server->respond("GET " + path + " HTTP/1.1\r\n" + host + token +
                                             "Accept-Encoding: gzip, deflate, br\r\n\r\n");
    const size_t end = sent.find("\r\n\r\n");
    ASSERT_NE(end, std::string::npos) << path;
    const std::string head = sent.substr(0, end);
    EXPECT_EQ(head.find("Content-Encoding"), std::string::npos) << path << ":\n" << head;
    EXPECT_NE(head.find("Content-Length: " + std::to_string(sent.size() - end - 4)),
              std::string::npos)
        << path << ":\n"
        << head;
  }
  const std::string refused = server->respond("GET /api/state HTTP/1.1\r\n" + host + "\r\n");
  EXPECT_EQ(refused.rfind("HTTP/1.1 403", 0), 0u) << refused.substr(0, 200);
  const std::string huge =
      server->respond("POST /api/param HTTP/1.1\r\n" + host + token +
                      "Content-Length: 100000\r\n\r\n" + std::string(100000, '{'));
  EXPECT_EQ(huge.rfind("HTTP/1.1 413", 0), 0u) << huge.substr(0, 200);
  EXPECT_EQ(server->respond("GARBAGE\r\n\r\n").rfind("HTTP/1.1 400", 0), 0u);
  // A value that is not UTF-8, quoted in the error: once a throw from the error handler that
  // ended the viewer (fuzz_view's first finding), now a 422 with U+FFFD in its place.
  const std::string latin1 = server->respond(
      "GET /api/image?node=ink&port=image&frame=1&x=0&y=\xC9 HTTP/1.1\r\n" + host + token + "\r\n");
  EXPECT_EQ(latin1.rfind("HTTP/1.1 422", 0), 0u) << latin1.substr(0, 300);
  EXPECT_NE(latin1.find("\xEF\xBF\xBD"), std::string::npos) << latin1;
}

// --memory-limit: an edit whose images would not fit is refused with compile's figure and
// the session keeps the graph it had (its image still computes); one that fits is applied.
// The command refuses a cache larger than the limit, and a limit that is not a size.
TEST_F(View, AnEditOverTheMemoryLimitIsRefusedAndTheLastImageStays) {
  const std::string path = dir.file("paper.jsonc");
  test::write_bytes(path, R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "paper": {"type": "Constant", "params": {"color": [0.9, 0.85, 0.8, 1], "size": [128, 96]}},
    "grade": {"type": "Grade", "inputs": {"image": "paper"}, "params": {"gain": 0.5}},
    "out": {"type": "Write", "inputs": {"image": "grade"}, "params": {"path": "paper.png"}}}})");
  SessionOptions options{path, "", {}};
  options.memory_limit_bytes = size_t(64) << 20;
  Session limited(options);
  ImageQuery query;
  query.node = "grade";
  ASSERT_NO_THROW(limited.image(query));
  const uint64_t version = limited.version();
  const EditResult huge = limited.set_param("paper", "size", Json::array({16384, 16384}));
  EXPECT_FALSE(huge.applied);
  ASSERT_FALSE(huge.diagnostics.empty());
  EXPECT_EQ(huge.diagnostics[0].code, "memory-limit");
  EXPECT_NE(huge.diagnostics[0].message.find("over the memory limit of 64 MiB"), std::string::npos)
      << huge.diagnostics[0].message;
  EXPECT_EQ(limited.version(), version) << "a refused edit changes nothing the page sees";
  EXPECT_EQ(limited.command().find("paper.size"), std::string::npos) << limited.command();
  const ViewedImage still = limited.image(query);
  EXPECT_EQ(still.image.width, 128);
  EXPECT_TRUE(limited.set_param("paper", "size", Json::array({256, 192})).applied);

  auto r =
      run_inkpass({"view", path, "--no-browser", "--cache-mb", "512", "--memory-limit", "256M"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err,
            "inkpass: error[memory-limit]: --cache-mb 512 (512 MiB) is more than the memory "
            "limit of 256 MiB\n  hint: lower --cache-mb or raise --memory-limit\n");
  r = run_inkpass({"view", path, "--no-browser", "--memory-limit", "lots"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error[memory-limit-syntax]: --memory-limit lots is not a size"),
            std::string::npos)
      << r.err;
}

TEST_F(View, AnOutOfRangeValueGetsTheDiagnosticValidatePrints) {
  start();
  auto r = post("/api/param", {{"node", "ink"}, {"param", "width_px"}, {"value", 100}});
  ASSERT_EQ(r->status, 422);
  const Json d = Json::parse(r->body)["diagnostics"].at(0);
  auto validated = run_inkpass({"validate", graph_path(), "--set", "ink.width_px=100"});
  EXPECT_EQ(validated.exit_code, 2);
  EXPECT_EQ(validated.err, "inkpass: " + d["text"].get<std::string>() + "\n");
  EXPECT_EQ(d["code"], "param-range");
  EXPECT_EQ(d["node"], "ink");
  EXPECT_EQ(d["param"], "width_px");
  EXPECT_TRUE(state()["edits"].empty());  // refused, not applied
  auto wrong_type = post("/api/param", {{"node", "cel"}, {"param", "shades_l"}, {"value", "four"}});
  EXPECT_EQ(wrong_type->status, 422);
  EXPECT_NE(wrong_type->body.find("param-type"), std::string::npos);
  auto no_node = post("/api/param", {{"node", "inc"}, {"param", "width_px"}, {"value", 3}});
  EXPECT_EQ(no_node->status, 422);
  EXPECT_NE(no_node->body.find("did you mean 'ink'?"), std::string::npos);
  auto not_json = answer(client->Post("/api/param", headers, "{node", "application/json"), "{node");
  EXPECT_EQ(not_json->status, 422);
  EXPECT_NE(not_json->body.find("view-request"), std::string::npos);
}

TEST_F(View, AnEditRecomputesOnlyTheNodesBelowIt) {
  start();
  ASSERT_EQ(get("/api/image?node=out")->status, 200);
  Json first = node_stats();
  for (const char* id : {"aovs", "cel", "hatch", "shade", "ink", "comp"})
    EXPECT_EQ(first[id], "computed") << id;
  ASSERT_EQ(post("/api/param", {{"node", "ink"}, {"param", "width_px"}, {"value", 3}})->status,
            200);
  ASSERT_EQ(get("/api/image?node=out")->status, 200);
  Json after = node_stats();
  // What the edited node and the merge below it read comes from the cache; what only feeds
  // the cached Multiply is not even looked at.
  for (const char* id : {"aovs", "shade"}) EXPECT_EQ(after[id], "cached") << id;
  for (const char* id : {"cel", "hatch"}) EXPECT_EQ(after[id], "idle") << id;
  for (const char* id : {"ink", "comp"}) EXPECT_EQ(after[id], "computed") << id;
  // Viewing a node above the edit computes nothing.
  ASSERT_EQ(get("/api/image?node=shade")->status, 200);
  EXPECT_EQ(node_stats()["shade"], "cached");
  EXPECT_EQ(node_stats()["ink"], "idle");
}

// The viewed Write node and the PNG `inkpass comp` writes with the same --set: same bytes.
TEST_F(View, ViewedPixelsEqualTheBatchOutputBitForBit) {
  start();
  ASSERT_EQ(post("/api/param", {{"node", "ink"}, {"param", "width_px"}, {"value", 3}})->status,
            200);
  auto r = get("/api/image?node=out");
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("X-Image-Width"), "128");
  EXPECT_EQ(r->get_header_value("X-Image-Height"), "96");
  ASSERT_EQ(r->body.size(), size_t(128 * 96 * 4));
  const std::string command = state()["command"];
  EXPECT_EQ(command, "inkpass comp " + graph_path() + " --set ink.width_px=3");
  auto comp = run_inkpass({"comp", graph_path(), "--set", "ink.width_px=3"});
  ASSERT_EQ(comp.exit_code, 0) << comp.err;
  auto in = OIIO::ImageInput::open(dir.file("toon.0001.png"));
  ASSERT_TRUE(in);
  ASSERT_EQ(in->spec().nchannels, 4);
  std::vector<uint8_t> png(size_t(128 * 96 * 4));
  ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, png.data()));
  EXPECT_EQ(std::memcmp(png.data(), r->body.data(), png.size()), 0);
}

TEST_F(View, RegionsProxiesAndDataChannels) {
  start();
  auto full = get("/api/image?node=comp");
  ASSERT_EQ(full->status, 200);
  auto crop = get("/api/image?node=comp&x=20&y=10&w=40&h=30");
  ASSERT_EQ(crop->status, 200);
  EXPECT_EQ(crop->get_header_value("X-Region"), "20,10,40,30");
  ASSERT_EQ(crop->body.size(), size_t(40 * 30 * 4));
  for (int y = 0; y < 30; ++y)
    ASSERT_EQ(crop->body.substr(size_t(y) * 160, 160),
              full->body.substr((size_t(y + 10) * 128 + 20) * 4, 160))
        << "row " << y;
  auto proxy = get("/api/image?node=comp&scale=4");
  EXPECT_EQ(proxy->get_header_value("X-Image-Width"), "32");
  EXPECT_EQ(proxy->get_header_value("X-Image-Height"), "24");
  EXPECT_EQ(proxy->get_header_value("X-Proxy"), "4");
  EXPECT_EQ(proxy->body.size(), size_t(32 * 24 * 4));
  // Zoomed out, the engine computes at the largest of 1, 1.5, 2, 3, 4, 6, 8 in the scale
  // (graph/proxy.h) and the display filters the rest: the size and the pixels covered are those of
  // the full-size path, and the picture is the full frame's, filtered down, to a few codes.
  EXPECT_EQ(get("/api/image?node=comp&scale=1.25")->get_header_value("X-Proxy"), "1");
  EXPECT_EQ(get("/api/image?node=comp&scale=1.75")->get_header_value("X-Proxy"), "1.5");
  auto shown = get("/api/image?node=comp&x=16&y=8&w=100&h=80&scale=2.5");
  ASSERT_EQ(shown->status, 200) << shown->body;
  EXPECT_EQ(shown->get_header_value("X-Proxy"), "2");
  EXPECT_EQ(shown->get_header_value("X-Image-Width"), "40");
  EXPECT_EQ(shown->get_header_value("X-Image-Height"), "32");
  EXPECT_EQ(shown->get_header_value("X-Region"), "16,8,100,80");
  {
    // The same view from the full frame, as the display alone filters it.
    graph::Graph graph;
    std::vector<Diagnostic> diagnostics;
    ASSERT_TRUE(graph::load_graph(graph_path(), nodes::registry(), {}, graph, diagnostics));
    graph::Plan plan;
    ExitCode code;
    ASSERT_TRUE(graph::compile(graph, 1, {}, plan, diagnostics, code));
    graph::Cache cache;
    graph::RunStats stats;
    int comp = 0;
    while (plan.nodes[size_t(comp)].source->id != "comp") ++comp;
    auto frame = graph::evaluate(plan, cache, stats, {comp, 0, Region::of_size(128, 96)});
    DisplayRequest request;
    request.region = {16, 8, 116, 88};
    request.scale = 2.5;
    const DisplayImage filtered = to_display(*frame, request);
    ASSERT_EQ(filtered.bytes(), shown->body.size());
    double difference = 0;
    for (size_t i = 0; i < filtered.bytes(); ++i)
      difference += std::abs(int(filtered.rgba[i]) - int(uint8_t(shown->body[i])));
    // 8.0 here: on a frame this small the ring is 10 pixels thick, and at half size its
    // normals turn twice as fast from pixel to pixel, so Outline finds creases on it that the
    // full frame has not (docs/viewer-api.md). A proxy one of its pixels off differs by 15.
    EXPECT_LT(difference / double(filtered.bytes()), 10.0) << "mean code difference";
  }

  // Depth as grey over its finite extent, the no-hit 1e10 left out.
  const Image aovs = io::read_image(kAovs);
  float lo = 1e30f, hi = -1e30f;
  const Plane& z = aovs.plane("Z");
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x)
      if (z.at(x, y) < 1e9f) lo = std::min(lo, z.at(x, y)), hi = std::max(hi, z.at(x, y));
  auto depth = get("/api/image?node=aovs&port=depth&channel=Z");
  ASSERT_EQ(depth->status, 200) << depth->body;
  std::ostringstream range;
  range << lo << "," << hi;
  EXPECT_EQ(depth->get_header_value("X-Range"), range.str());
  auto fixed = get("/api/image?node=aovs&port=depth&channel=Z&lo=0&hi=1e3");
  EXPECT_EQ(fixed->get_header_value("X-Range"), "0,1000");

  auto probe = get("/api/probe?node=aovs&port=depth&x=64&y=50");
  ASSERT_EQ(probe->status, 200) << probe->body;
  EXPECT_FLOAT_EQ(Json::parse(probe->body)["channels"]["Z"].get<float>(), z.at(64, 50));

  for (const auto& [query, code] : std::vector<std::pair<std::string, std::string>>{
           {"/api/image?node=comp&scale=0.5", "view-scale"},
           {"/api/image?node=comp&scale=16", "view-scale"},
           {"/api/image?node=comp&scale=two", "view-request"},
           {"/api/image?node=nope", "view-node"},
           {"/api/image?node=comp&channel=Q", "view-channel"},
           {"/api/image?node=comp&x=abc", "view-request"},
           {"/api/image?node=aovs&port=colour", "view-port"},
           {"/api/probe?node=comp&x=500&y=5", "view-probe"}}) {
    auto bad = get(query);
    EXPECT_EQ(bad->status, 422) << query;
    EXPECT_NE(bad->body.find("\"" + code + "\""), std::string::npos) << query << ": " << bad->body;
  }
}

// A proxy at the size a zoomed-out view shows (scale 1/zoom, any number from 1 to 8): each
// output pixel is the area average of its footprint, a whole pixel weighing 1 and a cut one
// its part inside.
TEST(ViewDisplay, AProxyAveragesEachPixelsFootprintByArea) {
  Image image(7, 4);
  Plane& z = image.add_channel("Z");
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 7; ++x) z.at(x, y) = float(x + 7 * y) / 27.0f;
  const auto code = [](double v) { return int(std::nearbyint(std::clamp(v, 0.0, 1.0) * 255)); };
  DisplayRequest request;
  request.channel = "Z";
  request.lo = 0.0f;
  request.hi = 1.0f;
  request.region = {0, 0, 7, 4};
  request.scale = 1.5;
  const DisplayImage proxy = to_display(image, request);
  ASSERT_EQ(proxy.width, 5);  // ceil(7 / 1.5)
  ASSERT_EQ(proxy.height, 3);
  const auto expected = [&](int ox, int oy) {
    double sum = 0, area = 0;
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 7; ++x) {
        const double wx =
            std::max(0.0, std::min({x + 1.0, (ox + 1) * 1.5, 7.0}) - std::max(double(x), ox * 1.5));
        const double wy =
            std::max(0.0, std::min({y + 1.0, (oy + 1) * 1.5, 4.0}) - std::max(double(y), oy * 1.5));
        sum += wx * wy * z.at(x, y);
        area += wx * wy;
      }
    return sum / area;
  };
  for (int oy = 0; oy < 3; ++oy)
    for (int ox = 0; ox < 5; ++ox)
      EXPECT_EQ(int(proxy.rgba[(size_t(oy) * 5 + ox) * 4]), code(expected(ox, oy)))
          << ox << "," << oy;
  // Whole-number scales are boxes: scale 2 of the top-left 2x2 block.
  request.scale = 2;
  const DisplayImage box = to_display(image, request);
  ASSERT_EQ(box.width, 4);
  EXPECT_EQ(int(box.rgba[0]), code((z.at(0, 0) + z.at(1, 0) + z.at(0, 1) + z.at(1, 1)) / 4.0));
  // A flat image stays flat at any scale: the weights of every footprint sum to its area.
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 7; ++x) z.at(x, y) = 0.6f;
  for (double scale : {1.37, 2.5, 3.0, 7.9}) {
    request.scale = scale;
    const DisplayImage flat = to_display(image, request);
    for (size_t i = 0; i < flat.bytes(); i += 4) ASSERT_EQ(int(flat.rgba[i]), 153) << scale;
  }
}

// An image computed at 1/2 or 1/1.5 (the engine's proxy) shows any region of the frame, at
// any scale, as the same image blown up would: each of its pixels covers 2x2 (1.5x1.5) of the
// frame's, and the output keeps the frame's size and the region it covers.
TEST(ViewDisplay, AProxyImageShowsTheFramesPixelsItCovers) {
  Image half(5, 3), blown(10, 6);
  Plane& z = half.add_channel("Z");
  Plane& zz = blown.add_channel("Z");
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 10; ++x) zz.at(x, y) = z.at(x / 2, y / 2) = float(x / 2 + 5 * (y / 2)) / 15;
  DisplayRequest request;
  request.channel = "Z";
  request.lo = 0.0f;
  request.hi = 1.0f;
  for (const Region region : {Region{0, 0, 10, 6}, Region{1, 1, 9, 6}, Region{3, 0, 8, 5}})
    for (double scale : {1.0, 1.5, 2.0, 2.75}) {
      SCOPED_TRACE(std::to_string(region.x0) + "," + std::to_string(region.y0) + " scale " +
                   std::to_string(scale));
      request.region = region;
      request.scale = scale;
      request.proxy = 1;
      const DisplayImage expected = to_display(blown, request);
      request.proxy = 2;
      const DisplayImage shown = to_display(half, request);
      ASSERT_EQ(shown.width, expected.width);
      ASSERT_EQ(shown.height, expected.height);
      EXPECT_EQ(shown.covers, region);
      for (size_t i = 0; i < shown.bytes(); ++i)
        ASSERT_NEAR(int(shown.rgba[i]), int(expected.rgba[i]), 1) << "byte " << i;
    }
  // At 1/1.5 each of its pixels covers 1.5 x 1.5 of the frame's: an output pixel is the exact
  // area integral of that over its footprint.
  const auto overlap = [](double a0, double a1, double b0, double b1) {
    return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
  };
  request.proxy = 1.5;
  for (const Region region : {Region{0, 0, 7, 4}, Region{1, 1, 7, 4}})
    for (double scale : {1.0, 1.5, 2.25}) {
      SCOPED_TRACE(std::to_string(region.x0) + " scale " + std::to_string(scale));
      request.region = region;
      request.scale = scale;
      const DisplayImage shown = to_display(half, request);
      ASSERT_EQ(shown.width, int(std::ceil(region.width() / scale - 1e-9)));
      for (int oy = 0; oy < shown.height; ++oy)
        for (int ox = 0; ox < shown.width; ++ox) {
          const double x0 = region.x0 + ox * scale, x1 = std::min(x0 + scale, double(region.x1));
          const double y0 = region.y0 + oy * scale, y1 = std::min(y0 + scale, double(region.y1));
          double sum = 0, area = 0;
          for (int y = 0; y < 3; ++y)
            for (int x = 0; x < 5; ++x) {
              const double weight =
                  overlap(x0, x1, x * 1.5, x * 1.5 + 1.5) * overlap(y0, y1, y * 1.5, y * 1.5 + 1.5);
              sum += weight * z.at(x, y);
              area += weight;
            }
          const int code = int(std::nearbyint(sum / area * 255));
          ASSERT_NEAR(int(shown.rgba[(size_t(oy) * size_t(shown.width) + size_t(ox)) * 4]), code, 1)
              << ox << "," << oy;
        }
    }
}

TEST_F(View, SaveChangesOnlyTheEditedValueAndReloadFollowsTheFile) {
  start();
  ASSERT_EQ(post("/api/param", {{"node", "ink"}, {"param", "width_px"}, {"value", 3.5}})->status,
            200);
  EXPECT_TRUE(state()["dirty"]);
  auto saved = post("/api/save", Json::object());
  ASSERT_EQ(saved->status, 200) << saved->body;
  EXPECT_EQ(Json::parse(saved->body)["changed"], Json::array({"ink.width_px"}));
  std::string expected = original;
  const std::string before = R"("params": { "width_px": 2 })";
  ASSERT_NE(expected.find(before), std::string::npos);
  expected.replace(expected.find(before), before.size(), R"("params": { "width_px": 3.5 })");
  EXPECT_EQ(test::read_bytes(graph_path()), expected);
  EXPECT_FALSE(state()["dirty"]);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"toon.jsonc"}));  // no temporary left

  // An editor changes the file: the session loads it again, keeping an unsaved edit.
  ASSERT_EQ(post("/api/param", {{"node", "cel"}, {"param", "shades_l"}, {"value", 6}})->status,
            200);
  const uint64_t version = session->version();
  std::string edited = expected;
  edited.replace(edited.find("3.5"), 3, "1.25");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a new modification time
  test::write_bytes(graph_path(), edited);
  EXPECT_TRUE(session->reload_if_changed());
  EXPECT_GT(session->version(), version);
  const Json s = state();
  for (const auto& n : s["nodes"])
    for (const auto& p : n["params"]) {
      if (n["id"] == "ink" && p["name"] == "width_px") {
        EXPECT_EQ(p["value"], 1.25);
      }
      if (n["id"] == "cel" && p["name"] == "shades_l") {
        EXPECT_EQ(p["edited"], true);
      }
    }
  EXPECT_FALSE(session->reload_if_changed());

  // A file broken in the editor: the state says why, the page stays alive.
  test::write_bytes(graph_path(), edited.substr(0, edited.size() / 2));
  EXPECT_TRUE(session->reload_if_changed());
  const Json broken = state();
  ASSERT_FALSE(broken["diagnostics"].empty());
  EXPECT_EQ(broken["diagnostics"][0]["code"], "syntax");
  EXPECT_EQ(get("/api/image?node=out")->status, 422);
}

// A path of a --set on the command line is relative to the folder the viewer started in;
// a path typed in the panel is relative to the graph file, as the file's own paths are.
// "Copy as command" gives both from the current folder, and Save writes both from the file.
TEST(ViewPaths, CommandLinePathsAreFromTheCurrentFolderAndPanelPathsFromTheFile) {
  test::ScratchDir dir;
  std::filesystem::create_directories(dir.path() / "shots");
  test::write_bytes(dir.file("shots/paper.jsonc"), R"({"format": "inkpass-graph", "version": 1,
  "nodes": {
    "paper": {"type": "Constant", "params": {"size": [8, 8]}},
    "one": {"type": "Write", "inputs": {"image": "paper"}, "params": {"path": "one.png"}},
    "two": {"type": "Write", "inputs": {"image": "paper"}, "params": {"path": "two.png"}}}})");
  const std::filesystem::path started_in = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  {
    Session session(SessionOptions{"shots/paper.jsonc", "", {"one.path=renders/one.png"}});
    ASSERT_TRUE(session.set_param("two", "path", "more/two.png").applied);
    EXPECT_EQ(session.command(),
              "inkpass comp shots/paper.jsonc --set 'one.path=\"renders/one.png\"' --set "
              "'two.path=\"shots/more/two.png\"'");
    EXPECT_EQ(session.save(), (std::vector<std::string>{"one.path", "two.path"}));
  }
  std::filesystem::current_path(started_in);
  const std::string saved = test::read_bytes(dir.file("shots/paper.jsonc"));
  EXPECT_NE(saved.find(R"("path": "../renders/one.png")"), std::string::npos) << saved;
  EXPECT_NE(saved.find(R"("path": "more/two.png")"), std::string::npos) << saved;
}

TEST(ViewCli, RefusesABadCommandLine) {
  auto missing = run_inkpass({"view", "/nonexistent/graph.jsonc", "--no-browser"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("error[graph-unreadable]"), std::string::npos) << missing.err;
  auto port = run_inkpass({"view", kSource + "/samples/graphs/toon.jsonc", "--port", "70000"});
  EXPECT_EQ(port.exit_code, 2);
  auto set = run_inkpass({"view", kSource + "/samples/graphs/toon.jsonc", "--set", "inkwidth"});
  EXPECT_EQ(set.exit_code, 2);
  EXPECT_NE(set.err.find("set-syntax"), std::string::npos) << set.err;
}

}  // namespace
}  // namespace inkpass::view
