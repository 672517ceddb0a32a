// showroom-render: one scene file in, one image out, through a running showroomd.
//   showroom-render car.glb -o car.png --width 800 --height 600 --variant red
//   showroom-render --scene ID --output depth,normal -o aovs.exr
// Every render parameter of /v1/render is a flag of the same name; they are checked here with
// the server's own parser before anything is sent. Timings (Server-Timing) go to stderr.
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "http_client.h"
#include "options.h"
#include "problem.h"
#include "render_params.h"

using namespace showroom;

static void usage() {
  std::printf("usage: showroom-render [SCENE.glb|.gltf|.zip] [-o OUT] [--host 127.0.0.1] [--port 8080] [--token TOKEN]\n%s",
              protocol::options_usage().c_str());
  std::puts(
      "  Every /v1/render parameter is a flag of the same name; showroom-render --help-options says what each does.\n"
      "  Without a scene file or --scene, the daemon's default scene is rendered.\n"
      "  -o defaults to render.<format>; --explain prints the frame graph as JSON instead.");
}

static void help_options() {
  for (auto& o : protocol::render_options())
    if (!o.stream_only)
      std::printf("  --%-9s %s%s%s\n", o.name.c_str(), o.help.c_str(), o.default_text.empty() ? "" : " (default ",
                o.default_text.empty() ? "" : (o.default_text + ")").c_str());
}

int main(int argc, char** argv) {
  std::map<std::string, std::string> query;
  std::string host = "127.0.0.1", file, out, token;
  uint16_t port = 8080;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "showroom-render: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    const protocol::OptionSpec* option = a.rfind("--", 0) == 0 ? protocol::find_option(a.substr(2)) : nullptr;
    if (a == "-h" || a == "--help") return usage(), 0;
    if (a == "--help-options") return help_options(), 0;
    if (a == "-o" || a == "--out") out = value();
    else if (a == "--host") host = value();
    else if (a == "--port") port = uint16_t(std::atoi(value().c_str()));
    else if (a == "--token") token = value();
    else if (option && option->kind == protocol::OptionSpec::Kind::flag) query[option->name] = "1";
    else if (option) query[option->name] = value();
    else if (a.rfind("-", 0) == 0) {
      std::fprintf(stderr, "showroom-render: unknown option %s\n", a.c_str());
      usage();
      return 2;
    } else if (file.empty()) file = a;
    else {
      std::fprintf(stderr, "showroom-render: one scene file at a time (got %s and %s)\n", file.c_str(), a.c_str());
      return 2;
    }
  }
  protocol::RenderParams p;
  try {
    p = protocol::RenderParams::from_query(query, protocol::Limits{});
  } catch (const protocol::Problem& e) {
    std::fprintf(stderr, "showroom-render: %s\n", e.what());
    return 2;
  }
  if (!file.empty() && !p.scene.empty()) {
    std::fprintf(stderr, "showroom-render: give a scene file or --scene, not both\n");
    return 2;
  }
  std::string body, type;
  if (!file.empty()) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "showroom-render: cannot read %s\n", file.c_str());
      return 1;
    }
    body.assign(std::istreambuf_iterator<char>(in), {});
    auto ends = [&](const char* s) { return file.size() >= std::strlen(s) && file.compare(file.size() - std::strlen(s), std::string::npos, s) == 0; };
    type = ends(".glb") ? "model/gltf-binary" : ends(".zip") ? "application/zip" : "model/gltf+json";
  }
  std::string target = "/v1/render" + client::query_string(query);
  client::HttpResponse r;
  try {
    std::map<std::string, std::string> headers;
    if (!token.empty()) headers["Authorization"] = "Bearer " + token;
    r = client::http_request(host, port, body.empty() ? "GET" : "POST", target, body, type, 120, headers);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "showroom-render: cannot reach showroomd at %s:%u: %s\n", host.c_str(), unsigned(port), e.what());
    return 1;
  }
  if (r.status != 200) {
    std::fprintf(stderr, "showroom-render: HTTP %d: %s\n", r.status, r.body.c_str());
    return 1;
  }
  for (auto& [k, v] : r.headers)
    if (k == "warning") std::fprintf(stderr, "warning: %s\n", v.c_str());
  if (p.explain) {
    std::fwrite(r.body.data(), 1, r.body.size(), stdout);
    return 0;
  }
  if (out.empty()) out = std::string("render.") + protocol::to_string(p.format);
  std::ofstream(out, std::ios::binary).write(r.body.data(), std::streamsize(r.body.size()));
  std::fprintf(stderr, "wrote %s (%zu bytes)\n  passes: %s\n  stages: %s\n", out.c_str(), r.body.size(),
               r.header("server-timing").c_str(), r.header("x-showroom-stages").c_str());
  return 0;
}
