// Renders the embedded default scene on the current device and prints per-pass GPU ms (median
// of N frames), then end-to-end HTTP request ms against an in-process daemon, cold and warm.
//   bin/showroom-bench [--width 1024] [--height 768] [--frames 12] [--out frame.png] [--device NAME]
//                      [--scene FILE.gltf] (a .gltf with its buffers inline, or a .glb)
//                      [--only refinement] (the stream refinement section alone)
//                      [--only encode] (the image encoders on one colour frame alone)
//                      [--only startup] (Renderer construction and the first frames, each in a
//                      fresh Renderer, medians of --frames)
//                      [--only orbit] [--scene FILE] (issue 40: a stream orbiting the scene at
//                      512x512 balanced, with the shadow maps kept against drawn every frame)
//                      [--only models] [--models DIR] (the bare frame of issue 15's three glTF sample
//                      models, from Debian's assimp-testmodels: DIR defaults to its glTF2 folder)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "http_client.h"
#include "image_encode.h"
#include "render_params.h"
#include "reference/ao_reference.h"
#include "renderer.h"
#include "traced_pick.h"
#include "environment/environment.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include "server.h"
#include "ws_client.h"

#include <thread>

using namespace showroom;
using Clock = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

static double ms_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// libpng through OpenImageIO, the PNG writer before libdeflate: the baseline the encoders are
// compared with.
static std::vector<uint8_t> png_through_oiio(const RenderResult& r) {
  std::vector<unsigned char> out;
  OIIO::Filesystem::IOVecOutput writer(out);
  auto o = OIIO::ImageOutput::create("frame.png");
  OIIO::ImageSpec spec(int(r.width), int(r.height), 4, OIIO::TypeDesc::UINT8);
  if (!o || !o->set_ioproxy(&writer) || !o->open("frame.png", spec) || !o->write_image(OIIO::TypeDesc::UINT8, r.rgba8.data()) ||
      !o->close())
    throw std::runtime_error("OpenImageIO could not write the PNG");
  return std::vector<uint8_t>(out.begin(), out.end());
}

// Each display encoder on one colour frame: median ms of `runs` and the bytes it makes.
static void bench_encoders(const RenderResult& r, int runs) {
  std::printf("encoders on the %ux%u colour frame (median of %d; one thread)\n", r.width, r.height, runs);
  auto time = [&](const char* name, auto&& encode) {
    std::vector<double> ms;
    size_t bytes = 0;
    for (int i = 0; i < runs; ++i) {
      auto t = Clock::now();
      bytes = encode().size();
      ms.push_back(ms_between(t, Clock::now()));
    }
    std::printf("  %-34s %8.2f ms %9zu bytes\n", name, median(ms), bytes);
  };
  const uint8_t* px = r.rgba8.data();
  time("png libpng (OpenImageIO, before)", [&] { return png_through_oiio(r); });
  for (int level : {1, 4, 6, 9}) {
    std::string name = "png libdeflate level " + std::to_string(level) + (level == 4 ? " (used)" : "");
    time(name.c_str(), [&] { return encode_png(px, r.width, r.height, level); });
  }
  time("jpeg libjpeg-turbo q90 4:2:0 (used)", [&] { return encode_jpeg(px, r.width, r.height, 90); });
  time("webp lossy q85 method 0 (used)", [&] { return encode_webp(px, r.width, r.height, 85, false); });
  time("webp lossless", [&] { return encode_webp(px, r.width, r.height, 85, true); });
}

