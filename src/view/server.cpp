#include "view/server.h"

#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <random>

namespace inkpass::view {

namespace {

constexpr size_t kMaxBodyBytes = size_t(64) << 10;
constexpr int kMaxCoordinate = 1 << 16;

std::string random_token() {
  std::random_device device;
  std::string token;
  static const char* hex = "0123456789abcdef";
  for (int i = 0; i < 32; ++i) token += hex[device() & 15];
  return token;
}

// Compares in time that depends only on the lengths, so the token cannot be guessed byte by
// byte from response times.
bool same_secret(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

Diagnostic request_error(std::string message) {
  return {Severity::error, "view-request", std::move(message), {}, {}};
}

// Sends `body` as it is. httplib compresses a set_content() body whenever the browser accepts
// it, with Brotli at its highest quality: 107 ms for viewer.js and 33 ms for an 18 KB
// /api/state on this machine, against under 2 ms to send them uncompressed over loopback
// (performance.md, the viewer). A provider of known length is sent without compression.
void send_uncompressed(httplib::Response& res, std::string body, const char* type) {
  if (body.empty()) return res.set_content(body, type);  // nothing to compress
  auto shared = std::make_shared<const std::string>(std::move(body));
  res.set_content_provider(shared->size(), type,
                           [shared](size_t offset, size_t length, httplib::DataSink& sink) {
                             return sink.write(shared->data() + offset, length);
                           });
}

// A message may quote what the request sent, which need not be UTF-8 (?y=%C9): such bytes
// become U+FFFD. dump()'s default is to throw, and from the exception handler that ended the
// process (found by fuzz_view).
void send_json(httplib::Response& res, const Json& body, int status = 200) {
  res.status = status;
  send_uncompressed(res, body.dump(-1, ' ', false, Json::error_handler_t::replace),
                    "application/json");
}

int parse_int(const httplib::Request& req, const std::string& name, int fallback, int lo, int hi) {
  if (!req.has_param(name.c_str())) return fallback;
  const std::string text = req.get_param_value(name.c_str());
  int value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value < lo || value > hi)
    throw Failure(
        request_error("query parameter '" + name + "' must be a whole number in [" +
                      std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'"),
        ExitCode::usage);
  return value;
}

std::optional<float> parse_float(const httplib::Request& req, const std::string& name) {
  if (!req.has_param(name.c_str()) || req.get_param_value(name.c_str()).empty())
    return std::nullopt;
  const std::string text = req.get_param_value(name.c_str());
  try {
    size_t used = 0;
    const float v = std::stof(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw Failure(
      request_error("query parameter '" + name + "' must be a finite number, got '" + text + "'"),
      ExitCode::usage);
}

ImageQuery parse_query(const httplib::Request& req) {
  ImageQuery q;
  q.node = req.get_param_value("node");
  if (q.node.empty()) throw Failure(request_error("the query needs node=ID"), ExitCode::usage);
  q.port = req.get_param_value("port");
  if (req.has_param("frame")) q.frame = parse_int(req, "frame", 1, -1000000000, 1000000000);
  DisplayRequest& d = q.display;
  if (req.has_param("channel")) d.channel = req.get_param_value("channel");
  d.lo = parse_float(req, "lo");
  d.hi = parse_float(req, "hi");
  const int x = parse_int(req, "x", 0, 0, kMaxCoordinate);
  const int y = parse_int(req, "y", 0, 0, kMaxCoordinate);
  const int w = parse_int(req, "w", 0, 0, kMaxCoordinate);
  const int h = parse_int(req, "h", 0, 0, kMaxCoordinate);
  d.region = (w > 0 && h > 0) ? Region{x, y, x + w, y + h} : Region{};
  d.scale = parse_float(req, "scale").value_or(1.0f);
  return q;
}

Json parse_body(const httplib::Request& req) {
  Json body = Json::parse(req.body, nullptr, false);
  if (body.is_discarded() || !body.is_object())
    throw Failure(request_error("the request body must be a JSON object"), ExitCode::usage);
  return body;
}

std::string body_string(const Json& body, const char* key) {
  if (!body.contains(key) || !body[key].is_string())
    throw Failure(request_error(std::string("the request body needs \"") + key + "\": a string"),
                  ExitCode::usage);
  return body[key].get<std::string>();
}

}  // namespace

namespace {

// httplib keeps its request loop protected: this makes it reachable for respond().
class RawRequestServer : public httplib::Server {
 public:
  using httplib::Server::process_request;
};

// A connection made of a byte string: reads consume the request, writes collect the response.
class StringStream final : public httplib::Stream {
 public:
  explicit StringStream(std::string_view request) : request_(request) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const size_t n = std::min(size, request_.size() - at_);
    std::copy_n(request_.data() + at_, n, ptr);
    at_ += n;
    return ssize_t(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    response_.append(ptr, size);
    return ssize_t(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  std::string& response() { return response_; }

 private:
  std::string_view request_;
  size_t at_ = 0;
  std::string response_;
};

}  // namespace

std::string Server::respond(std::string_view request) {
  StringStream stream(request);
  bool closed = false;
  static_cast<RawRequestServer&>(*http_).process_request(stream, true, closed, nullptr);
  return std::move(stream.response());
}

bool is_loopback(const std::string& address) {
  return address == "127.0.0.1" || address == "::1" || address == "localhost";
}

Server::Server(Session& session, ServerOptions options)
    : session_(session), options_(std::move(options)), http_(std::make_unique<RawRequestServer>()) {
  if (options_.token.empty()) options_.token = random_token();
  http_->set_payload_max_length(kMaxBodyBytes);
  http_->set_tcp_nodelay(true);
  install_routes();
}

Server::~Server() {
  stop();
}

int Server::bind() {
  const int port = options_.port == 0
                       ? http_->bind_to_any_port(options_.bind)
                       : (http_->bind_to_port(options_.bind, options_.port) ? options_.port : -1);
  if (port <= 0)
    fail_usage("view-bind",
               "cannot listen on " + options_.bind + ":" + std::to_string(options_.port),
               "is another program using the port? --port 0 picks a free one");
  port_ = port;
  return port;
}

std::string Server::url() const {
  const std::string host =
      options_.bind.find(':') != std::string::npos ? "[" + options_.bind + "]" : options_.bind;
  return "http://" + host + ":" + std::to_string(port_) + "/?token=" + options_.token;
}

bool Server::allowed_host(const std::string& host) const {
  // Bound to another address, the page is reached by whatever name the machine has there;
  // the token alone guards it (the command warns).
  if (!is_loopback(options_.bind)) return true;
  const std::string port = ":" + std::to_string(port_);
  return host == "127.0.0.1" + port || host == "localhost" + port || host == "[::1]" + port;
}

void Server::install_routes() {
  http_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("X-Frame-Options", "DENY");
    res.set_header("Referrer-Policy", "no-referrer");
    const std::string host = req.get_header_value("Host");
    const std::string origin = req.get_header_value("Origin");
    std::string why;
    if (!allowed_host(host)) {
      why = "the Host header '" + host + "' is not this server";
    } else if (!origin.empty() && origin != "http://" + host) {
      why = "requests from the origin '" + origin + "' are refused";
    } else {
      const std::string token = req.has_param("token") ? req.get_param_value("token")
                                                       : req.get_header_value("X-Inkpass-Token");
      if (!same_secret(token, options_.token))
        why = "a valid session token is needed (open the URL that inkpass view printed)";
    }
    if (why.empty()) return httplib::Server::HandlerResponse::Unhandled;
    send_json(
        res,
        {{"diagnostics",
          Json::array({{{"severity", "error"}, {"code", "view-forbidden"}, {"message", why}}})}},
        403);
    return httplib::Server::HandlerResponse::Handled;
  });
  http_->set_exception_handler(
      [this](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        try {
          std::rethrow_exception(ep);
        } catch (const Failure& f) {
          send_json(res, {{"diagnostics", session_.describe({f.diagnostic()})}},
                    f.exit_code() == ExitCode::usage ? 422 : 500);
        } catch (const std::exception& e) {
          send_json(res, {{"diagnostics", session_.describe({request_error(e.what())})}}, 500);
        }
      });

  const auto page = [this](const char* text, const char* type) {
    return [this, text, type](const httplib::Request&, httplib::Response& res) {
      std::string body = text;
      for (size_t at; (at = body.find("{{TOKEN}}")) != std::string::npos;)
        body.replace(at, 9, options_.token);
      if (std::string_view(type).rfind("text/html", 0) == 0)
        res.set_header("Content-Security-Policy",
                       "default-src 'self'; img-src 'self' data: blob:; "
                       "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'");
      send_uncompressed(res, std::move(body), type);
    };
  };
  http_->Get("/", page(kIndexHtml, "text/html; charset=utf-8"));
  http_->Get("/viewer.js", page(kViewerJs, "text/javascript; charset=utf-8"));
  http_->Get("/viewer.css", page(kViewerCss, "text/css; charset=utf-8"));

  http_->Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    send_json(res, session_.state());
  });
  http_->Get("/api/version", [this](const httplib::Request&, httplib::Response& res) {
    send_json(res, {{"version", session_.version()}});
  });
  http_->Get("/api/image", [this](const httplib::Request& req, httplib::Response& res) {
    // Shared with the content provider, which sends the pixels without copying them.
    auto viewed = std::make_shared<ViewedImage>(session_.image(parse_query(req)));
    const DisplayImage& image = viewed->image;
    res.set_header("X-Image-Width", std::to_string(image.width));
    res.set_header("X-Image-Height", std::to_string(image.height));
    const Region& c = image.covers;
    res.set_header("X-Region", std::to_string(c.x0) + "," + std::to_string(c.y0) + "," +
                                   std::to_string(c.width()) + "," + std::to_string(c.height()));
    if (image.data) {
      std::ostringstream range;
      range << image.lo << "," << image.hi;
      res.set_header("X-Range", range.str());
    }
    res.set_header("X-Compute-Ms", std::to_string(viewed->compute_ms));
    res.set_header("X-Display-Ms", std::to_string(viewed->display_ms));
    std::ostringstream proxy;
    proxy << viewed->proxy;
    res.set_header("X-Proxy", proxy.str());
    res.set_content_provider(image.bytes(), "application/octet-stream",
                             [viewed](size_t offset, size_t length, httplib::DataSink& sink) {
                               return sink.write(
                                   reinterpret_cast<const char*>(viewed->image.rgba.get()) + offset,
                                   length);
                             });
  });
  http_->Get("/api/probe", [this](const httplib::Request& req, httplib::Response& res) {
    const int x = parse_int(req, "x", -1, 0, kMaxCoordinate);
    const int y = parse_int(req, "y", -1, 0, kMaxCoordinate);
    if (x < 0 || y < 0) throw Failure(request_error("the probe needs x= and y="), ExitCode::usage);
    send_json(res, session_.probe(parse_query(req), x, y));
  });

  const auto reply = [this](httplib::Response& res, const EditResult& result) {
    if (result.applied)
      send_json(res, session_.state());
    else
      send_json(res, {{"diagnostics", session_.describe(result.diagnostics)}}, 422);
  };
  http_->Post("/api/param", [this, reply](const httplib::Request& req, httplib::Response& res) {
    const Json body = parse_body(req);
    if (!body.contains("value"))
      throw Failure(request_error("the request body needs \"value\" (null reverts the edit)"),
                    ExitCode::usage);
    reply(res,
          session_.set_param(body_string(body, "node"), body_string(body, "param"), body["value"]));
  });
  http_->Post("/api/position", [this, reply](const httplib::Request& req, httplib::Response& res) {
    const Json body = parse_body(req);
    reply(res, session_.set_position(body_string(body, "node"), body.value("position", Json())));
  });
  http_->Post("/api/frame", [this, reply](const httplib::Request& req, httplib::Response& res) {
    const Json body = parse_body(req);
    if (!body.contains("frame") || !body["frame"].is_number_integer())
      throw Failure(request_error("the request body needs \"frame\": a whole number"),
                    ExitCode::usage);
    reply(res, session_.set_frame(body["frame"].get<int>()));
  });
  http_->Post("/api/save", [this](const httplib::Request&, httplib::Response& res) {
    const std::vector<std::string> changed = session_.save();
    send_json(res, {{"saved", session_.file()}, {"changed", changed}});
  });
}

void Server::run() {
  if (options_.watch_interval_ms > 0)
    watcher_ = std::thread([this] {
      while (!stopping_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(options_.watch_interval_ms));
        try {
          if (!stopping_) session_.reload_if_changed();
        } catch (const std::exception&) {
          // A file caught half-written: the next look reads it whole.
        }
      }
    });
  // httplib's stop() does nothing until its accept loop runs: stop() waits for the loop when
  // run() got this far before it, and run() does not start the loop when stop() came first.
  run_state_ = RunState::starting;
  if (!stopping_) http_->listen_after_bind();
  run_state_ = RunState::finished;
}

void Server::stop() {
  stopping_ = true;
  if (http_) {
    while (run_state_ == RunState::starting && !http_->is_running())
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    http_->stop();
  }
  if (run_state_ != RunState::not_started && watcher_.joinable() &&
      watcher_.get_id() != std::this_thread::get_id())
    watcher_.join();
}

}  // namespace inkpass::view
