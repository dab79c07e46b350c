#pragma once
// The sketch pad's HTTP plumbing (app/sketch_pad.h): how a route's handler answers. A
// handler throws HttpError for a 4xx of its own, core::InputError for bad input (400),
// core::UnknownClipError (404) or RequestTooLarge (413); anything else is our bug (500,
// logged). guarded_body() reads a POST's body as it arrives, within the limit.

#include <httplib.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "app/server_api.h"
#include "core/error.h"
#include "core/json_text.h"

namespace s2m::app {

// A 4xx answer: the handler throws, the dispatcher writes {"error": message}.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& message) : std::runtime_error(message), status(s) {}
};

// Invalid UTF-8 is replaced (U+FFFD), never an error: a message may quote the bytes of a
// broken request ("ill-formed UTF-8 byte; last read: ...").
inline void send_json(httplib::Response& res, const nlohmann::json& j, int status = 200) {
  res.status = status;
  res.set_content(j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "application/json");
}

inline nlohmann::json parse_body(const httplib::Request& req, const std::string& what) {
  if (req.body.empty()) throw HttpError(400, "the request has no body; send JSON");
  return core::parse_json(req.body, what);
}

inline std::string content_type(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// Runs a handler, turning HttpError and bad input into a 4xx JSON answer (an unknown clip
// is 404, a request over a limit 413); anything else is our bug: 500.
template <class F>
void answer(F& f, const httplib::Request& req, httplib::Response& res) {
  try {
    f(req, res);
  } catch (const HttpError& e) {
    send_json(res, {{"error", e.what()}}, e.status);
  } catch (const core::UnknownClipError& e) {
    send_json(res, {{"error", e.what()}}, 404);
  } catch (const RequestTooLarge& e) {
    send_json(res, {{"error", e.what()}, {"limit", e.limit}, {"max", e.max}}, 413);
  } catch (const core::InputError& e) {
    send_json(res, {{"error", e.what()}}, 400);
  } catch (const std::exception& e) {
    // A broken invariant (std::invalid_argument included: the request checks come first) is
    // a bug of ours to fix, logged with the request, not a 4xx that hides it.
    std::fprintf(stderr, "internal error answering %s %s (%zu body bytes): %s\n", req.method.c_str(),
                 req.path.substr(0, 200).c_str(), req.body.size(), e.what());
    send_json(res, {{"error", std::string("internal error: ") + e.what()}}, 500);
  }
}

template <class F>
httplib::Server::Handler guarded(F f) {
  return [f](const httplib::Request& req, httplib::Response& res) mutable { answer(f, req, res); };
}

// A POST route whose body is read here, as it arrives, up to kMaxBodyBytes whatever its
// framing: httplib refuses a Content-Length over the limit itself, but reads a chunked
// body whole (Debian's cpp-httplib 0.11.4). Over the limit the read stops and the answer
// is 413; the handler sees the request with its body.
template <class F>
httplib::Server::HandlerWithContentReader guarded_body(F f) {
  return [f](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& read) mutable {
    auto with_body = [&f, &read](const httplib::Request& r, httplib::Response& out) {
      std::string body;
      bool over = false;
      const bool whole = read([&](const char* data, size_t n) {
        if (body.size() + n > kMaxBodyBytes) {
          over = true;
          return false;
        }
        body.append(data, n);
        return true;
      });
      if (!whole) out.set_header("Connection", "close");  // the rest of the body is unread
      // A Content-Length over the limit: httplib skips the body and sets 413 itself.
      if (over || (!whole && out.status == 413))
        throw RequestTooLarge(
            "request", "body_bytes", kMaxBodyBytes,
            "the request body is larger than the limit of " + std::to_string(kMaxBodyBytes) + " bytes");
      if (!whole) throw HttpError(400, "the request body could not be read to its end");
      httplib::Request with = r;
      with.body = std::move(body);
      f(with, out);
    };
    answer(with_body, req, res);
  };
}

// The Host header's name: "name", "name:port" or "[v6]:port" -> "name" / "v6", lower case.
inline std::string host_name(const std::string& host) {
  std::string h = host;
  if (!h.empty() && h[0] == '[') {
    const size_t close = h.find(']');
    h = close == std::string::npos ? h.substr(1) : h.substr(1, close - 1);
  } else if (const size_t colon = h.find(':');
             colon != std::string::npos && h.find(':', colon + 1) == std::string::npos) {
    h = h.substr(0, colon);
  }
  for (char& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return h;
}

}  // namespace s2m::app