// Progressive refinement in a stream: session R rests on the default scene at `width`x`height`
// (JPEG, refine=64) and is refined; session M (512x512 JPEG, refine=1) sends camera messages and
// waits for each frame, first alone, then while R refines. Prints R's ms per sample, its time to
// 4, 16 and 64 samples, and M's message-to-frame times in both cases.
static void bench_refinement(uint16_t port, int width, int height) {
  auto orbit = [](int s) {
    return nlohmann::json{{"seq", s}, {"camera", {{"orbit", {{"yaw", 25.0 + s * 3.0}, {"pitch", 15}, {"distance", 7}}}}}};
  };
  client::WsClient m(port, "/v1/stream?scene=default&width=512&height=512&format=jpeg&refine=1", 600000);
  m.read_frame();
  int seq = 0;
  auto change = [&] {
    auto t = Clock::now();
    m.send(orbit(++seq));
    while (m.read_frame().first["seq"] != seq) {
    }
    return ms_between(t, Clock::now());
  };
  std::vector<double> alone, beside;
  for (int i = 0; i < 6; ++i) alone.push_back(change());
  std::string size = "&width=" + std::to_string(width) + "&height=" + std::to_string(height);
  auto t0 = Clock::now();
  client::WsClient r(port, "/v1/stream?scene=default&format=jpeg&refine=64" + size, 600000);
  std::map<int, double> at;  // samples -> ms since R opened
  std::map<int, double> render_ms;
  std::thread reader([&] {
    for (;;) {
      auto h = r.read_frame().first;
      int n = h["samples"];
      at[n] = ms_between(t0, Clock::now());
      render_ms[n] = h["render_ms"];
      if (n >= 64) return;
    }
  });
  // M's changes while R refines: spaced out, so that each finds R in the middle of a sample.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  for (int i = 0; i < 6; ++i) {
    beside.push_back(change());
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
  }
  reader.join();
  std::sort(alone.begin(), alone.end());
  std::sort(beside.begin(), beside.end());
  std::printf("stream refinement: R %dx%d jpeg refined to 64 samples, M 512x512 jpeg sending camera messages\n", width, height);
  std::printf("  R: first frame %8.1f ms after opening; 4 samples at %.1f ms, 16 at %.1f ms, 64 at %.1f ms\n", at[1], at[4], at[16],
              at[64]);
  std::printf("  R: %.1f ms a sample (render_ms of the 64-sample frame / 64; the first frame's render %.1f ms)\n",
              render_ms[64] / 64, render_ms[1]);
  std::printf("  M: camera message -> its frame, alone         %8.1f ms median, %.1f max (of %zu)\n", median(alone), alone.back(),
              alone.size());
  std::printf("  M: camera message -> its frame, R refining    %8.1f ms median, %.1f max (of %zu)\n", median(beside), beside.back(),
              beside.size());
  m.close();
  r.close();
}

// A .glb as it is, or a .gltf with every file of its folder (the files its uris name), as the
// bytes POST /v1/scenes takes and the scene they import to.
struct ModelFile {
  scene::Scene scene;
  std::string content_type, body;
};
static ModelFile load_model(const std::filesystem::path& path) {
  auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  if (path.extension() == ".glb") {
    std::vector<uint8_t> bytes = read(path);
    return {scene::import_gltf(bytes, scene::Bundle{}, RenderLimits{}), "model/gltf-binary", std::string(bytes.begin(), bytes.end())};
  }
  scene::Bundle bundle;
  for (auto& e : std::filesystem::directory_iterator(path.parent_path()))
    if (e.is_regular_file()) bundle.add(e.path().filename().string(), read(e.path()));
  client::MultipartBody body = client::multipart_body(bundle.files);
  return {scene::import_bundle(bundle, RenderLimits{}), std::move(body.content_type), std::move(body.body)};
}

// An in-process daemon on a free port, without a log line per request (the figures, not the log).
static server::ServerOptions bench_server(const vk::ContextOptions& opts) {
  server::ServerOptions so;
  so.port = 0;
  so.log_requests = false;
  so.renderer = opts;
  return so;
}

// Stores a model in the daemon on `port`: its id, or empty (said on stderr) when refused.
static std::string store_model(uint16_t port, const ModelFile& model, const std::string& name) {
  auto up = client::http_request("127.0.0.1", port, "POST", "/v1/scenes", model.body, model.content_type);
  if (up.status != 201 && up.status != 200) {
    std::fprintf(stderr, "upload of %s failed: %d %s\n", name.c_str(), up.status, up.body.c_str());
    return "";
  }
  return nlohmann::json::parse(up.body)["id"];
}

