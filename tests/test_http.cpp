// The real daemon over loopback HTTP: renders, errors as problem+json, limits and timeouts, and
// that it keeps serving after bad input. The daemon runs with the validation layer on.
#include <gtest/gtest.h>

#include <set>
#include <zip.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <boost/asio.hpp>
#include <future>
#include <nlohmann/json.hpp>
#include <fstream>
#include <thread>

#include "daemon.h"
#include "gltf_builder.h"
#include "http_client.h"
#include "ws_client.h"
#include "raw_http.h"
#include "render_queue.h"

using namespace showroom;
using client::http_request;

namespace {
test::Daemon& daemon_() {
  static test::Daemon d({"--max-body-bytes", "4000000", "--header-timeout-ms", "1500"});
  return d;
}
client::HttpResponse get(const std::string& target) { return http_request("127.0.0.1", daemon_().port(), "GET", target, "", ""); }
client::HttpResponse post(const std::string& target, const std::string& body, const std::string& type) {
  return http_request("127.0.0.1", daemon_().port(), "POST", target, body, type);
}
std::string str(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }

void expect_problem(const client::HttpResponse& r, int status, const std::string& needle) {
  EXPECT_EQ(r.status, status) << r.body;
  EXPECT_EQ(r.header("content-type"), "application/problem+json");
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["status"], status);
  EXPECT_NE(j["detail"].get<std::string>().find(needle), std::string::npos) << j.dump();
}

std::string raw_exchange(const std::string& bytes) { return test::raw_exchange(daemon_().port(), bytes); }

void expect_still_serving() {
  auto h = get("/healthz");
  ASSERT_EQ(h.status, 200);
  EXPECT_EQ(nlohmann::json::parse(h.body)["status"], "ok");
}
}  // namespace

TEST(Http, Healthz) {
  auto r = get("/healthz");
  ASSERT_EQ(r.status, 200);
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_FALSE(j["device"]["name"].get<std::string>().empty());
  EXPECT_TRUE(j["validation"]["enabled"].get<bool>());
}

// output= over HTTP: one multi-layer EXR, read back with OpenImageIO; only the passes those
// outputs need ran.
TEST(Http, AovsComeAsOneMultiLayerExr) {
  auto r = get("/v1/render?width=64&height=48&output=depth,normal,node_id");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "image/x-exr");
  std::string timing = r.header("server-timing");
  EXPECT_NE(timing.find("aov.depth;dur="), std::string::npos) << timing;
  EXPECT_NE(timing.find("ids;dur="), std::string::npos) << timing;
  EXPECT_EQ(timing.find("tonemap"), std::string::npos) << timing;
  EXPECT_EQ(timing.find("lighting"), std::string::npos) << timing;
  std::vector<unsigned char> bytes(r.body.begin(), r.body.end());
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  auto in = OIIO::ImageInput::open("frame.exr", nullptr, &reader);
  ASSERT_TRUE(in) << OIIO::geterror();
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.width, 64);
  std::vector<std::string> names(spec.channelnames.begin(), spec.channelnames.end());
  for (const char* c : {"Z", "N.X", "N.Y", "N.Z", "node_id.X"})
    EXPECT_NE(std::find(names.begin(), names.end(), c), names.end()) << c;
  std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
  ASSERT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()));
  int z = int(std::find(names.begin(), names.end(), "Z") - names.begin());
  float centre = px[(size_t(24) * 64 + 32) * spec.nchannels + z];
  EXPECT_GT(centre, 0.0f);  // the default scene's spheres, some meters away
  EXPECT_LT(centre, 1000.0f);
  for (float v : px) ASSERT_TRUE(std::isfinite(v));
}

TEST(Http, ExplainAnswersTheGraphWithoutRendering) {
  auto r = get("/v1/render?width=64&height=64&explain=1&output=albedo");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "application/json");
  EXPECT_EQ(r.header("server-timing"), "");
  auto j = nlohmann::json::parse(r.body);
  std::vector<std::string> ran, culled;
  for (auto& p : j["passes"]) (p["runs"] ? ran : culled).push_back(p["name"]);
  EXPECT_EQ(ran, (std::vector<std::string>{"gbuffer", "stage"}));  // the stage is in the G-buffer's albedo
  EXPECT_NE(std::find(culled.begin(), culled.end(), "tonemap"), culled.end());
  EXPECT_EQ(j["requested"][0]["image"], "gbuffer.albedo");
  EXPECT_GT(j["memory"]["heap_bytes"].get<uint64_t>(), 0u);
  expect_problem(get("/v1/render?output=depth&format=png"), 400, "exr");
  expect_problem(get("/v1/render?output=depth,bogus"), 400, "bogus");
}

