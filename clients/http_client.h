#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace showroom::client {

struct HttpResponse {
  int status = 0;
  std::multimap<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// One blocking HTTP/1.1 request over a fresh connection (Boost.Beast). Throws on network errors.
// `headers`: more request headers (Authorization, Origin, ...).
HttpResponse http_request(const std::string& host, uint16_t port, const std::string& method, const std::string& target,
                          const std::string& body, const std::string& content_type, int timeout_seconds = 120,
                          const std::map<std::string, std::string>& headers = {});

// "?k=v&..." for a request target, each value percent-encoded (RFC 3986: unreserved characters,
// and ',' and ':' that option values use, stay as they are); "" for no parameters.
std::string query_string(const std::map<std::string, std::string>& query);

// Files as a multipart/form-data body, each part named by its key (a .gltf and the files it
// names, as POST /v1/scenes reads them), with a boundary that no file contains.
struct MultipartBody {
  std::string content_type, body;
};
MultipartBody multipart_body(const std::map<std::string, std::vector<uint8_t>>& files);

}  // namespace showroom::client