// The bare frame (quality=off, colour as PNG) of each model, side by side: the GPU per pass and
// in sum, the encode, and the warm HTTP request to the in-process daemon with the scene stored.
// What a process pays before its first picture: Renderer construction, then the first frame of
// the default scene (256x256, quality=balanced, then reference) and a second one, each in a fresh
// Renderer.
static int bench_startup(const vk::ContextOptions& opts, int runs) {
  std::vector<double> construct, first, second, reference;
  const scene::Scene scene = scene::default_scene();
  for (int k = 0; k < runs; ++k) {
    auto t0 = Clock::now();
    Renderer renderer(opts);
    auto t1 = Clock::now();
    auto gpu = renderer.upload(scene);
    protocol::RenderParams params;
    params.width = params.height = 256;
    auto t2 = Clock::now();
    renderer.render(*gpu, params.frame_settings());
    auto t3 = Clock::now();
    renderer.render(*gpu, params.frame_settings());
    auto t4 = Clock::now();
    params.quality = Quality::high;
    renderer.render(*gpu, params.frame_settings());
    auto t5 = Clock::now();
    construct.push_back(ms_between(t0, t1));
    first.push_back(ms_between(t2, t3));
    second.push_back(ms_between(t3, t4));
    reference.push_back(ms_between(t4, t5));
  }
  std::printf("startup (medians of %d): Renderer() %.1f ms, first balanced 256x256 frame %.1f ms, second %.1f ms, "
              "then first high %.1f ms\n",
              runs, median(construct), median(first), median(second), median(reference));
  return 0;
}

// Issue 40's orbit: a stream at 512x512 `balanced` whose camera keeps moving (each message one
// step of yaw, one change ahead of its frames), with shadow_cache=1 (the maps fitted to the scene,
// drawn once) and shadow_cache=0 (fitted to each view, drawn every frame), in turn, twice.
static int bench_orbit(const std::string& scene_file, const vk::ContextOptions& opts) {
  server::Server srv(bench_server(opts));
  srv.start();
  std::string id = "default";
  double distance = 3.0 * scene::default_scene().bounds.radius();  // the bounds' sphere in a 40 degree view
  if (!scene_file.empty()) {
    ModelFile model = load_model(scene_file);
    distance = 3.0 * model.scene.bounds.radius();
    if ((id = store_model(srv.port(), model, scene_file)).empty()) return 1;
  }
  const double seconds = 8.0;
  std::printf("orbit of %s, 512x512 jpeg, quality=balanced, %.0f s per run\n", scene_file.empty() ? "the default scene" : scene_file.c_str(), seconds);
  for (int run = 0; run < 4; ++run) {
    const int cache = run % 2 ? 0 : 1;
    client::WsClient c(srv.port(), "/v1/stream?scene=" + id + "&width=512&height=512&format=jpeg&refine=1&quality=balanced&shadow_cache=" +
                                       std::to_string(cache), 600000);
    c.read_frame();
    int seq = 0, seen = 0, frames = 0;
    auto orbit = [&](int s) { return nlohmann::json{{"seq", s}, {"camera", {{"orbit", {{"yaw", s * 3.0}, {"pitch", 20}, {"distance", distance}}}}}}; };
    c.send(orbit(++seq));
    auto start = Clock::now();
    std::vector<double> gaps;
    auto last = start;
    while (std::chrono::duration<double>(Clock::now() - start).count() < seconds) {
      c.send(orbit(++seq));
      seen = c.read_frame().first["seq"];
      auto now = Clock::now();
      gaps.push_back(ms_between(last, now));
      last = now;
      frames++;
    }
    while (seen != seq) seen = c.read_frame().first["seq"];
    std::printf("  shadow_cache=%d: %6.2f frames/s (median frame %.1f ms)\n", cache, frames / seconds, median(gaps));
    c.close();
  }
  srv.stop();
  return 0;
}