TEST(Http, DefaultSceneRenders) {
  auto r = get("/v1/render?width=128&height=96");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "image/png");
  EXPECT_EQ(r.body.substr(1, 3), "PNG");
  std::string timing = r.header("server-timing");
  for (const char* pass : {"gbuffer;dur=", "lighting;dur=", "combine;dur=", "forward_blend;dur=", "tonemap;dur="})
    EXPECT_NE(timing.find(pass), std::string::npos) << timing;
  // And how long it waited in the render queue before the GPU.
  auto queue = timing.find("queue;dur=");
  ASSERT_NE(queue, std::string::npos) << timing;
  EXPECT_GE(std::stod(timing.substr(queue + 10)), 0.0);
}

// WebP: lossy by default, with an alpha plane when the background is transparent, lossless on
// request; over a stream too. (tests/test_encode.cpp decodes the encoders' output.)
TEST(Http, WebpFrames) {
  auto riff = [](const std::string& b) { return b.size() > 12 && b.compare(0, 4, "RIFF") == 0 && b.compare(8, 4, "WEBP") == 0; };
  auto lossy = get("/v1/render?width=64&height=48&format=webp");
  ASSERT_EQ(lossy.status, 200) << lossy.body;
  EXPECT_EQ(lossy.header("content-type"), "image/webp");
  EXPECT_TRUE(riff(lossy.body));
  EXPECT_NE(lossy.body.find("VP8 "), std::string::npos) << "lossy";
  EXPECT_EQ(lossy.body.find("ALPH"), std::string::npos) << "an opaque frame has no alpha plane";
  auto clear = get("/v1/render?width=64&height=48&format=webp&background=transparent&stage=none");
  ASSERT_EQ(clear.status, 200);
  EXPECT_NE(clear.body.find("ALPH"), std::string::npos) << "a transparent background keeps its alpha";
  auto exact = get("/v1/render?width=64&height=48&format=webp&webp_lossless=1");
  ASSERT_EQ(exact.status, 200);
  EXPECT_NE(exact.body.find("VP8L"), std::string::npos) << "lossless";
  auto small = get("/v1/render?width=64&height=48&format=webp&webp_quality=10");
  EXPECT_LT(small.body.size(), lossy.body.size());
  expect_problem(get("/v1/render?format=webp&webp_quality=0"), 400, "webp_quality");
  client::WsClient ws(daemon_().port(), "/v1/stream?scene=default&width=48&height=32&format=webp&refine=1");
  auto [head, image] = ws.read_frame();
  EXPECT_EQ(head["format"], "webp") << head.dump();
  EXPECT_TRUE(riff(image));
  ws.close();
}

TEST(Http, PostGlbAndGltfRender) {
  auto b = test::quad_scene();
  auto r = post("/v1/render?width=64&height=64&format=jpeg", str(b.glb()), "model/gltf-binary");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "image/jpeg");
  EXPECT_EQ(uint8_t(r.body[0]), 0xFF);
  EXPECT_EQ(r.header("server-timing").find("forward_blend"), std::string::npos);  // nothing blends
  auto g = post("/v1/render?width=64&height=64&format=exr", b.gltf(), "model/gltf+json");
  ASSERT_EQ(g.status, 200) << g.body;
  EXPECT_EQ(uint8_t(g.body[0]), 0x76);
  EXPECT_EQ(g.header("server-timing").find("tonemap"), std::string::npos);  // EXR is linear HDR
}

