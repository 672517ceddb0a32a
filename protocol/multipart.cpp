#include "multipart.h"

#include <algorithm>
#include <cctype>

#include "problem.h"

namespace showroom::protocol {


namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
// The value of `key=` in a header like `form-data; name="a"; filename="b.png"`.
std::string param(const std::string& header, const std::string& key) {
  std::string lh = lower(header);
  size_t pos = 0;
  while ((pos = lh.find(key + "=", pos)) != std::string::npos) {
    if (pos > 0 && lh[pos - 1] != ' ' && lh[pos - 1] != ';') {
      pos += key.size();
      continue;
    }
    size_t v = pos + key.size() + 1;
    if (v < header.size() && header[v] == '"') {
      size_t end = header.find('"', v + 1);
      if (end == std::string::npos) throw bad_request("multipart header has an unterminated quoted " + key);
      return header.substr(v + 1, end - v - 1);
    }
    size_t end = header.find(';', v);
    std::string out = header.substr(v, end == std::string::npos ? std::string::npos : end - v);
    while (!out.empty() && std::isspace((unsigned char)out.back())) out.pop_back();
    return out;
  }
  return {};
}
}  // namespace

scene::Bundle parse_multipart(const std::string& content_type, const std::string& body) {
  std::string boundary = param(content_type, "boundary");
  if (boundary.empty() || boundary.size() > 200) throw bad_request("multipart/form-data needs a boundary parameter");
  std::string delim = "--" + boundary;
  scene::Bundle bundle;
  size_t pos = body.find(delim);
  if (pos == std::string::npos) throw bad_request("multipart body does not contain its boundary");
  for (;;) {
    pos += delim.size();
    if (body.compare(pos, 2, "--") == 0) break;  // the closing delimiter
    if (body.compare(pos, 2, "\r\n") != 0) throw bad_request("multipart boundary is not followed by CRLF");
    pos += 2;
    size_t headers_end = body.find("\r\n\r\n", pos);
    if (headers_end == std::string::npos) throw bad_request("multipart part has no end of headers");
    std::string headers = body.substr(pos, headers_end - pos);
    size_t data = headers_end + 4;
    size_t next = body.find("\r\n" + delim, data);
    if (next == std::string::npos) throw bad_request("multipart part is not terminated by the boundary");
    std::string disposition;
    size_t h = 0;
    while (h < headers.size()) {
      size_t e = headers.find("\r\n", h);
      std::string line = headers.substr(h, e == std::string::npos ? std::string::npos : e - h);
      if (lower(line).rfind("content-disposition:", 0) == 0) disposition = line.substr(20);
      if (e == std::string::npos) break;
      h = e + 2;
    }
    std::string name = param(disposition, "filename");
    if (name.empty()) name = param(disposition, "name");
    if (name.empty()) throw bad_request("multipart part has no filename or name");
    try {
      bundle.add(name, std::vector<uint8_t>(body.begin() + long(data), body.begin() + long(next)));
    } catch (const RenderError& e) {  // a name that escapes the bundle
      throw to_problem(e);
    }
    pos = next + 2;
  }
  if (bundle.files.empty()) throw bad_request("multipart body holds no files");
  return bundle;
}

}  // namespace showroom::protocol