static int bench_models(const std::string& dir, const vk::ContextOptions& opts, int width, int height, int frames) {
  const char* models[] = {"BoxTextured-glTF-Binary/BoxTextured.glb", "2CylinderEngine-glTF-Binary/2CylinderEngine.glb",
                          "ClearCoat-glTF/ClearCoatTest.gltf"};
  std::vector<std::pair<std::string, ModelFile>> found;
  for (const char* m : models)
    if (std::filesystem::exists(std::filesystem::path(dir) / m)) found.emplace_back(m, load_model(std::filesystem::path(dir) / m));
  if (found.empty()) {
    std::printf("models: none of the three under %s (Debian's assimp-testmodels installs them there)\n", dir.c_str());
    return 0;
  }
  server::Server srv(bench_server(opts));
  srv.start();
  std::printf("bare frame (quality=off) at %dx%d, colour as PNG; medians of %d (after one not counted)\n", width, height, frames);
  std::printf("%-18s %9s %9s %9s %9s %9s  %s\n", "model", "triangles", "GPU sum", "encode", "HTTP", "HTTP-GPU", "passes (GPU ms)");
  for (auto& [name, model] : found) {
    std::vector<double> sums, encodes, requests;
    std::map<std::string, std::vector<double>> per_pass;
    std::vector<std::string> order;
    {
      Renderer renderer(opts);
      auto gpu = renderer.upload(model.scene);
      protocol::RenderParams params;
      params.width = width;
      params.height = height;
      FrameSettings fs = params.frame_settings();
      fs.quality = Quality::off;
      for (int f = 0; f < frames + 1; ++f) {
        RenderResult r = renderer.render(*gpu, fs);
        auto t = Clock::now();
        encode_image(r);
        if (f == 0) continue;
        encodes.push_back(ms_between(t, Clock::now()));
        double sum = 0;
        for (auto& p : r.passes) {
          if (!per_pass.count(p.name)) order.push_back(p.name);
          per_pass[p.name].push_back(p.gpu_ms);
          sum += p.gpu_ms;
        }
        sums.push_back(sum);
      }
    }
    std::string id = store_model(srv.port(), model, name);
    if (id.empty()) return 1;
    std::string target = "/v1/render" + client::query_string({{"scene", id}, {"quality", "off"}, {"width", std::to_string(width)},
                                                              {"height", std::to_string(height)}});
    for (int i = 0; i < frames + 1; ++i) {
      auto t = Clock::now();
      auto r = client::http_request("127.0.0.1", srv.port(), "GET", target, "", "");
      if (r.status != 200) {
        std::fprintf(stderr, "render of %s failed: %d %s\n", name.c_str(), r.status, r.body.c_str());
        return 1;
      }
      if (i) requests.push_back(ms_between(t, Clock::now()));
    }
    std::string passes;
    for (auto& p : order) {
      char b[64];
      std::snprintf(b, sizeof b, "%s%s %.1f", passes.empty() ? "" : ", ", p.c_str(), median(per_pass[p]));
      passes += b;
    }
    std::string label = std::filesystem::path(name).stem().string();
    std::printf("%-18s %9zu %9.2f %9.2f %9.2f %9.2f  %s\n", label.c_str(), size_t(model.scene.triangle_count()), median(sums),
                median(encodes), median(requests), median(requests) - median(sums), passes.c_str());
  }
  srv.stop();
  return 0;
}