TEST(Http, RepairsAreReportedInAWarning) {
  test::GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  int n = b.floats({0, 0, 0, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  b.mesh(p, n, -1);
  b.scene({b.node({{"mesh", 0}})});
  auto r = post("/v1/render?width=32&height=32", b.gltf(), "model/gltf+json");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_NE(r.header("warning").find("zero-length"), std::string::npos) << r.header("warning");
}

TEST(Http, BadInputIsA4xxAndTheDaemonKeepsServing) {
  expect_problem(post("/v1/render", "", "model/gltf-binary"), 400, "needs a scene");
  expect_problem(post("/v1/render", "this is not gltf", "model/gltf+json"), 422, "cannot be read");
  expect_problem(get("/v1/render?width=0"), 400, "width");
  expect_problem(get("/v1/render?camera=4"), 422, "camera");
  // A key given twice: answered (it once closed the connection unanswered, from the log line's parse).
  expect_problem(get("/v1/render?quality=off&quality=high"), 400, "twice");
  expect_problem(post("/v1/render", "x", "text/plain"), 415, "Content-Type");
  expect_problem(get("/nope"), 404, "/nope");
  expect_problem(http_request("127.0.0.1", daemon_().port(), "DELETE", "/v1/render", "", ""), 405, "GET, POST");
  test::GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  int i = b.indices({0, 1, 3});
  b.mesh(p, -1, i);
  b.scene({b.node({{"mesh", 0}})});
  expect_problem(post("/v1/render", str(b.glb()), "model/gltf-binary"), 422, "index 3");
  auto cyc = test::quad_scene();
  cyc.j["nodes"][0]["children"] = {0};
  expect_problem(post("/v1/render", cyc.gltf(), "model/gltf+json"), 422, "nodes[0]");
  expect_still_serving();
}

// The limit is enforced from Content-Length, before the body is read.
TEST(Http, BodyOverTheLimitIs413) {
  std::string reply = raw_exchange("POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: model/gltf-binary\r\n"
                                   "Content-Length: 5000000\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 413", 0), 0u) << reply;
  EXPECT_NE(reply.find("application/problem+json"), std::string::npos);
  expect_still_serving();
}

TEST(Http, SlowHeadersGet408) {
  std::string reply = raw_exchange("GET /healthz HTTP/1.1\r\nHost: x\r\n");  // never finished
  EXPECT_EQ(reply.rfind("HTTP/1.1 408", 0), 0u) << reply;
  expect_still_serving();
}

TEST(Http, MultipartBundle) {
  auto b = test::quad_scene();
  nlohmann::json j = b.j;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "quad.bin"}}};
  std::string boundary = "----showroomtestboundary";
  std::string body = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"scene\"; filename=\"quad.gltf\"\r\n\r\n" +
                     j.dump() + "\r\n--" + boundary +
                     "\r\nContent-Disposition: form-data; name=\"buffer\"; filename=\"quad.bin\"\r\n"
                     "Content-Type: application/octet-stream\r\n\r\n" +
                     str(b.bin) + "\r\n--" + boundary + "--\r\n";
  auto r = post("/v1/render?width=32&height=32", body, "multipart/form-data; boundary=" + boundary);
  EXPECT_EQ(r.status, 200) << r.body;
  // The same bundle without its buffer: the uri does not resolve to the daemon's filesystem.
  j["buffers"][0]["uri"] = "/etc/passwd";
  std::string bad = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"scene\"; filename=\"quad.gltf\"\r\n\r\n" +
                    j.dump() + "\r\n--" + boundary + "--\r\n";
  expect_problem(post("/v1/render", bad, "multipart/form-data; boundary=" + boundary), 422, "absolute path");
}

TEST(Http, ZipBundle) {
  auto b = test::quad_scene();
  nlohmann::json j = b.j;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "bin/quad.bin"}}};
  std::string gltf = j.dump();
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &err);
  zip_source_keep(src);
  zip_t* z = zip_open_from_source(src, ZIP_TRUNCATE, &err);
  ASSERT_NE(z, nullptr);
  zip_file_add(z, "scene.gltf", zip_source_buffer(z, gltf.data(), gltf.size(), 0), 0);
  zip_file_add(z, "bin/quad.bin", zip_source_buffer(z, b.bin.data(), b.bin.size(), 0), 0);
  ASSERT_EQ(zip_close(z), 0);
  zip_source_open(src);
  zip_source_seek(src, 0, SEEK_END);
  zip_int64_t size = zip_source_tell(src);
  zip_source_seek(src, 0, SEEK_SET);
  std::string body(size_t(size), '\0');
  zip_source_read(src, body.data(), size);
  zip_source_close(src);
  zip_source_free(src);
  auto r = post("/v1/render?width=32&height=32", body, "application/zip");
  EXPECT_EQ(r.status, 200) << r.body;
}

TEST(Http, ManyClientsAtOnce) {
  std::vector<std::future<int>> f;
  for (int i = 0; i < 4; ++i)
    f.push_back(std::async(std::launch::async, [] { return get("/v1/render?width=64&height=48").status; }));
  for (auto& x : f) {
    int s = x.get();
    EXPECT_TRUE(s == 200 || s == 503) << s;
  }
  expect_still_serving();
}

TEST(Http, NoValidationMessages) {
  get("/v1/render?width=32&height=32");
  auto j = nlohmann::json::parse(get("/healthz").body);
  EXPECT_EQ(j["validation"]["messages"], 0) << j.dump();
  EXPECT_EQ(j["validation"]["nonfinite_values"], 0) << j.dump();
}

// The bounded queue behind 503: with one job running and `capacity` waiting, the next is refused.
TEST(RenderQueue, FullQueueRefuses) {
  vk::ContextOptions o;
  o.validation = true;
  server::RenderQueue q(o, 1);
  q.wait_ready();
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::promise<void> started;
  ASSERT_TRUE(q.try_push([&, gate](Renderer&) { started.set_value(), gate.wait(); }));
  started.get_future().wait();  // the worker holds the first job
  ASSERT_TRUE(q.try_push([](Renderer&) {}));   // one waits
  EXPECT_FALSE(q.try_push([](Renderer&) {}));  // the queue is full
  EXPECT_EQ(q.depth(), 1u);
  release.set_value();
  q.stop();
  EXPECT_EQ(q.validation_messages(), 0u);
}

