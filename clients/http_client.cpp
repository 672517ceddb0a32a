#include "http_client.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace showroom::client {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

HttpResponse http_request(const std::string& host, uint16_t port, const std::string& method, const std::string& target,
                          const std::string& body, const std::string& content_type, int timeout_seconds,
                          const std::map<std::string, std::string>& headers) {
  net::io_context ioc;
  net::ip::tcp::resolver resolver(ioc);
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(timeout_seconds));
  stream.connect(resolver.resolve(host, std::to_string(port)));
  http::request<http::string_body> req{http::string_to_verb(method), target, 11};
  req.set(http::field::host, host);
  req.set(http::field::user_agent, "showroom-client");
  if (!content_type.empty()) req.set(http::field::content_type, content_type);
  for (auto& [name, value] : headers) req.set(name, value);
  req.body() = body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(1ull << 32);
  if (req.method() == http::verb::head) parser.skip(true);  // the answer to HEAD has no body
  http::read(stream, buffer, parser);
  auto& res = parser.get();
  HttpResponse out;
  out.status = int(res.result_int());
  for (auto& f : res) {
    std::string name(f.name_string());
    std::transform(name.begin(), name.end(), name.begin(), ::tolower);
    out.headers.emplace(name, std::string(f.value()));
  }
  out.body = std::move(res.body());
  beast::error_code ec;
  stream.socket().shutdown(net::ip::tcp::socket::shutdown_both, ec);
  return out;
}

std::string query_string(const std::map<std::string, std::string>& query) {
  std::string out;
  for (auto& [k, v] : query) {
    out += (out.empty() ? "?" : "&") + k + "=";
    for (unsigned char c : v) {
      if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == ',' || c == ':') {
        out += char(c);
      } else {
        char b[4];
        std::snprintf(b, sizeof b, "%%%02X", c);
        out += b;
      }
    }
  }
  return out;
}

MultipartBody multipart_body(const std::map<std::string, std::vector<uint8_t>>& files) {
  std::string boundary;
  for (uint32_t n = 0;; ++n) {
    boundary = "showroom-" + std::to_string(0x9e3779b9u * (n + 1));
    bool found = false;
    for (auto& [key, data] : files)
      found = found || std::search(data.begin(), data.end(), boundary.begin(), boundary.end()) != data.end();
    if (!found) break;
  }
  MultipartBody out{"multipart/form-data; boundary=" + boundary, ""};
  for (auto& [key, data] : files) {
    out.body += "--" + boundary + "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"" + key +
                "\"\r\nContent-Type: application/octet-stream\r\n\r\n";
    out.body.append(data.begin(), data.end());
    out.body += "\r\n";
  }
  out.body += "--" + boundary + "--\r\n";
  return out;
}

}  // namespace showroom::client