int main(int argc, char** argv) {
  int width = 1024, height = 768, frames = 12;
  std::string out, device, scene_file;
  bool refinement_only = false, encode_only = false, models_only = false, startup_only = false, orbit_only = false;
  std::string models_dir = "/usr/share/assimp/models/glTF2";
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--width") width = std::atoi(argv[i + 1]);
    else if (a == "--height") height = std::atoi(argv[i + 1]);
    else if (a == "--frames") frames = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--out") out = argv[i + 1];
    else if (a == "--device") device = argv[i + 1];
    else if (a == "--scene") scene_file = argv[i + 1];
    else if (a == "--only" && std::string(argv[i + 1]) == "refinement") refinement_only = true;
    else if (a == "--only" && std::string(argv[i + 1]) == "encode") encode_only = true;
    else if (a == "--only" && std::string(argv[i + 1]) == "models") models_only = true;
    else if (a == "--only" && std::string(argv[i + 1]) == "startup") startup_only = true;
    else if (a == "--only" && std::string(argv[i + 1]) == "orbit") orbit_only = true;
    else if (a == "--models") models_dir = argv[i + 1];
  }
  if (refinement_only) {  // the stream refinement alone: no other section
    server::ServerOptions so;
    so.port = 0;
    so.log_requests = false;  // the figures, not a line per request
    so.renderer.device_name = device;
    server::Server srv(so);
    srv.start();
    bench_refinement(srv.port(), width, height);
    srv.stop();
    return 0;
  }
  vk::ContextOptions opts;
  opts.device_name = device;
  if (models_only) return bench_models(models_dir, opts, width, height, frames);
  if (startup_only) return bench_startup(opts, frames);
  if (orbit_only) return bench_orbit(scene_file, opts);
  Renderer renderer(opts);
  std::printf("device: %s (%s)\n", renderer.context().device_name().c_str(), renderer.context().device_type().c_str());
  scene::Scene scene;
  if (scene_file.empty()) {
    scene = scene::default_scene();
  } else {
    std::ifstream in(scene_file, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    scene = scene::import_gltf(std::string_view(bytes), scene::Bundle{}, RenderLimits{});
  }
  auto gpu = renderer.upload(scene);
  std::printf("%s %dx%d, %d frames per case, %zu triangles\n", scene_file.empty() ? "default scene" : scene_file.c_str(), width,
              height, frames, size_t(scene.triangle_count()));
  if (encode_only) {
    protocol::RenderParams params;
    params.width = width;
    params.height = height;
    bench_encoders(renderer.render(*gpu, params.frame_settings()), 15);
    return 0;
  }

  // An environment's cost: a 2048x1024 Radiance HDR (the studio, generated at that size) decoded
  // from memory, then uploaded and prefiltered, three times each.
  {
    environment::EnvironmentImage img = environment::studio(2048);
    std::vector<unsigned char> file;
    OIIO::Filesystem::IOVecOutput writer(file);
    OIIO::ImageSpec spec(int(img.width), int(img.height), 3, OIIO::TypeDesc::FLOAT);
    auto o = OIIO::ImageOutput::create("env.hdr");
    o->set_ioproxy(&writer);
    o->open("env.hdr", spec);
    o->write_image(OIIO::TypeDesc::FLOAT, img.rgb.data());
    o->close();
    std::vector<double> decode, prefilter;
    for (int k = 0; k < 3; ++k) {
      auto t = Clock::now();
      environment::EnvironmentImage d = environment::decode(file);
      decode.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
      prefilter.push_back(renderer.add_environment("bench", d).prefilter_ms());
    }
    std::printf("environment 2048x1024 (%.1f MiB .hdr): decode %.1f ms, upload and prefilter %.1f ms (medians of 3)\n",
                file.size() / 1048576.0, median(decode), median(prefilter));
  }

  // What each kind of request costs: colour, depth alone, and every output at once.
  using protocol::Output;
  struct Case {
    const char* name;
    protocol::ImageFormat format;
    std::vector<Output> outputs;
  };
  std::vector<Case> cases = {
      {"color (png)", protocol::ImageFormat::png, {Output::color}},
      {"depth alone (exr)", protocol::ImageFormat::exr, {Output::depth}},
      {"all 13 outputs (exr)", protocol::ImageFormat::exr,
       {Output::color, Output::depth, Output::position, Output::normal, Output::albedo, Output::emission,
        Output::roughness, Output::metallic, Output::diffuse, Output::specular, Output::material_id, Output::node_id,
        output_named("ao")}},
  };
  RenderResult last;
  for (auto& c : cases) {
    protocol::RenderParams params;
    params.width = width;
    params.height = height;
    params.format = c.format;
    params.outputs = c.outputs;
    std::map<std::string, std::vector<double>> per_pass;
    std::vector<std::string> order;
    std::vector<double> wall, compile, encode, submit, convert;
    RenderResult r;
    for (int f = 0; f < frames + 1; ++f) {  // the first frame allocates the heap: not counted
      r = renderer.render(*gpu, params.frame_settings());
      auto t = Clock::now();
      auto bytes = encode_image(r);
      if (f == 0) continue;
      encode.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
      wall.push_back(r.wall_ms);
      compile.push_back(r.compile_ms);
      submit.push_back(r.submit_ms);
      convert.push_back(r.convert_ms);
      for (auto& p : r.passes) {
        if (!per_pass.count(p.name)) order.push_back(p.name);
        per_pass[p.name].push_back(p.gpu_ms);
      }
    }
    std::printf("%s\n", c.name);
    double total = 0;
    for (auto& name : order) {
      double m = median(per_pass[name]);
      total += m;
      std::printf("  pass %-14s %8.2f ms (median GPU)\n", name.c_str(), m);
    }
    std::printf("  sum of passes  %8.2f ms\n", total);
    std::printf("  render() wall  %8.2f ms (median, graph build to readback conversion)\n", median(wall));
    std::printf("    submit+wait  %8.2f ms (passes and readback copies)\n", median(submit));
    std::printf("    convert      %8.2f ms (readback to float layers)\n", median(convert));
    std::printf("  graph compile  %8.3f ms (median: declare, cull, lifetimes, memory plan)\n", median(compile));
    std::printf("  encode         %8.2f ms (median)\n", median(encode));
    std::printf("  transient heap %8.1f MiB (aliased; %.1f MiB without aliasing)\n", r.transient_bytes / 1048576.0,
                r.unaliased_bytes / 1048576.0);
    if (c.format == protocol::ImageFormat::png) last = r;
  }
  bench_encoders(last, 15);
  // Picks at 512x512: by render (Renderer::pick, the GPU path) and by ray (trace_pick, the
  // daemon's), over the same pixels; the first traced pick builds the BVH.
  {
    protocol::RenderParams params;
    params.width = params.height = 512;
    FrameSettings fs = params.frame_settings();
    std::vector<double> by_render, by_ray;
    auto t = Clock::now();
    trace_pick(*gpu, fs, 256, 300);
    double first = ms_between(t, Clock::now());
    for (int i = 0; i < 20; ++i) {
      uint32_t x = 100 + i * 15, y = 300;
      t = Clock::now();
      renderer.pick(*gpu, fs, x, y);
      by_render.push_back(ms_between(t, Clock::now()));
      t = Clock::now();
      trace_pick(*gpu, fs, x, y);
      by_ray.push_back(ms_between(t, Clock::now()));
    }
    std::printf("pick at 512x512 (median of 20)\n");
    std::printf("  by render (ids pass + depth)      %8.3f ms\n", median(by_render));
    std::printf("  by ray (Embree)                   %8.3f ms (the first, with the BVH build: %.1f ms)\n", median(by_ray), first);
  }
  // What each effect's rungs cost on the colour frame: the effect's own passes and the whole
  // frame, against the bare frame (quality=off). Rungs and names come from the registry.
  {
    auto frame_ms = [&](const FrameSettings& fs, const std::string& effect, double* effect_ms) {
      std::vector<double> sums, own;
      for (int f = 0; f < frames + 1; ++f) {
        RenderResult r = renderer.render(*gpu, fs);
        if (f == 0) continue;
        double sum = 0;
        for (auto& p : r.passes) sum += p.gpu_ms;
        sums.push_back(sum);
        own.push_back(effect.empty() ? 0.0 : effects::effect_gpu_ms(r.passes, renderer.effect_info(effect)));
      }
      if (effect_ms) *effect_ms = median(own);
      return median(sums);
    };
    protocol::RenderParams params;
    params.width = width;
    params.height = height;
    FrameSettings bare = params.frame_settings();
    bare.quality = Quality::off;
    double bare_ms = frame_ms(bare, "", nullptr);
    std::printf("effects on the colour frame (median GPU ms of %d frames)\n", frames);
    std::printf("  bare frame (quality=off)      %8.2f ms\n", bare_ms);
    for (int q = int(Quality::draft); q < int(Quality::reference); ++q) {  // reference: timed below
      FrameSettings fs = params.frame_settings();
      fs.quality = Quality(q);
      double ms = frame_ms(fs, "", nullptr);
      std::printf("  quality=%-10s            %8.2f ms (%+.0f%%)\n", to_string(Quality(q)), ms, 100.0 * (ms / bare_ms - 1.0));
    }
    for (auto& e : renderer.effects_catalog()) {
      for (auto& rung : e["rungs"]) {
        if (rung["name"] == "reference") continue;  // timed below, once
        FrameSettings fs = bare;
        fs.effects[e["name"]].rung = rung["name"];
        double own = 0, ms = frame_ms(fs, e["name"].get<std::string>(), &own);
        std::string label = e["name"].get<std::string>() + ":" + rung["name"].get<std::string>();
        std::printf("  %-18s own passes %8.2f ms, frame %8.2f ms (%+.0f%%)\n", label.c_str(), own, ms, 100.0 * (ms / bare_ms - 1.0));
      }
    }
  }
  // The ray-traced AO reference (Embree): the BVH build for the scene, and tracing the frame's
  // own G-buffer positions and normals (from the position and normal outputs).
  {
    auto t = Clock::now();
    reference::RayScene rays(scene);
    double wall_build = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
    FrameSettings fs;
    fs.width = uint32_t(width);
    fs.height = uint32_t(height);
    fs.outputs = {Output::position, Output::normal, Output::depth};
    fs.color = ColorEncoding::linear_hdr;
    fs.format = ImageFormat::exr;
    RenderResult g = renderer.render(*gpu, fs);
    const auto &pos = g.layers.at(0).data, &nrm = g.layers.at(1).data, &dep = g.layers.at(2).data;
    std::vector<reference::AoSample> samples;
    for (size_t i = 0; i < dep.size(); ++i)
      if (dep[i] > 0.0f) samples.push_back({{pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]}, {nrm[i * 3], nrm[i * 3 + 1], nrm[i * 3 + 2]}});
    glm::vec3 extent = scene.bounds.max - scene.bounds.min;
    for (uint32_t n : {16u, 256u}) {
      t = Clock::now();
      auto ao = reference::trace_ao(rays, samples, {0.1f * glm::length(extent), n, 1});
      double ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
      std::printf("ao reference (Embree, %u rays per pixel, %zu pixels with geometry)  %10.1f ms\n", n, samples.size(), ms);
    }
    std::printf("ao reference BVH build (%llu triangles)  %8.2f ms\n", (unsigned long long)rays.triangles(), wall_build);
  }
  if (!out.empty()) {
    auto png = encode_image(last);
    std::ofstream(out, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
    std::printf("wrote %s\n", out.c_str());
  }
  gpu.reset();

  // End to end over HTTP: a daemon in this process on a free loopback port.
  server::ServerOptions so;
  so.port = 0;
  so.log_requests = false;
  so.renderer = opts;
  auto t0 = Clock::now();
  server::Server srv(so);
  srv.start();
  double start_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  std::string target = "/v1/render?width=" + std::to_string(width) + "&height=" + std::to_string(height);
  std::vector<double> req;
  for (int i = 0; i < std::max(frames, 10) + 1; ++i) {
    auto t = Clock::now();
    auto r = client::http_request("127.0.0.1", srv.port(), "GET", target, "", "");
    req.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
    if (r.status != 200) {
      std::fprintf(stderr, "request failed: %d %s\n", r.status, r.body.c_str());
      return 1;
    }
  }
  std::printf("HTTP GET %s\n", target.c_str());
  std::printf("  daemon start (device + pipelines) %8.2f ms\n", start_ms);
  std::printf("  first request (cold)              %8.2f ms\n", req[0]);
  std::printf("  later requests (warm, median)     %8.2f ms\n", median(std::vector<double>(req.begin() + 1, req.end())));

  // Streaming sessions at 512x512 JPEG on the stored default scene: time from a variant message
  // to its frame (the frame's bytes received), and frames per second for a continuous orbit
  // (each session keeps one change ahead of its frames), for 1 and 4 sessions at once.
  for (int sessions : {1, 4}) {
    std::vector<std::unique_ptr<client::WsClient>> ws;
    for (int i = 0; i < sessions; ++i)
      ws.push_back(std::make_unique<client::WsClient>(srv.port(), "/v1/stream?scene=default&width=512&height=512&format=jpeg&refine=1"));
    for (auto& c : ws) c->read_frame();
    std::vector<std::vector<double>> latency(sessions), picks(sessions);
    std::vector<int> frames(sessions, 0);
    std::vector<std::thread> threads;
    const double orbit_seconds = 6.0;
    for (int i = 0; i < sessions; ++i)
      threads.emplace_back([&, i] {
        auto& c = *ws[i];
        int seq = 0;
        for (int round = 0; round < 6; ++round) {
          auto t = Clock::now();
          c.send({{"seq", ++seq}, {"variant", round % 2 ? "blue paint" : "chrome"}});
          while (c.read_frame().first["seq"] != seq) {
          }
          latency[i].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
        }
        // Picks: a click to its answer.
        for (int round = 0; round < 6; ++round) {
          auto t = Clock::now();
          c.send({{"seq", ++seq}, {"pick", {{"x", 200 + round * 20}, {"y", 280}}}});
          c.read_type("pick");
          picks[i].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
        }
        auto orbit = [&](int s) {
          return nlohmann::json{{"seq", s}, {"camera", {{"orbit", {{"yaw", s * 2.0}, {"pitch", 15}, {"distance", 7}}}}}};
        };
        c.send(orbit(++seq));
        auto start = Clock::now();
        int seen = 0;
        while (std::chrono::duration<double>(Clock::now() - start).count() < orbit_seconds) {
          c.send(orbit(++seq));
          seen = c.read_frame().first["seq"];
          frames[i]++;
        }
        while (seen != seq) seen = c.read_frame().first["seq"];
      });
    for (auto& t : threads) t.join();
    std::vector<double> all, all_picks;
    int total = 0;
    for (int i = 0; i < sessions; ++i) {
      all.insert(all.end(), latency[i].begin(), latency[i].end());
      all_picks.insert(all_picks.end(), picks[i].begin(), picks[i].end());
      total += frames[i];
    }
    std::sort(all.begin(), all.end());
    std::printf("stream, %d session%s at once, 512x512 jpeg\n", sessions, sessions > 1 ? "s" : "");
    std::printf("  variant message -> its frame      %8.2f ms (median of %zu), max %.2f ms\n", median(all), all.size(), all.back());
    std::printf("  pick message -> its answer        %8.2f ms (median of %zu)\n", median(all_picks), all_picks.size());
    std::printf("  continuous orbit                  %8.2f frames/s per session, %.2f frames/s in all\n",
                total / orbit_seconds / sessions, total / orbit_seconds);
    for (auto& c : ws) c->close();
  }
  bench_refinement(srv.port(), width, height);
  srv.stop();
  return 0;
}