// The command-line client: one file in, one image out, render parameters as flags.
TEST(Cli, RendersAFileAndRefusesBadFlags) {
  auto b = test::quad_scene();
  std::string dir = ::testing::TempDir();
  std::string glb = dir + "/cli_quad.glb", png = dir + "/cli_quad.png", exr = dir + "/cli_quad.exr";
  auto bytes = b.glb();
  std::ofstream(glb, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  std::string base = std::string(SHOWROOM_RENDER_PATH) + " --port " + std::to_string(daemon_().port()) + " ";
  ASSERT_EQ(std::system((base + glb + " -o " + png + " --width 40 --height 30 --tonemap linear 2>/dev/null").c_str()), 0);
  std::ifstream in(png, std::ios::binary);
  std::string got((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(got.size(), 8u);
  EXPECT_EQ(got.substr(1, 3), "PNG");
  ASSERT_EQ(std::system((base + "--output depth,normal -o " + exr + " 2>/dev/null").c_str()), 0);  // the default scene
  std::ifstream ein(exr, std::ios::binary);
  std::string e((std::istreambuf_iterator<char>(ein)), {});
  EXPECT_EQ(e.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));
  EXPECT_NE(std::system((base + "--width 0 2>/dev/null").c_str()), 0);  // checked before sending
  EXPECT_NE(std::system((base + "--bogus 1 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((base + "--variant none-such 2>/dev/null").c_str()), 0);  // the server's 400
}

// samples=N over HTTP: the aa effect renders N jittered frames, Server-Timing sums the passes
// over them and says how many; counts other than the rungs' are 400s, too many pixel samples a 413.
TEST(Http, SamplesAreAccumulatedAndReported) {
  auto r = get("/v1/render?width=48&height=32&quality=off&samples=4");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=samples-4");
  EXPECT_NE(r.header("server-timing").find("aa.accumulate;dur="), std::string::npos) << r.header("server-timing");
  EXPECT_NE(r.header("server-timing").find("samples;desc=\"4\""), std::string::npos) << r.header("server-timing");
  r = get("/v1/render?width=48&height=32&quality=off&samples=16");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=samples-16");
  EXPECT_NE(r.header("server-timing").find("samples;desc=\"16\""), std::string::npos);
  for (const char* bad : {"0", "6", "5000", "x"}) EXPECT_EQ(get(std::string("/v1/render?width=48&height=32&samples=") + bad).status, 400) << bad;
  EXPECT_EQ(get("/v1/render?width=4096&height=4096&samples=256").status, 413);
}

// A CPU reference's rays are in Server-Timing with their wall time, marked cpu (the upload pass
// alone is a few microseconds of GPU), and within the render stage's time.
TEST(Http, CpuStagesAreTimedInServerTiming) {
  auto r = get("/v1/render?width=48&height=32&quality=off&effects=ao:reference&ao_rays=64");
  ASSERT_EQ(r.status, 200) << r.body;
  std::string timing = r.header("server-timing");
  auto at = timing.find("ao.reference.rays;dur=");
  ASSERT_NE(at, std::string::npos) << timing;
  double rays_ms = std::stod(timing.substr(at + 22));
  EXPECT_NE(timing.find(";desc=\"cpu\"", at), std::string::npos) << timing;
  EXPECT_GT(rays_ms, 0.0) << timing;
  std::string stages = r.header("x-showroom-stages");
  double render_ms = std::stod(stages.substr(stages.find("render;dur=") + 11));
  EXPECT_LE(rays_ms, render_ms) << timing << " / " << stages;
  std::printf("ao:reference at 48x32, 64 rays: rays %.2f ms of a %.2f ms render\n", rays_ms, render_ms);
  // A frame without a CPU stage lists none.
  EXPECT_EQ(get("/v1/render?width=48&height=32&quality=off").header("server-timing").find("desc=\"cpu\""), std::string::npos);
}

// quality=reference is path traced on the CPU: the raster's lighting is culled from the colour, the
// trace is a CPU stage in Server-Timing, and its samples, bounces and noise estimate come with it.
TEST(Http, ReferenceIsPathTracedAndReportsItsSamplesAndNoise) {
  auto r = get("/v1/render?width=48&height=32&quality=reference&trace_samples=8&bounces=2");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_NE(r.header("x-showroom-effects").find("pathtrace=path"), std::string::npos) << r.header("x-showroom-effects");
  std::string timing = r.header("server-timing");
  auto at = timing.find("pathtrace.frame.rays;dur=");
  ASSERT_NE(at, std::string::npos) << timing;
  EXPECT_GT(std::stod(timing.substr(at + 25)), 0.0) << timing;
  EXPECT_NE(timing.find(";desc=\"cpu\"", at), std::string::npos) << timing;
  EXPECT_NE(timing.find("pathtrace.samples;desc=\"8\""), std::string::npos) << timing;
  EXPECT_NE(timing.find("pathtrace.bounces;desc=\"2\""), std::string::npos) << timing;
  auto noise = timing.find("pathtrace.noise;desc=\"");
  ASSERT_NE(noise, std::string::npos) << timing;
  EXPECT_GT(std::stod(timing.substr(noise + 22)), 0.0) << timing;
  // What the path tracer replaces is not drawn: no lighting pass, no CPU AO or shadow rays.
  EXPECT_EQ(timing.find("lighting;dur="), std::string::npos) << timing;
  EXPECT_EQ(timing.find("ao.reference.rays"), std::string::npos) << timing;
  EXPECT_EQ(timing.find("shadows.reference.rays"), std::string::npos) << timing;
  // The AOVs still come from the G-buffer, and then nothing is traced.
  auto depth = get("/v1/render?width=48&height=32&quality=reference&output=depth");
  ASSERT_EQ(depth.status, 200) << depth.body;
  EXPECT_EQ(depth.header("server-timing").find("pathtrace.frame.rays"), std::string::npos) << depth.header("server-timing");
  // pathtrace:direct at any quality; explain says what it would do.
  auto direct = get("/v1/render?width=32&height=32&quality=off&effects=pathtrace:direct&trace_samples=2");
  ASSERT_EQ(direct.status, 200) << direct.body;
  EXPECT_NE(direct.header("server-timing").find("pathtrace.bounces;desc=\"0\""), std::string::npos) << direct.header("server-timing");
}

// A request's path vertices (pixels x samples x (bounces + 1)) are bounded: bounces=64 at 64
// samples is a 413 that says what to lower, answered before any ray; the daemon keeps serving.
TEST(Http, PathTracerRefusesMoreThanItsPathVertexLimit) {
  auto r = get("/v1/render?width=256&height=256&quality=reference&bounces=64&trace_samples=64");
  expect_problem(r, 413, "path vertices");
  EXPECT_NE(r.body.find("lower trace_samples"), std::string::npos) << r.body;
  EXPECT_EQ(get("/v1/render?width=32&height=32&bounces=65").status, 400);
  EXPECT_EQ(get("/v1/render?width=32&height=32&trace_samples=0").status, 400);
  expect_still_serving();
}

// Effects over HTTP: what ran is in X-Showroom-Effects and Server-Timing; quality and effects=
// pick rungs; an unknown effect or rung is a 400 that lists the valid ones.
TEST(Http, EffectsAreAskedForAndReported) {
  auto r = get("/v1/render?width=48&height=32");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=fxaa, ao=gtao-2x4-half, bounce=probe-grid, ibl=prefiltered, probes=scene, shadows=pcf");  // quality=balanced by default
  EXPECT_NE(r.header("server-timing").find("ao.gtao;dur="), std::string::npos);
  r = get("/v1/render?width=48&height=32&effects=ao:ssao");
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=fxaa, ao=ssao, bounce=probe-grid, ibl=prefiltered, probes=scene, shadows=pcf");
  EXPECT_NE(r.header("server-timing").find("ao.ssao;dur="), std::string::npos);
  for (const char* q : {"quality=off", "effects=ao:off,shadows:off,ibl:off,bounce:off,aa:none", "quality=draft&effects=ao:off,shadows:off,ibl:off,bounce:off,aa:none"}) {
    r = get(std::string("/v1/render?width=48&height=32&") + q);
    ASSERT_EQ(r.status, 200) << q;
    EXPECT_EQ(r.header("x-showroom-effects"), "none") << q;
    EXPECT_EQ(r.header("server-timing").find("ao."), std::string::npos) << q;
    EXPECT_EQ(r.header("server-timing").find("shadows."), std::string::npos) << q;
  }
  r = get("/v1/render?width=48&height=32&quality=draft&effects=ao:off");
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=fxaa, bounce=probe-grid, shadows=hard");  // the probes need no occlusion
  r = get("/v1/render?width=48&height=32&quality=draft");
  EXPECT_EQ(r.header("x-showroom-effects"), "aa=fxaa, ao=hbao-2x4-half, bounce=probe-grid, shadows=hard");
  r = get("/v1/render?width=48&height=32&effects=ao:bogus");
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.body.find("ssao, hbao-2x4-half, hbao-2x8-half, gtao-2x4-half, gtao-2x8-half, hbao-4x8-half, hbao-4, hbao-8"), std::string::npos) << r.body;
  r = get("/v1/render?width=48&height=32&effects=bogus:on");
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.body.find("ao"), std::string::npos) << r.body;
  EXPECT_EQ(get("/v1/render?width=48&height=32&effects=ao").status, 400);  // no rung
  EXPECT_EQ(get("/v1/render?width=48&height=32&quality=ultra").status, 400);
  // quality=N is still the JPEG quality.
  auto small = get("/v1/render?width=48&height=32&format=jpeg&quality=5");
  auto big = get("/v1/render?width=48&height=32&format=jpeg&jpeg_quality=100");
  ASSERT_EQ(small.status, 200);
  ASSERT_EQ(big.status, 200);
  EXPECT_LT(small.body.size(), big.body.size());
  auto j = nlohmann::json::parse(get("/v1/render?width=48&height=32&explain=1").body);
  ASSERT_TRUE(j.contains("effects"));
  EXPECT_NE(j["effects"].dump().find("quality=balanced picks gtao-2x4-half"), std::string::npos) << j["effects"].dump();
}

// The registry is listed for clients (the page's menus come from here).
TEST(Http, EffectsAreListed) {
  auto r = get("/v1/effects");
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = nlohmann::json::parse(r.body);
  bool ao = false;
  for (auto& e : j["effects"])
    if (e["name"] == "ao") {
      ao = true;
      EXPECT_EQ(e["quality"]["balanced"], "gtao-2x4-half");
      EXPECT_EQ(e["quality"]["off"], "off");
      EXPECT_EQ(e["rungs"].size(), 11u);
      EXPECT_EQ(e["quality"]["reference"], "reference");
      EXPECT_EQ(e["rungs"][1]["params"]["directions"], 2);
    }
  EXPECT_TRUE(ao) << r.body;
  auto api = nlohmann::json::parse(get("/v1/openapi.json").body);
  EXPECT_TRUE(api["paths"].contains("/v1/effects"));
}

// The ladder: every AO rung and the reference on one frame, with time and error; its chart.
TEST(Http, LadderMeasuresEveryRungAgainstTheReference) {
  auto r = get("/v1/ladder?effect=ao&width=64&height=48&frames=2&ao_rays=32&truth=model");
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["effect"], "ao");
  EXPECT_EQ(j["width"], 64);
  EXPECT_EQ(j["reference"]["rung"], "reference");
  EXPECT_GT(j["reference"]["ms"].get<double>(), 0.0);
  EXPECT_GT(j["pixels"].get<int>(), 0);
  std::set<std::string> rungs;
  for (auto& x : j["rungs"]) {
    rungs.insert(x["rung"]);
    auto& e = x["error"];
    EXPECT_GE(e["rmse"].get<double>(), 0.0);
    EXPECT_LT(e["rmse"].get<double>(), 0.3) << x.dump();  // the same G-buffer, only the estimate differs
    EXPECT_LE(e["rmse"].get<double>(), e["max_abs"].get<double>() + 1e-9);
    EXPECT_GT(e["psnr_db"].get<double>(), 10.0);
    EXPECT_LE(e["ssim"].get<double>(), 1.0 + 1e-9);
    EXPECT_GT(e["ssim"].get<double>(), 0.0);
    EXPECT_LE(x["gpu_ms"]["min"].get<double>(), x["gpu_ms"]["median"].get<double>());
    EXPECT_LE(x["gpu_ms"]["median"].get<double>(), x["gpu_ms"]["max"].get<double>());
  }
  EXPECT_EQ(rungs, (std::set<std::string>{"ssao", "hbao-2x4-half", "hbao-2x8-half", "gtao-2x4-half", "gtao-2x8-half", "hbao-4x8-half", "hbao-4", "hbao-8",
                                          "traced-4-half", "traced-16-half"}));
  auto svg = get("/v1/ladder?effect=ao&width=48&height=32&frames=1&ao_rays=16&format=svg&truth=model");
  ASSERT_EQ(svg.status, 200) << svg.body;
  EXPECT_EQ(svg.header("content-type"), "image/svg+xml");
  EXPECT_EQ(svg.body.rfind("<svg", 0), 0u);
  for (const char* name : {"ssao", "hbao-2x8-half", "Pareto front", "GPU ms", "RMSE"})
    EXPECT_NE(svg.body.find(name), std::string::npos) << name;
  EXPECT_EQ(get("/v1/ladder?effect=none&width=32&height=32").status, 400);  // nothing of its own to measure
  EXPECT_EQ(get("/v1/ladder?effect=bogus&width=32&height=32").status, 400);
  EXPECT_EQ(get("/v1/ladder?frames=0").status, 400);
  EXPECT_EQ(get("/v1/ladder?format=png").status, 400);
  // The reference's rays are bounded per frame: one render thread serves everyone.
  auto heavy = get("/v1/render?width=1024&height=1024&effects=ao:reference&ao_rays=4096");
  EXPECT_EQ(heavy.status, 413) << heavy.body;
  EXPECT_NE(heavy.body.find("lower ao_rays"), std::string::npos) << heavy.body;
}

// Against the path-traced truth (the default for effects on light): each rung's colour frame beside
// the path tracer's, the effect's own reference rung measured as one more approximation (its CPU
// rays counted in its cost), and a rung that does not pay for itself named.
TEST(Http, LadderMeasuresRungsAndQualityLevelsAgainstThePathTracer) {
  auto r = get("/v1/ladder?effect=ao&width=48&height=32&frames=1&trace_samples=8&ao_rays=8");
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["truth"], "path");
  EXPECT_EQ(j["output"], "color");
  EXPECT_EQ(j["reference"]["rung"], "pathtrace:path");
  std::map<std::string, nlohmann::json> by;
  for (auto& x : j["rungs"]) by[x["rung"]] = x;
  ASSERT_EQ(by.size(), 11u) << r.body;
  ASSERT_TRUE(by.count("reference")) << r.body;  // ao's own model, computed exactly, is a rung now
  // Its CPU rays are counted in its cost (the wall time of the trace), a GPU rung has none.
  EXPECT_GT(by["reference"]["cpu_ms"].get<double>(), 0.0) << r.body;
  EXPECT_LE(by["reference"]["cpu_ms"].get<double>(), by["reference"]["gpu_ms"]["median"].get<double>()) << r.body;
  EXPECT_EQ(by["hbao-8"]["cpu_ms"].get<double>(), 0.0) << r.body;
  for (auto& [name, x] : by) {
    EXPECT_GT(x["error"]["rmse"].get<double>(), 0.0) << name;  // no rung is the truth
    if (x.contains("dominated_by")) {
      auto& d = by.at(x["dominated_by"].get<std::string>());
      EXPECT_LE(d["gpu_ms"]["median"].get<double>(), x["gpu_ms"]["median"].get<double>()) << name;
      EXPECT_LE(d["error"]["rmse"].get<double>(), x["error"]["rmse"].get<double>()) << name;
    }
  }
  auto q = get("/v1/ladder?effect=quality&truth=direct&width=48&height=32&frames=1&trace_samples=8");
  ASSERT_EQ(q.status, 200) << q.body;
  auto qj = nlohmann::json::parse(q.body);
  EXPECT_EQ(qj["truth"], "direct");
  EXPECT_EQ(qj["reference"]["rung"], "pathtrace:direct");
  std::vector<std::string> levels;
  for (auto& x : qj["rungs"]) levels.push_back(x["rung"]);
  EXPECT_EQ(levels, (std::vector<std::string>{"off", "draft", "balanced", "high"}));
  // The path tracer's own rungs: direct is traced on the worker, then path, measured against the
  // same traced frame: no error at all (every sample is the same), and its CPU time as its cost.
  auto pt = get("/v1/ladder?effect=pathtrace&truth=path&width=32&height=32&frames=1&trace_samples=4");
  ASSERT_EQ(pt.status, 200) << pt.body;
  auto ptj = nlohmann::json::parse(pt.body);
  ASSERT_EQ(ptj["rungs"].size(), 2u) << pt.body;
  EXPECT_EQ(ptj["rungs"][1]["rung"], "path");
  EXPECT_EQ(ptj["rungs"][1]["error"]["rmse"].get<double>(), 0.0) << pt.body;
  EXPECT_GT(ptj["rungs"][1]["gpu_ms"]["median"].get<double>(), 0.0) << pt.body;
  EXPECT_GT(ptj["rungs"][0]["error"]["rmse"].get<double>(), 0.0) << pt.body;  // direct light misses the bounces
  EXPECT_EQ(get("/v1/ladder?effect=quality&truth=model").status, 400);
  EXPECT_EQ(get("/v1/ladder?effect=ao&truth=bogus").status, 400);
}

// A ladder has the limits of a render, answered before anything is queued: 4096x4096 was admitted
// (5.2 GB) where /v1/render answers 413, frames went to 100 where the stream takes 20, and while
// a ladder ran, a bad effect or frames waited for it to be refused.
TEST(Http, LadderLimitsAreARendersAndAnsweredAtOnce) {
  expect_problem(get("/v1/ladder?effect=ao&width=4096&height=4096"), 413, "--max-request-mb");
  expect_problem(get("/v1/ladder?effect=ao&frames=21"), 400, "1..20");
  auto running = std::async(std::launch::async, [] { return get("/v1/ladder?effect=ao&width=256&height=256&frames=5&ao_rays=512&truth=model"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // queued and running
  auto nope = http_request("127.0.0.1", daemon_().port(), "GET", "/v1/ladder?effect=nope", "", "", 5);
  expect_problem(nope, 400, "the ladders are quality, ao, bounce, shadows");
  expect_problem(http_request("127.0.0.1", daemon_().port(), "GET", "/v1/ladder?frames=21", "", "", 5), 400, "1..20");
  // The ladder had not finished: the refusals did not wait for it.
  EXPECT_EQ(running.wait_for(std::chrono::seconds(0)), std::future_status::timeout);
  EXPECT_EQ(running.get().status, 200);
}

namespace {
// The value of the first sample of `name` whose labels include every one of `labels` in a
// Prometheus text exposition; NaN when there is none.
double metric(const std::string& text, const std::string& name, const std::vector<std::string>& labels = {}) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind(name, 0) != 0) continue;
    if (line.size() > name.size() && line[name.size()] != '{' && line[name.size()] != ' ') continue;
    bool all = true;
    for (auto& l : labels) all = all && line.find(l) != std::string::npos;
    if (all) return std::stod(line.substr(line.rfind(' ') + 1));
  }
  return std::nan("");
}
}  // namespace

// GET /metrics (Prometheus text): requests by route and status, frames, per-pass histograms and
// the state gauges move with what the daemon does; every request gets one JSON log line.
TEST(Http, MetricsMoveAndRequestsAreLogged) {
  std::string log = "/tmp/showroom_metrics_" + std::to_string(getpid()) + ".log";
  test::Daemon d({}, 0, true, log);
  auto get_d = [&](const std::string& t) { return http_request("127.0.0.1", d.port(), "GET", t, "", ""); };
  auto before = get_d("/metrics");
  ASSERT_EQ(before.status, 200);
  EXPECT_NE(before.header("content-type").find("text/plain"), std::string::npos);
  double renders0 = metric(before.body, "showroom_http_requests_total", {"route=\"/v1/render\"", "status=\"200\""});
  ASSERT_EQ(get_d("/v1/render?width=32&height=32").status, 200);
  ASSERT_EQ(get_d("/v1/render?width=32&height=32&effects=ao:hbao-8").status, 200);
  ASSERT_EQ(get_d("/v1/render?width=0").status, 400);
  ASSERT_EQ(get_d("/v1/nope/secret-path").status, 404);
  std::string brew = test::raw_exchange(d.port(), "BREWCOFFEE /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  ASSERT_NE(brew.find("HTTP/1.1 405"), std::string::npos) << brew;
  auto after = get_d("/metrics");
  ASSERT_EQ(after.status, 200);
  const std::string& m = after.body;
  EXPECT_EQ(metric(m, "showroom_http_requests_total", {"route=\"/v1/render\"", "status=\"200\""}), (std::isnan(renders0) ? 0 : renders0) + 2);
  EXPECT_EQ(metric(m, "showroom_http_requests_total", {"route=\"/v1/render\"", "status=\"400\""}), 1);
  EXPECT_EQ(metric(m, "showroom_http_requests_total", {"route=\"other\"", "status=\"404\""}), 1) << "unknown paths share one label";
  EXPECT_EQ(m.find("secret-path"), std::string::npos);
  EXPECT_EQ(metric(m, "showroom_http_requests_total", {"route=\"/healthz\"", "method=\"other\"", "status=\"405\""}), 1);
  EXPECT_EQ(m.find("BREWCOFFEE"), std::string::npos) << "an unknown verb is no label";
  EXPECT_EQ(metric(m, "showroom_frames_total", {"via=\"http\""}), 2);
  EXPECT_EQ(metric(m, "showroom_pass_gpu_seconds_count", {"pass=\"gbuffer\""}), 2);
  EXPECT_EQ(metric(m, "showroom_render_seconds_count", {"effect=\"ao\"", "rung=\"hbao-8\""}), 1);
  EXPECT_GE(metric(m, "showroom_state", {"what=\"scenes_resident\""}), 1) << "the default scene is resident";
  EXPECT_GT(metric(m, "showroom_state", {"what=\"scene_bytes_resident\""}), 0);
  EXPECT_EQ(metric(m, "showroom_state", {"what=\"queue_depth\""}), 0);
  EXPECT_EQ(metric(m, "showroom_state", {"what=\"validation_messages\""}), 0);
  EXPECT_EQ(metric(m, "showroom_state", {"what=\"nonfinite_values\""}), 0);
  EXPECT_EQ(metric(m, "showroom_state", {"what=\"streams_open\""}), 0);
  {  // a stream's answers are logged too: its first frame, and an error
    client::WsClient ws(d.port(), "/v1/stream?scene=default&width=32&height=32&refine=1");
    ws.read_frame();
    ws.send({{"seq", 1}, {"camera", "sideways"}});
    EXPECT_EQ(ws.read_type("error")["status"], 400);
    ws.close();
  }
  d.stop();
  std::ifstream in(log);
  std::string line;
  int lines = 0, renders = 0, stream_frames = 0, stream_errors = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    auto j = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << line;
    if (j.contains("stream")) {
      EXPECT_EQ(j["scene"], "default") << line;
      EXPECT_TRUE(j.contains("ms") && j.contains("status")) << line;
      if (j["type"] == "frame") {
        ++stream_frames;
        EXPECT_EQ(j["status"], 200) << line;
        EXPECT_EQ(j["samples"], 1) << line;
      }
      if (j["type"] == "error") {
        ++stream_errors;
        EXPECT_EQ(j["status"], 400) << line;
        EXPECT_EQ(j["seq"], 1) << line;
      }
      continue;
    }
    ++lines;
    EXPECT_TRUE(j.contains("method") && j.contains("route") && j.contains("status") && j.contains("ms")) << line;
    if (j["route"] == "/v1/render" && j["status"] == 200) {
      ++renders;
      EXPECT_TRUE(j.contains("effects")) << line;
    }
  }
  EXPECT_EQ(lines, 7) << "one line per request";
  EXPECT_EQ(renders, 2);
  EXPECT_EQ(stream_frames, 1);
  EXPECT_EQ(stream_errors, 1);
  std::remove(log.c_str());
}
