// The scene store and the /v1/stream WebSocket protocol, end to end against the real daemon over
// loopback with a real WebSocket client: variants, material overrides, picking, bursts, slow
// readers, several sessions at once, malformed messages and idle timeouts.
#include <gtest/gtest.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <unistd.h>
#include <thread>

#include "daemon.h"
#include "gltf_builder.h"
#include "http_client.h"
#include "ws_client.h"

using namespace showroom;
using nlohmann::json;

namespace {
// The daemon of most tests: the default idle timeout (30 s), so that a first frame slowed by a
// loaded machine closes no session whose client is waiting on the others' first frames.
test::Daemon& daemon_() {
  static test::Daemon d({"--max-streams", "8"});
  return d;
}
uint16_t port() { return daemon_().port(); }
// The idle timeout's tests' own: 1.5 s.
uint16_t idle_port() {
  static test::Daemon d({"--stream-idle-timeout-ms", "1500", "--max-streams", "8"});
  return d.port();
}
client::HttpResponse http(const std::string& method, const std::string& target, const std::string& body = "",
                          const std::string& type = "", uint16_t on = 0) {
  return client::http_request("127.0.0.1", on ? on : port(), method, target, body, type);
}

// Two parts side by side: "door" (red paint; variant "blue" repaints it) and "hood" (white).
test::GltfBuilder configurator_scene() {
  test::GltfBuilder b;
  int left = b.floats({-1, -1, 0, -0.05f, -1, 0, -0.05f, 1, 0, -1, 1, 0}, "VEC3", 3);
  int right = b.floats({0.05f, -1, 0, 1, -1, 0, 1, 1, 0, 0.05f, 1, 0}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 2, 3});
  auto mat = [](const char* name, json color) {
    return json{{"name", name}, {"pbrMetallicRoughness", {{"baseColorFactor", color}, {"metallicFactor", 0}, {"roughnessFactor", 0.6}}}};
  };
  b.j["materials"] = {mat("red paint", {0.8, 0.02, 0.02, 1}), mat("white", {0.8, 0.8, 0.8, 1}), mat("blue paint", {0.02, 0.05, 0.8, 1})};
  b.mesh(left, n, i, 0);
  b.j["meshes"][0]["primitives"][0]["extensions"] = {
      {"KHR_materials_variants", {{"mappings", {{{"material", 2}, {"variants", {0}}}}}}}};
  b.mesh(right, n, i, 1);
  b.j["extensions"] = {{"KHR_materials_variants", {{"variants", {{{"name", "blue"}}, {{"name", "factory"}}}}}}};
  b.j["extensionsUsed"] = {"KHR_materials_variants"};
  b.scene({b.node({{"name", "door"}, {"mesh", 0}}), b.node({{"name", "hood"}, {"mesh", 1}})});
  return b;
}

std::string glb_string(const test::GltfBuilder& b) {
  auto g = b.glb();
  return std::string(g.begin(), g.end());
}

std::string store(const test::GltfBuilder& b, uint16_t on = 0) {
  auto r = http("POST", "/v1/scenes", glb_string(b), "model/gltf-binary", on);
  EXPECT_TRUE(r.status == 201 || r.status == 200) << r.body;
  return json::parse(r.body)["id"];
}

// RGB of a pixel of an encoded frame.
std::array<int, 3> pixel(const std::string& image, int x, int y) {
  std::vector<unsigned char> bytes(image.begin(), image.end());
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  auto in = OIIO::ImageInput::open("frame.png", nullptr, &reader);
  if (!in) throw std::runtime_error("undecodable frame: " + OIIO::geterror());
  const auto& spec = in->spec();
  std::vector<uint8_t> px(size_t(spec.width) * spec.height * spec.nchannels);
  in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, px.data());
  const uint8_t* p = &px[(size_t(y) * spec.width + x) * spec.nchannels];
  return {p[0], p[1], p[2]};
}

json health(uint16_t on = 0) { return json::parse(http("GET", "/healthz", "", "", on).body); }

std::string stream_target(const std::string& id, int size = 64, const char* format = "png") {
  return "/v1/stream?scene=" + id + "&width=" + std::to_string(size) + "&height=" + std::to_string(size) + "&format=" + format;
}
}  // namespace

TEST(SceneStore, ContentHashIdsInfoAndDelete) {
  auto b = configurator_scene();
  auto first = http("POST", "/v1/scenes", glb_string(b), "model/gltf-binary");
  ASSERT_EQ(first.status, 201) << first.body;
  auto again = http("POST", "/v1/scenes", glb_string(b), "model/gltf-binary");
  EXPECT_EQ(again.status, 200);  // the same upload twice is one scene
  std::string id = json::parse(first.body)["id"];
  EXPECT_EQ(json::parse(again.body)["id"], id);
  EXPECT_EQ(id.size(), 40u);

  auto info = json::parse(http("GET", "/v1/scenes/" + id).body);
  EXPECT_EQ(info["variants"], (json{"blue", "factory"}));
  EXPECT_EQ(info["materials"][2]["name"], "blue paint");
  EXPECT_EQ(info["nodes"][0]["name"], "door");
  EXPECT_NEAR(info["bounds"]["radius"].get<double>(), std::sqrt(2.0), 1e-3);
  auto list = json::parse(http("GET", "/v1/scenes").body);
  bool listed = false;
  for (auto& s : list["scenes"]) listed = listed || s["id"] == id;
  EXPECT_TRUE(listed);

  // Rendering a stored scene uploads it once; a variant rebinds materials only.
  auto r = http("GET", "/v1/render?scene=" + id + "&width=32&height=32&variant=blue");
  ASSERT_EQ(r.status, 200) << r.body;
  http("GET", "/v1/render?scene=" + id + "&width=32&height=32");
  EXPECT_EQ(json::parse(http("GET", "/v1/scenes/" + id).body)["gpu"]["uploads"], 1);
  EXPECT_EQ(http("GET", "/v1/render?scene=" + id + "&variant=chrome").status, 400);

  EXPECT_EQ(http("DELETE", "/v1/scenes/" + id).status, 204);
  EXPECT_EQ(http("GET", "/v1/scenes/" + id).status, 404);
  EXPECT_EQ(http("GET", "/v1/render?scene=" + id).status, 404);
  EXPECT_EQ(http("DELETE", "/v1/scenes/" + id).status, 404);
  EXPECT_EQ(http("PUT", "/v1/scenes").status, 405);
  // A broken upload is a 422 and stores nothing.
  auto bad = http("POST", "/v1/scenes", "{\"asset\":{\"version\":\"2.0\"},\"nodes\":[{\"children\":[0]}],\"scenes\":[{\"nodes\":[0]}]}",
                  "model/gltf+json");
  EXPECT_EQ(bad.status, 422) << bad.body;
}

TEST(Stream, FramesVariantsMaterialsAndPick) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id));
  auto [head0, img0] = ws.read_fresh_frame();  // the first frame comes without asking
  EXPECT_EQ(head0["seq"], 0);
  EXPECT_EQ(head0["width"], 64);
  EXPECT_FALSE(head0["passes"].empty());
  auto red = pixel(img0, 16, 32);
  EXPECT_GT(red[0], 2 * red[2]) << red[0] << "," << red[1] << "," << red[2];

  ws.send({{"seq", 1}, {"variant", "blue"}});
  auto [head1, img1] = ws.read_fresh_frame();
  EXPECT_EQ(head1["seq"], 1);
  auto blue = pixel(img1, 16, 32);
  EXPECT_GT(blue[2], 2 * blue[0]) << blue[0] << "," << blue[1] << "," << blue[2];
  auto white = pixel(img1, 48, 32);  // the hood has no mapping for "blue": unchanged
  EXPECT_NEAR(white[0], white[2], 12);

  ws.send({{"seq", 2}, {"material", {{"name", "white"}, {"baseColorFactor", {0.0, 0.8, 0.0, 1.0}}}}});
  auto [head2, img2] = ws.read_fresh_frame();
  EXPECT_EQ(head2["seq"], 2);
  auto green = pixel(img2, 48, 32);
  EXPECT_GT(green[1], 2 * green[0]);

  ws.send({{"seq", 3}, {"pick", {{"x", 16}, {"y", 32}}}});
  auto pick = ws.read_type("pick");
  EXPECT_EQ(pick["seq"], 3);
  EXPECT_EQ(pick["name"], "door");
  EXPECT_EQ(pick["material_name"], "blue paint");  // the variant in force
  EXPECT_FALSE(pick.contains("ms")) << "a new variant's first pick fetches its BVH from the render thread";
  ASSERT_TRUE(pick["position"].is_array());
  EXPECT_NEAR(pick["position"][2].get<double>(), 0.0, 1e-3);  // on the z = 0 plane
  EXPECT_LT(pick["position"][0].get<double>(), -0.05);       // the left part
  ASSERT_TRUE(pick["normal"].is_array());                     // the plane's, towards the camera
  EXPECT_NEAR(std::abs(pick["normal"][2].get<double>()), 1.0, 1e-3);
  ws.send({{"seq", 4}, {"pick", {{"x", 0}, {"y", 0}}}});
  auto miss = ws.read_type("pick");
  EXPECT_TRUE(miss.contains("ms")) << "later picks are answered on the session's strand: " << miss.dump();
  EXPECT_TRUE(miss["node"].is_null());
  EXPECT_TRUE(miss["position"].is_null());

  // Orbit, size and output change the frame; the header says what came.
  ws.send({{"seq", 5}, {"camera", {{"orbit", {{"yaw", 20}, {"pitch", 10}, {"distance", 4}}}}}, {"size", {{"width", 48}, {"height", 40}}}});
  auto [head5, img5] = ws.read_fresh_frame();
  EXPECT_EQ(head5["seq"], 5);
  EXPECT_EQ(head5["height"], 40);
  ws.send({{"seq", 6}, {"output", "depth"}});
  auto [head6, img6] = ws.read_fresh_frame();
  EXPECT_EQ(head6["format"], "exr");
  EXPECT_EQ(img6.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));
  ws.close();
}

// Changes faster than frames: intermediate states are skipped, the last frame shows the last one.
TEST(Stream, BurstsAreFoldedAndTheLastFrameShowsTheLastMessage) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id, 96));
  ws.read_fresh_frame();
  const int n = 40;
  for (int s = 1; s <= n; ++s)
    ws.send({{"seq", s}, {"camera", {{"orbit", {{"yaw", s * 3}, {"pitch", 5}, {"distance", 4}}}}}});
  int frames = 0;
  for (;;) {
    auto [head, img] = ws.read_fresh_frame();
    ++frames;
    ASSERT_LE(head["seq"].get<int>(), n);
    if (head["seq"] == n) break;
  }
  EXPECT_LT(frames, n) << "every intermediate state was rendered";
  ws.send({{"seq", n + 1}, {"variant", "blue"}});
  EXPECT_EQ(ws.read_fresh_frame().first["seq"], n + 1);
}

// Malformed messages get an error; the connection stays open and keeps serving.
TEST(Stream, MalformedMessagesAreAnsweredAndTheSessionLives) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id) + "&refine=1");  // each answer is read as the next message
  ws.read_fresh_frame();
  ws.send_text("not json");
  auto first = ws.read();
  ASSERT_TRUE(first.text) << "binary message after the first frame";
  EXPECT_EQ(first.json()["type"], "error") << first.data;
  ws.send({{"camera", {{"orbit", {{"yaw", 1}}}}}});  // no seq
  EXPECT_NE(ws.read_type("error")["detail"].get<std::string>().find("seq"), std::string::npos);
  ws.send({{"seq", 1}, {"bogus", 1}});
  EXPECT_NE(ws.read_type("error")["detail"].get<std::string>().find("bogus"), std::string::npos);
  ws.send({{"seq", 2}, {"variant", "purple"}});
  auto e = ws.read_type("error");
  EXPECT_EQ(e["seq"], 2);
  EXPECT_NE(e["detail"].get<std::string>().find("blue"), std::string::npos);  // lists the real ones
  ws.send({{"seq", 3}, {"camera", {{"eye", {1, 2}}, {"target", {0, 0, 0}}}}});
  ws.read_type("error");
  ws.send({{"seq", 4}, {"camera", {{"orbit", {{"yaw", 0}, {"pitch", 0}, {"distance", -1}}}}}});
  ws.read_type("error");
  ws.send({{"seq", 5}, {"material", {{"index", 99}, {"roughnessFactor", 0.5}}}});
  ws.read_type("error");
  ws.send({{"seq", 6}, {"size", {{"width", 100000}, {"height", 10}}}});
  ws.read_type("error");
  ws.send({{"seq", 7}, {"pick", {{"x", 640}, {"y", 0}}}});
  ws.read_type("error");
  ws.send_binary("\x01\x02");
  ws.read_type("error");
  ws.send({{"seq", 3}, {"variant", "blue"}});  // seq must increase
  ws.read_type("error");
  ws.send({{"seq", 8}, {"variant", "blue"}});
  EXPECT_EQ(ws.read_fresh_frame().first["seq"], 8);
  EXPECT_EQ(http("GET", "/v1/stream?scene=" + id).status, 426);  // not an upgrade
}

TEST(Stream, UnknownSceneIsRefusedBeforeTheUpgrade) {
  try {
    client::WsClient ws(port(), stream_target("0000000000000000000000000000000000000000"));
    FAIL() << "handshake accepted for a scene that does not exist";
  } catch (const boost::system::system_error&) {
  }
  EXPECT_EQ(health()["status"], "ok");
}

// Several sessions at once share the GPU: a busy one does not starve the others. Each session
// keeps at most one job queued, so while A keeps sending, B's change reaches its frame after at
// most a couple of A's frames.
TEST(Stream, SeveralSessionsAndFairness) {
  std::string id = store(configurator_scene());
  client::WsClient a(port(), stream_target(id, 128)), b(port(), stream_target(id, 64)), c(port(), stream_target(id, 64));
  a.read_fresh_frame();
  b.read_fresh_frame();
  c.read_fresh_frame();
  EXPECT_EQ(health()["streams"]["open"], 3);
  std::atomic<bool> stop{false};
  std::atomic<int> a_frames{0};
  // A keeps one change ahead of its frames: always something to render.
  std::thread busy([&] {
    int s = 0, seen = 0;
    a.send({{"seq", ++s}, {"camera", {{"orbit", {{"yaw", s}, {"pitch", 5}, {"distance", 4}}}}}});
    while (!stop) {
      a.send({{"seq", ++s}, {"camera", {{"orbit", {{"yaw", s}, {"pitch", 5}, {"distance", 4}}}}}});
      seen = a.read_fresh_frame().first["seq"];
      a_frames++;
    }
    while (seen != s) seen = a.read_fresh_frame().first["seq"];  // drain up to the frame of the last change
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (int s = 1; s <= 3; ++s) {
    int before = a_frames;
    b.send({{"seq", s}, {"variant", s % 2 ? "blue" : "factory"}});
    EXPECT_EQ(b.read_fresh_frame().first["seq"], s);
    EXPECT_LE(a_frames - before, 3) << "session B waited behind session A";
    c.send({{"seq", s}, {"camera", {{"orbit", {{"yaw", s * 10}, {"pitch", 0}, {"distance", 3}}}}}});
    EXPECT_EQ(c.read_fresh_frame().first["seq"], s);
  }
  stop = true;
  busy.join();
  a.close();
}

// A client that stops reading: the server renders no more than the frame it is writing and
// never queues more than one frame's messages for it; when the client reads again it gets
// the frame of its last message.
TEST(Stream, SlowReaderIsNotBuffered) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id, 256), 60000, 4096);
  ws.read_fresh_frame();
  uint64_t renders_before = health()["renders"];
  const int n = 60;
  for (int s = 1; s <= n; ++s) {
    ws.send({{"seq", s}, {"camera", {{"orbit", {{"yaw", s * 5}, {"pitch", 10}, {"distance", 4}}}}}});
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
  }
  uint64_t renders_during = uint64_t(health()["renders"]) - renders_before;
  EXPECT_LT(renders_during, uint64_t(n)) << "a frame per message although nobody read them";
  EXPECT_LE(health()["streams"]["pending_writes_max"].get<int>(), 2);
  int last = 0;
  while (last != n) last = ws.read_fresh_frame().first["seq"];
  EXPECT_EQ(last, n);
}

// A peer that goes silent (answers no ping) is closed after the idle timeout (1.5 s here).
TEST(Stream, SilentPeerIsClosedAfterTheIdleTimeout) {
  std::string id = store(configurator_scene(), idle_port());
  client::WsClient ws(idle_port(), stream_target(id), 10000);
  ws.read_fresh_frame();
  size_t open_before = health(idle_port())["streams"]["open"];
  std::this_thread::sleep_for(std::chrono::milliseconds(4000));  // not reading: no pong
  EXPECT_LT(health(idle_port())["streams"]["open"].get<size_t>(), open_before);
  EXPECT_THROW(
      {
        for (int i = 0; i < 10; ++i) ws.read();
      },
      boost::system::system_error);
}

TEST(Stream, NoValidationMessages) {
  EXPECT_EQ(health()["validation"]["messages"], 0);
  EXPECT_EQ(health()["validation"]["nonfinite_values"], 0);
}

// Under a GPU budget smaller than two scenes, the least recently used one is evicted and
// uploaded again on its next use; a scene a session streams stays resident.
TEST(SceneStore, LeastRecentlyUsedEvictionUnderABudgetAndPinning) {
  test::Daemon d({"--scene-gpu-budget-mb", "1"});  // the default scene alone takes about 1.2 MB
  auto call = [&](const std::string& method, const std::string& target, const std::string& body = "") {
    return client::http_request("127.0.0.1", d.port(), method, target, body, body.empty() ? "" : "model/gltf-binary");
  };
  auto uploads = [&](const std::string& id) { return json::parse(call("GET", "/v1/scenes/" + id).body)["gpu"]["uploads"].get<int>(); };
  auto resident = [&](const std::string& id) { return json::parse(call("GET", "/v1/scenes/" + id).body)["gpu"]["resident"].get<bool>(); };
  std::string id = json::parse(call("POST", "/v1/scenes", glb_string(configurator_scene())).body)["id"];
  ASSERT_EQ(call("GET", "/v1/render?scene=default&width=16&height=16").status, 200);
  ASSERT_EQ(call("GET", "/v1/render?scene=" + id + "&width=16&height=16").status, 200);
  EXPECT_FALSE(resident("default"));  // evicted to make room
  EXPECT_TRUE(resident(id));
  ASSERT_EQ(call("GET", "/v1/render?scene=default&width=16&height=16").status, 200);
  EXPECT_EQ(uploads("default"), 2);
  EXPECT_FALSE(resident(id));

  // Pinned by a stream: not evicted, and not deletable while streamed. (The default scene is
  // never deletable: 405.)
  client::WsClient ws(d.port(), "/v1/stream?scene=" + id + "&width=32&height=32&format=jpeg");
  ws.read_fresh_frame();
  ASSERT_EQ(call("GET", "/v1/render?scene=default&width=16&height=16").status, 200);
  EXPECT_TRUE(resident(id));
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + id).status, 409);
  EXPECT_EQ(json::parse(call("GET", "/v1/scenes/" + id).body)["gpu"]["pinned_by_sessions"], 1);
  EXPECT_EQ(call("DELETE", "/v1/scenes/default").status, 405);
  ws.close();
}

// SIGTERM while a stream is open and a frame may be in flight: the daemon exits cleanly.
TEST(Stream, ShutdownWithOpenStreamsIsClean) {
  test::Daemon d;
  client::WsClient ws(d.port(), "/v1/stream?scene=default&width=64&height=64&format=png");
  ws.read_fresh_frame();
  ws.send({{"seq", 1}, {"variant", "chrome"}});
  int status = d.stop();
  EXPECT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// One text message killed the process: "not JSON" quoted half of a character and dump() threw.
// Text that is UTF-8 but not a message gets an error; a text frame that is not UTF-8 fails the
// connection with 1007, as RFC 6455 (8.1) says, and the daemon goes on.
TEST(Stream, MessagesThatAreNotUtf8OrNotJsonAreAnswered) {
  std::string id = store(configurator_scene());
  {
    client::WsClient ws(port(), stream_target(id) + "&refine=1");  // each answer is read as the next message
    ws.read_fresh_frame();
    for (std::string bad : {std::string("\xc3\xa9"), std::string("{\"seq\":1,\"\xc3\xa9\":1}"), std::string("\xe2\x82\xac{")}) {
      ws.send_text(bad);
      auto m = ws.read();
      ASSERT_TRUE(m.text);
      auto j = json::parse(m.data, nullptr, false);
      ASSERT_FALSE(j.is_discarded()) << m.data;
      EXPECT_EQ(j["type"], "error");
    }
    ws.send({{"seq", 2}, {"variant", "blue"}});
    EXPECT_EQ(ws.read_fresh_frame().first["seq"], 2);
  }
  for (std::string bad : {std::string("\xc3"), std::string("\xff\xfe"), std::string("{\"seq\":1,\"\xff\":1}")}) {
    client::WsClient ws(port(), stream_target(id) + "&refine=1");
    ws.read_fresh_frame();
    ws.send_text(bad);
    EXPECT_THROW(ws.read(), boost::system::system_error);
    EXPECT_EQ(ws.close_reason().code, boost::beast::websocket::close_code::bad_payload);
  }
  EXPECT_EQ(health()["status"], "ok");
}

// --max-streams raced: with 4, twenty upgrades at once gave 17 sessions. The slot is now taken
// atomically at the upgrade.
TEST(Stream, MaxStreamsHoldsUnderConcurrentUpgrades) {
  test::Daemon d({"--max-streams", "4"});
  std::vector<std::unique_ptr<client::WsClient>> open(20);
  std::vector<std::thread> threads;
  std::atomic<int> accepted{0};
  for (int i = 0; i < 20; ++i)
    threads.emplace_back([&, i] {
      try {
        open[i] = std::make_unique<client::WsClient>(d.port(), "/v1/stream?scene=default&width=16&height=16&format=jpeg");
        ++accepted;
      } catch (const std::exception&) {
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_LE(accepted.load(), 4);
  EXPECT_GE(accepted.load(), 1);
  auto h = json::parse(client::http_request("127.0.0.1", d.port(), "GET", "/healthz", "", "").body);
  EXPECT_LE(h["streams"]["open"].get<int>(), 4);
}

// Idle means no client message: a peer that only answers pings (WsClient::read does) is closed
// after the idle timeout too (1.5 s here), and gives back its slot and its scene pin.
TEST(Stream, PeerThatOnlyAnswersPingsIsClosed) {
  std::string id = store(configurator_scene(), idle_port());
  client::WsClient ws(idle_port(), stream_target(id), 8000);
  ws.read_fresh_frame();
  EXPECT_THROW(
      {
        for (int i = 0; i < 10; ++i) ws.read();  // answers pings while it waits
      },
      boost::system::system_error);
  EXPECT_EQ(ws.close_reason().code, boost::beast::websocket::close_code::policy_error);
}

// Effects in stream messages ({"effects": {"ao": "ssao"}}, "quality"); the frame header says
// which ran.
TEST(Stream, EffectsMessagesAndTheFrameHeader) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id));
  auto [head0, img0] = ws.read_fresh_frame();
  EXPECT_EQ(head0["effects"], (json{{"aa", "fxaa"}, {"ao", "gtao-2x4-half"}, {"bounce", "probe-grid"}, {"ibl", "prefiltered"}, {"probes", "scene"}, {"shadows", "pcf"}}));
  ws.send({{"seq", 1}, {"effects", {{"ao", "ssao"}}}});
  auto [head1, img1] = ws.read_fresh_frame();
  EXPECT_EQ(head1["effects"], (json{{"aa", "fxaa"}, {"ao", "ssao"}, {"bounce", "probe-grid"}, {"ibl", "prefiltered"}, {"probes", "scene"}, {"shadows", "pcf"}}));
  ws.send({{"seq", 2}, {"quality", "off"}, {"effects", "ao:off"}});
  auto [head2, img2] = ws.read_fresh_frame();
  EXPECT_TRUE(head2["effects"].empty()) << head2.dump();
  ws.send({{"seq", 3}, {"effects", {{"ao", "bogus"}}}});
  auto err = ws.read_type("error");
  EXPECT_EQ(err["seq"], 3);
  EXPECT_NE(err.dump().find("hbao-8"), std::string::npos) << err.dump();
  ws.send({{"seq", 4}, {"effects", {{"ao", 3}}}});
  EXPECT_EQ(ws.read_type("error")["seq"], 4);
  // auto: back to the quality's rung (the page's menus send every effect, auto where untouched);
  // a budget, then budget_ms off: the quality's rungs again.
  ws.send({{"seq", 5}, {"quality", "balanced"}, {"effects", {{"ao", "auto"}, {"shadows", "hard"}}}});
  auto [head5, img5] = ws.read_fresh_frame();
  EXPECT_EQ(head5["effects"], (json{{"aa", "fxaa"}, {"ao", "gtao-2x4-half"}, {"bounce", "probe-grid"}, {"ibl", "prefiltered"}, {"probes", "scene"}, {"shadows", "hard"}})) << head5.dump();
  ws.send({{"seq", 6}, {"effects", {{"shadows", "auto"}}}, {"budget_ms", 0.001}});
  auto [head6, img6] = ws.read_fresh_frame();
  EXPECT_TRUE(head6["effects"].empty()) << head6.dump();  // nothing fits a microsecond
  ws.send({{"seq", 7}, {"budget_ms", "off"}});
  auto [head7, img7] = ws.read_fresh_frame();
  EXPECT_EQ(head7["effects"], head0["effects"]) << head7.dump();
  ws.close();
}

// {"ladder": {...}}: the ladder of an effect at the session's view, with a progress message
// after each step, then the result: every rung measured, the SVG chart and a heat map per rung.
// A bad ladder message is refused and the session goes on rendering.
TEST(Stream, TheLadderAtTheSessionsView) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id, 48));
  ws.read_fresh_frame();
  ws.send({{"seq", 1}, {"ladder", {{"effect", "ao"}, {"frames", 1}, {"truth", "model"}}}});
  std::vector<json> steps;
  json done;
  for (;;) {
    auto m = ws.read();
    if (!m.text) continue;
    json j = m.json();
    if (j["type"] == "ladder_progress") steps.push_back(j);
    if (j["type"] == "ladder" || j["type"] == "error") {
      done = j;
      break;
    }
  }
  ASSERT_EQ(done["type"], "ladder") << done.dump();
  EXPECT_EQ(done["seq"], 1);
  EXPECT_EQ(done["width"], 48);
  ASSERT_FALSE(done["rungs"].empty());
  ASSERT_EQ(steps.size(), done["rungs"].size() + 1);  // the reference, then each rung
  for (size_t i = 0; i < steps.size(); ++i) {
    EXPECT_EQ(steps[i]["done"], i + 1);
    EXPECT_EQ(steps[i]["total"], steps.size());
  }
  EXPECT_EQ(done["svg"].get<std::string>().rfind("<svg", 0), 0u);
  for (auto& r : done["rungs"]) {
    std::string map = done["heat_maps"].value(r["rung"].get<std::string>(), "");
    EXPECT_EQ(map.rfind("data:image/png;base64,iVBORw0KGgo", 0), 0u) << r["rung"];  // a PNG's signature
  }
  ws.send({{"seq", 2}, {"ladder", {{"effect", "nope"}}}});
  auto err = ws.read_type("error");
  EXPECT_EQ(err["seq"], 2);
  EXPECT_NE(err["detail"].get<std::string>().find("nope"), std::string::npos) << err.dump();
  ws.send({{"seq", 3}, {"ladder", {{"effect", "ao"}, {"frames", 0}}}});
  EXPECT_EQ(ws.read_type("error")["seq"], 3);
  ws.send({{"seq", 4}, {"camera", {{"orbit", {{"yaw", 10}, {"pitch", 10}, {"distance", 3}}}}}});
  auto [head, img] = ws.read_fresh_frame();
  EXPECT_EQ(head["seq"], 4);
  // A change and a refused ladder in one message: the error, and the frame of the change.
  ws.send({{"seq", 5}, {"camera", {{"orbit", {{"yaw", 20}, {"pitch", 10}, {"distance", 3}}}}}, {"ladder", {{"effect", "none"}}}});
  EXPECT_EQ(ws.read_type("error")["seq"], 5);
  EXPECT_EQ(ws.read_fresh_frame().first["seq"], 5);
  ws.close();
}

namespace {
// An equirectangular image as a Radiance HDR or OpenEXR file's bytes: `value` everywhere, and
// optionally one bad texel.
std::string environment_file(const char* ext, int w, int h, float value, int bad_x = -1, float bad = 0.0f) {
  std::vector<float> rgb(size_t(w) * h * 3, value);
  if (bad_x >= 0) rgb[size_t(bad_x) * 3] = bad;
  std::string path = std::string("/tmp/showroom_env_") + std::to_string(getpid()) + "." + ext;
  auto o = OIIO::ImageOutput::create(path);
  OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
  if (!o || !o->open(path, spec) || !o->write_image(OIIO::TypeDesc::FLOAT, rgb.data())) throw std::runtime_error("cannot write " + path);
  o->close();
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  return bytes;
}
}  // namespace

// POST /v1/environments: a content-hash id (201, then 200 for the same bytes), listed beside the
// built-in ones, rendered with (env=ID), described and deleted.
TEST(Environments, UploadListRenderDelete) {
  auto first = http("POST", "/v1/environments", environment_file("hdr", 64, 32, 0.25f), "image/vnd.radiance");
  ASSERT_EQ(first.status, 201) << first.body;
  json j = json::parse(first.body);
  std::string id = j["id"];
  EXPECT_EQ(j["width"], 64);
  EXPECT_GT(j["prefilter_ms"].get<double>(), 0.0);
  auto again = http("POST", "/v1/environments", environment_file("hdr", 64, 32, 0.25f), "image/vnd.radiance");
  EXPECT_EQ(again.status, 200);
  EXPECT_EQ(json::parse(again.body)["id"], id);
  auto exr = http("POST", "/v1/environments", environment_file("exr", 32, 16, 2.0f), "image/x-exr");
  ASSERT_EQ(exr.status, 201) << exr.body;
  std::string exr_id = json::parse(exr.body)["id"];
  EXPECT_NE(exr_id, id);

  json list = json::parse(http("GET", "/v1/environments").body);
  std::set<std::string> ids;
  for (auto& e : list) ids.insert(e["id"]);
  EXPECT_TRUE(ids.count("studio") && ids.count("none") && ids.count(id) && ids.count(exr_id)) << list.dump();
  EXPECT_EQ(http("GET", "/v1/environments/" + id).status, 200);
  EXPECT_EQ(http("GET", "/v1/environments/studio").status, 200);

  // A uniform environment behind the scene: the corner pixel is its radiance, tone-mapped.
  std::string scene = store(configurator_scene());
  auto dim = http("GET", "/v1/render?scene=" + scene + "&width=32&height=32&tonemap=linear&exposure=1&background=env&env=" + id);
  ASSERT_EQ(dim.status, 200) << dim.body;
  auto bright = http("GET", "/v1/render?scene=" + scene + "&width=32&height=32&tonemap=linear&exposure=1&background=env&env=" + exr_id);
  ASSERT_EQ(bright.status, 200) << bright.body;
  EXPECT_NEAR(pixel(dim.body, 0, 0)[1], 137, 3);  // sRGB of 0.25
  EXPECT_EQ(pixel(bright.body, 0, 0)[1], 255);
  auto missing = http("GET", "/v1/render?width=32&height=32&env=0123456789abcdef");
  EXPECT_EQ(missing.status, 404) << missing.body;

  EXPECT_EQ(http("DELETE", "/v1/environments/" + id).status, 204);
  EXPECT_EQ(http("DELETE", "/v1/environments/" + id).status, 404);
  EXPECT_EQ(http("GET", "/v1/render?width=32&height=32&env=" + id).status, 404);
  EXPECT_EQ(http("DELETE", "/v1/environments/studio").status, 405);
  EXPECT_EQ(http("DELETE", "/v1/environments/" + exr_id).status, 204);
}

// What is not an environment is refused with a reason, and the daemon keeps serving.
TEST(Environments, BadUploadsAreRefused) {
  auto nan = http("POST", "/v1/environments", environment_file("exr", 16, 8, 1.0f, 5, std::nanf("")), "image/x-exr");
  EXPECT_EQ(nan.status, 422) << nan.body;
  EXPECT_NE(nan.body.find("x=5, y=0"), std::string::npos) << nan.body;
  auto negative = http("POST", "/v1/environments", environment_file("exr", 16, 8, 1.0f, 3, -2.0f), "image/x-exr");
  EXPECT_EQ(negative.status, 422) << negative.body;
  EXPECT_EQ(http("POST", "/v1/environments", "#?RADIANCE\nnonsense", "image/vnd.radiance").status, 422);
  EXPECT_EQ(http("POST", "/v1/environments", "GIF89a....", "image/gif").status, 415);
  EXPECT_EQ(http("POST", "/v1/environments", "", "image/x-exr").status, 400);
  EXPECT_EQ(http("GET", "/v1/render?width=16&height=16&env=bad%20id").status, 400);
  EXPECT_EQ(http("GET", "/v1/render?width=16&height=16").status, 200);
}

// A stream holds the environment it renders with: DELETE is a 409 until it switches away.
TEST(Environments, StreamHoldsItsEnvironment) {
  auto up = http("POST", "/v1/environments", environment_file("hdr", 32, 16, 0.5f), "image/vnd.radiance");
  ASSERT_TRUE(up.status == 201 || up.status == 200) << up.body;
  std::string env = json::parse(up.body)["id"];
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id) + "&env=" + env);
  auto [head0, img0] = ws.read_fresh_frame();
  EXPECT_EQ(head0["type"], "frame");
  auto refused = http("DELETE", "/v1/environments/" + env);
  EXPECT_EQ(refused.status, 409) << refused.body;
  ws.send({{"seq", 1}, {"env", "studio"}, {"background", "color"}});
  auto [head1, img1] = ws.read_fresh_frame();
  EXPECT_EQ(head1["seq"], 1);
  EXPECT_EQ(http("DELETE", "/v1/environments/" + env).status, 204);
  ws.send({{"seq", 2}, {"env", env}});
  auto err = ws.read_type("error");
  EXPECT_EQ(err["seq"], 2);
  EXPECT_EQ(err["status"], 404) << err.dump();
  ws.close();
}

// A configurator repaints through the material message: clear coat and car-paint parameters
// change the frame like the other factors; values out of range are errors that name the key.
TEST(Stream, PaintMessagesChangeTheFrame) {
  std::string id = store(configurator_scene());
  client::WsClient ws(port(), stream_target(id));
  auto [head0, img0] = ws.read_fresh_frame();
  ws.send({{"seq", 1}, {"material", {{"name", "red paint"}, {"clearcoatFactor", 1.0}, {"clearcoatRoughnessFactor", 0.02}}}});
  auto [head1, img1] = ws.read_fresh_frame();
  EXPECT_EQ(head1["seq"], 1);
  EXPECT_NE(img1, img0);
  ws.send({{"seq", 2}, {"material", {{"name", "red paint"}, {"flipColor", {0.0, 0.0, 1.0}}, {"flipStrength", 1.0},
                                     {"flakeDensity", 0.5}, {"flakeSize", 0.01}}}});
  auto [head2, img2] = ws.read_fresh_frame();
  EXPECT_EQ(head2["seq"], 2);
  EXPECT_NE(img2, img1);
  ws.send({{"seq", 3}, {"material", {{"name", "red paint"}, {"clearcoatFactor", 2.0}}}});
  auto err = ws.read_type("error");
  EXPECT_EQ(err["seq"], 3);
  EXPECT_NE(err.dump().find("clearcoatFactor"), std::string::npos) << err.dump();
  ws.close();
}

namespace {
// The refinement tests' daemon: the default idle timeout, so that a session may rest.
test::Daemon& refine_daemon() {
  static test::Daemon d({"--max-streams", "8"});
  return d;
}
uint16_t refine_port() { return refine_daemon().port(); }
std::string refine_store(const test::GltfBuilder& b) {
  auto r = client::http_request("127.0.0.1", refine_port(), "POST", "/v1/scenes", glb_string(b), "model/gltf-binary");
  EXPECT_TRUE(r.status == 201 || r.status == 200) << r.body;
  return json::parse(r.body)["id"];
}
}  // namespace

// Progressive refinement: a session whose state rests gets the same view again with 4, then 16
// jittered samples (refine=16), the aa rung named in the header, and then nothing more.
TEST(Stream, RestedViewIsRefinedThenStops) {
  std::string id = refine_store(configurator_scene());
  // 3 s for each message: the first frame of a new scene state bakes the probe grid first.
  client::WsClient ws(refine_port(), stream_target(id, 64) + "&refine=16", 3000);
  auto [h1, i1] = ws.read_frame();
  EXPECT_EQ(h1["samples"], 1);
  EXPECT_EQ(h1["effects"]["aa"], "fxaa") << h1.dump();  // the quality level's, until refined
  std::string last = i1;
  for (int n : {4, 16}) {
    auto [h, img] = ws.read_frame();
    EXPECT_EQ(h["seq"], 0);
    EXPECT_EQ(h["samples"], n) << h.dump();
    EXPECT_EQ(h["effects"]["aa"], "samples-" + std::to_string(n)) << h.dump();
    std::set<std::string> names;
    for (auto& p : h["passes"]) names.insert(p["name"]);
    EXPECT_TRUE(names.count("aa.accumulate") && names.count("aa.resolve")) << h["passes"].dump();
    EXPECT_NE(img, last) << "a refined frame is another picture (its edges are filtered)";
    last = img;
  }
  // Done: picks spaced by 300 ms are each the next message (no refined frame comes between
  // them), and then nothing comes.
  for (int s = 1; s <= 3; ++s) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ws.send({{"seq", s}, {"pick", {{"x", 16}, {"y", 32}}}});
    auto m = ws.read();
    ASSERT_TRUE(m.text);
    EXPECT_EQ(m.json()["type"], "pick") << "the refinement did not stop at refine=16: " << m.data;
  }
  EXPECT_THROW(ws.read(), std::runtime_error) << "a message within 3 s: the refinement did not stop at refine=16";
}

// Refined frames carry every output: the colour accumulated, the others (here depth) as the
// pixel-centre sample gave them, the same in every frame of the view.
TEST(Stream, RefinedFramesKeepEveryOutput) {
  std::string id = refine_store(configurator_scene());
  client::WsClient ws(refine_port(), stream_target(id, 32, "exr") + "&output=color,depth&refine=16", 20000);
  auto channels = [](const std::string& image) {
    std::vector<unsigned char> bytes(image.begin(), image.end());
    OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
    auto in = OIIO::ImageInput::open("frame.exr", nullptr, &reader);
    if (!in) throw std::runtime_error("undecodable frame: " + OIIO::geterror());
    const auto& spec = in->spec();
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data());
    std::map<std::string, std::vector<float>> out;
    for (int c = 0; c < spec.nchannels; ++c)
      for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i) out[spec.channelnames[c]].push_back(px[i * spec.nchannels + c]);
    return out;
  };
  auto [h1, i1] = ws.read_frame();
  ASSERT_EQ(h1["format"], "exr");
  auto first = channels(i1);
  ASSERT_TRUE(first.count("Z") && first.count("R")) << "channels of the first frame";
  for (int n : {4, 16}) {
    auto [h, img] = ws.read_frame();
    EXPECT_EQ(h["samples"], n);
    auto c = channels(img);
    ASSERT_TRUE(c.count("Z")) << n << " samples: the depth layer is missing";
    EXPECT_EQ(c["Z"], first["Z"]) << n << " samples: depth is read at the pixel centre";
    EXPECT_NE(c["R"], first["R"]) << n << " samples: the colour is accumulated";
  }
}

// A path-traced view (quality=reference) at rest goes on adding samples to what it traced: each
// job as many again as the first frame, a frame when they have doubled (refine=4: 4, 8, 16
// samples), the noise estimate falling; then nothing. A camera move starts over.
TEST(Stream, PathTracedViewAddsSamplesWhileItRests) {
  std::string id = refine_store(configurator_scene());
  client::WsClient ws(refine_port(), stream_target(id, 32) + "&quality=reference&trace_samples=4&refine=4", 20000);
  auto traced = [](const json& h, const char* fact) { return std::stod(h["facts"].value(std::string("pathtrace.") + fact, "-1")); };
  auto [h1, i1] = ws.read_frame();
  ASSERT_EQ(traced(h1, "samples"), 4) << h1.dump();
  double noise = traced(h1, "noise");
  EXPECT_GT(noise, 0.0) << h1.dump();
  std::string last = i1;
  for (int n : {8, 16}) {
    auto [h, img] = ws.read_frame();
    EXPECT_EQ(h["seq"], 0);
    EXPECT_EQ(h["class"], "refine") << h.dump();
    EXPECT_EQ(traced(h, "samples"), n) << h.dump();
    EXPECT_EQ(traced(h, "added"), 4) << h.dump();
    EXPECT_LT(traced(h, "noise"), noise) << n << " samples: " << h.dump();  // the sums went on, not over
    noise = traced(h, "noise");
    EXPECT_NE(img, last);
    last = img;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ws.send({{"seq", 1}, {"pick", {{"x", 16}, {"y", 16}}}});
  auto m = ws.read();
  ASSERT_TRUE(m.text);
  EXPECT_EQ(m.json()["type"], "pick") << "the refinement did not stop at refine=4: " << m.data;
  ws.send({{"seq", 2}, {"camera", {{"orbit", {{"yaw", 20}, {"pitch", 5}, {"distance", 4}}}}}});
  json h;
  do h = ws.read_frame().first;
  while (h["seq"] != 2);
  EXPECT_EQ(traced(h, "samples"), 4) << h.dump();
  EXPECT_EQ(traced(ws.read_frame().first, "samples"), 8);
}

// refine=false (a message) stops a refinement where it is; any change starts over at one sample.
TEST(Stream, RefineFalseStopsAndAChangeStartsOver) {
  std::string id = refine_store(configurator_scene());
  client::WsClient ws(refine_port(), stream_target(id, 64) + "&refine=256", 20000);
  EXPECT_EQ(ws.read_frame().first["samples"], 1);
  EXPECT_EQ(ws.read_frame().first["samples"], 4);
  ws.send({{"seq", 1}, {"refine", false}});
  // At most the frame already under way (16) comes; then a change answers with one sample, and
  // nothing refines it.
  ws.send({{"seq", 2}, {"camera", {{"orbit", {{"yaw", 20}, {"pitch", 5}, {"distance", 4}}}}}});
  json h;
  do h = ws.read_frame().first;
  while (h["seq"] != 2);
  EXPECT_EQ(h["samples"], 1);
  // Refining, a 4-sample frame would come within these 300 ms; the next message is the pick's answer.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ws.send({{"seq", 3}, {"pick", {{"x", 16}, {"y", 32}}}});
  auto next = ws.read();
  ASSERT_TRUE(next.text);
  EXPECT_EQ(next.json()["type"], "pick") << "refined although refine was false: " << next.data;
  ws.send({{"seq", 4}, {"refine", 4}});  // refining again, without a new frame first
  h = ws.read_frame().first;
  EXPECT_EQ(h["seq"], 4);
  EXPECT_EQ(h["samples"], 4);
  ws.send({{"seq", 5}, {"refine", 5}});
  EXPECT_EQ(ws.read_type("error")["seq"], 5);
}

// A message in the middle of a refinement is answered with a one-sample frame after at most the
// sample being rendered, and a refining session delays another session's change by no more than
// that (each refinement job is one sample; the queue takes sessions in turn).
TEST(Stream, MessagesPreemptRefinement) {
  std::string id = refine_store(configurator_scene());
  client::WsClient r(refine_port(), stream_target(id, 128) + "&refine=256", 20000);
  client::WsClient m(refine_port(), stream_target(id, 128) + "&refine=1", 20000);
  json r1 = r.read_frame().first;
  json m1 = m.read_frame().first;
  json r4 = r.read_frame().first;
  ASSERT_EQ(r4["samples"], 4);
  double sample_ms = r4["render_ms"].get<double>() / 4;
  double frame_ms = m1["render_ms"].get<double>() + m1["encode_ms"].get<double>();
  using Clock = std::chrono::steady_clock;
  auto answered = [](client::WsClient& c, int seq) {
    auto t = Clock::now();
    json h;
    do h = c.read_frame().first;
    while (h["seq"] != seq);
    return std::pair{h, std::chrono::duration<double, std::milli>(Clock::now() - t).count()};
  };
  // The refining session itself (then it refines its new view).
  r.send({{"seq", 1}, {"camera", {{"orbit", {{"yaw", 30}, {"pitch", 5}, {"distance", 4}}}}}});
  auto [h, own] = answered(r, 1);
  EXPECT_EQ(h["samples"], 1) << "the answer to a change is a fresh frame, not a refinement of the old view";
  // The other session, while r refines.
  double worst_other = 0;
  for (int s = 1; s <= 3; ++s) {
    m.send({{"seq", s}, {"camera", {{"orbit", {{"yaw", 10 * s}, {"pitch", 5}, {"distance", 4}}}}}});
    auto [hm, ms] = answered(m, s);
    EXPECT_EQ(hm["samples"], 1);
    worst_other = std::max(worst_other, ms);
  }
  json later = r.read_frame().first;
  EXPECT_EQ(later["seq"], 1) << "a frame of the old view after the answer to the change";
  EXPECT_GE(later["samples"], 4) << "r went on refining meanwhile";
  std::printf("sample %.1f ms, frame %.1f ms: another session's change answered in %.1f ms (worst of 3), its own in %.1f ms\n",
              sample_ms, frame_ms, worst_other, own);
  // One sample in progress, then the frame itself; the slack is for loopback and scheduling on
  // a loaded 2-core machine (this is a bound, not a benchmark: showroom-bench measures it).
  double bound = sample_ms + frame_ms + 3 * (sample_ms + frame_ms) + 400;
  EXPECT_LT(worst_other, bound);
  EXPECT_LT(own, bound);
  r.close();
  m.close();
  json h2 = json::parse(client::http_request("127.0.0.1", refine_port(), "GET", "/healthz", "", "").body);
  EXPECT_EQ(h2["validation"]["messages"], 0);
  EXPECT_EQ(h2["validation"]["nonfinite_values"], 0);
}

// Streams are charged to the daemon's memory budget (--max-queue-mb): six 4096^2 refine=256 streams
// that never read took RSS from 0.75 to 5.2 GB. Here the budget is 12 MiB: a 256x256 stream's
// frame (9.75 MiB) fits, a second stream is refused at the upgrade, a larger size and the
// refinement's sums (2.5 MiB more) are refused with a message, an HTTP render still fits beside
// it, and what the session held comes back when it closes.
TEST(Stream, SessionsAreChargedToTheMemoryBudget) {
  test::Daemon d({"--max-queue-mb", "12", "--max-request-mb", "12"});
  auto call = [&](const std::string& method, const std::string& path, const std::string& body = "", const std::string& type = "") {
    return client::http_request("127.0.0.1", d.port(), method, path, body, type);
  };
  auto admitted = [&] { return json::parse(call("GET", "/healthz").body)["queue"]["admitted_bytes"].get<uint64_t>(); };
  auto up = call("POST", "/v1/scenes", glb_string(test::quad_scene()), "model/gltf-binary");
  ASSERT_EQ(up.status, 201) << up.body;
  const std::string target = "/v1/stream?scene=" + json::parse(up.body)["id"].get<std::string>() + "&width=256&height=256&refine=16";
  {
    client::WsClient ws(d.port(), target, 20000);
    auto [head, image] = ws.read_frame();
    EXPECT_EQ(head["samples"], 1);
    auto refused = ws.read_type("error");
    EXPECT_EQ(refused["status"], 503);
    EXPECT_NE(refused["detail"].get<std::string>().find("refinement refused"), std::string::npos) << refused.dump();
    EXPECT_GE(admitted(), 9u << 20);
    EXPECT_THROW(client::WsClient(d.port(), target, 20000), boost::system::system_error);
    ws.send({{"seq", 1}, {"size", {{"width", 320}, {"height", 320}}}});
    auto bigger = ws.read_type("error");
    EXPECT_EQ(bigger["seq"], 1);
    EXPECT_NE(bigger["detail"].get<std::string>().find("stays as it was"), std::string::npos) << bigger.dump();
    // A smaller size needs only what it takes, not its old frame's and its new one's at once.
    ws.send({{"seq", 2}, {"size", {{"width", 200}, {"height", 200}}}});
    auto smaller = ws.read_fresh_frame().first;
    EXPECT_EQ(smaller["seq"], 2);
    EXPECT_EQ(smaller["width"], 200);
    EXPECT_EQ(call("GET", "/v1/render?width=16&height=16").status, 200);
  }
  uint64_t after = 1;
  for (int i = 0; i < 100 && (after = admitted()) != 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(after, 0u);
  client::WsClient again(d.port(), target, 20000);  // its room is back
  EXPECT_EQ(again.read_frame().first["type"], "frame");
}

// A pick is a ray against the scene's BVH, yet it waited in the render queue behind the session's
// own refinement sample and every other session's job (a median of 495 ms at the defaults). It is
// answered on the session's strand now: here while another session refines at 256x256 and this
// one does too. The issue's bound, 20 ms, is generous (the figures are printed); each answer must
// also be the one the frame's view shows (the same as a queued pick's, Stream.FramesVariantsMaterialsAndPick).
namespace {
// An encoded frame's pixels, RGB, and its size.
struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};
Decoded decode(const std::string& image) {
  std::vector<unsigned char> bytes(image.begin(), image.end());
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  auto in = OIIO::ImageInput::open("frame.png", nullptr, &reader);
  if (!in) throw std::runtime_error("undecodable frame: " + OIIO::geterror());
  Decoded d{in->spec().width, in->spec().height, {}};
  d.rgb.resize(size_t(d.width) * d.height * 3);
  in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, d.rgb.data());
  return d;
}
}  // namespace

// interactive_ms: frames that answer camera moves render smaller when the full size costs more,
// upscaled on the GPU to the full size; the resting view then comes at full size (rendered again
// without refinement, refined with it). The upscaled frame looks like the full-size one.
TEST(Stream, CameraMovesRenderSmallerWithInteractiveMs) {
  client::WsClient ws(port(), "/v1/stream?scene=default&width=256&height=256&refine=false&interactive_ms=4", 20000);
  EXPECT_EQ(ws.read_frame().first["scale"], 1.0);  // the first frame: no move, and nothing measured yet
  json last;
  std::string scaled_image;
  for (int i = 1; i <= 4; ++i) {
    ws.send({{"seq", i}, {"camera", {{"orbit", {{"yaw", 30}, {"pitch", 10 + (i % 2) * 0.01}, {"distance", 4}}}}}});
    auto [head, image] = ws.read_fresh_frame();
    while (head["seq"] != i) std::tie(head, image) = ws.read_fresh_frame();  // a slow machine rested between messages
    EXPECT_EQ(head["width"], 256);
    last = head;
    scaled_image = image;
  }
  // A 256x256 frame takes longer than 4 ms on any device this runs on: the smallest scale, 1/4.
  EXPECT_EQ(last["scale"], 0.25) << last.dump();
  Decoded small = decode(scaled_image);
  EXPECT_EQ(small.width, 256);
  EXPECT_EQ(small.height, 256);
  // The view rests: a full-size frame of the same message comes next, at the refine class.
  auto [full_head, full_image] = ws.read_frame();
  EXPECT_EQ(full_head["seq"], 4);
  EXPECT_EQ(full_head["scale"], 1.0) << full_head.dump();
  EXPECT_EQ(full_head["class"], "refine");
  Decoded full = decode(full_image);
  ASSERT_EQ(full.rgb.size(), small.rgb.size());
  double diff = 0;
  for (size_t i = 0; i < full.rgb.size(); ++i) diff += std::abs(int(full.rgb[i]) - int(small.rgb[i]));
  diff /= double(full.rgb.size());
  std::printf("interactive_ms=4 at 256x256: scale %.3f, render %.1f ms against %.1f ms at full size; mean |difference| %.2f of 255\n",
              last["scale"].get<double>(), last["render_ms"].get<double>(), full_head["render_ms"].get<double>(), diff);
  EXPECT_LT(diff, 8.0) << "the upscaled frame is not the scene at a quarter of the resolution";
  EXPECT_GT(diff, 0.0) << "a quarter of the resolution cannot be the same image";
  // A budget the full size fits stays at full size.
  ws.send({{"seq", 5}, {"interactive_ms", 50000}});  // the session's, not the frame's: no frame
  ws.send({{"seq", 6}, {"camera", {{"orbit", {{"yaw", 40}, {"pitch", 10}, {"distance", 4}}}}}});
  EXPECT_EQ(ws.read_fresh_frame().first["scale"], 1.0);
  // With refinement, the rested view's refined frames are full-size.
  client::WsClient refined(port(), "/v1/stream?scene=default&width=128&height=128&refine=4&interactive_ms=2", 20000);
  refined.read_frame();
  refined.send({{"seq", 1}, {"camera", {{"orbit", {{"yaw", 10}, {"pitch", 10}, {"distance", 4}}}}}});
  EXPECT_LT(refined.read_fresh_frame().first["scale"].get<double>(), 1.0);
  auto [r4, r4_image] = refined.read_frame();
  EXPECT_EQ(r4["samples"], 4);
  EXPECT_EQ(r4["scale"], 1.0);
}

// A ladder is a sequence of slices (one render each; its reference's CPU rays on the queue's
// worker): a camera message that comes while one runs is answered between two of them, and the
// ladder still completes.
TEST(Stream, ACameraMessageIsAnsweredBetweenTheSlicesOfALadder) {
  client::WsClient ws(port(), "/v1/stream?scene=default&width=256&height=256&refine=false", 20000);
  ws.read_frame();
  std::atomic<bool> ladder_done{false};
  std::chrono::steady_clock::time_point ladder_end;
  client::HttpResponse ladder;
  auto ladder_start = std::chrono::steady_clock::now();
  std::thread t([&] {
    ladder = http("GET", "/v1/ladder?effect=shadows&width=256&height=256&frames=3&truth=model");
    ladder_end = std::chrono::steady_clock::now();
    ladder_done = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the ladder is under way
  bool running_at_send = !ladder_done;
  auto sent = std::chrono::steady_clock::now();
  ws.send({{"seq", 1}, {"camera", {{"orbit", {{"yaw", 25}, {"pitch", 10}, {"distance", 4}}}}}});
  auto [head, image] = ws.read_frame();
  auto framed = std::chrono::steady_clock::now();
  bool ladder_done_at_frame = ladder_done;
  t.join();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("camera message to frame during a shadows ladder at 256x256: %.1f ms (the frame's own render %.1f ms); ladder %.0f ms\n",
              ms(sent, framed), head["render_ms"].get<double>(), ms(ladder_start, ladder_end));
  ASSERT_TRUE(running_at_send) << "the ladder ended before the message was sent: nothing was measured";
  EXPECT_EQ(head["seq"], 1);
  EXPECT_FALSE(ladder_done_at_frame) << "the frame waited for the whole ladder";
  EXPECT_LT(framed, ladder_end);
  ASSERT_EQ(ladder.status, 200) << ladder.body;
  json l = json::parse(ladder.body);
  ASSERT_EQ(l["rungs"].size(), 5u) << ladder.body;
  for (auto& r : l["rungs"]) {
    EXPECT_GT(r["gpu_ms"]["median"].get<double>(), 0.0) << r.dump();
    EXPECT_LT(r["error"]["rmse"].get<double>(), 0.15) << r.dump();  // against the traced reference: close, not equal (vsm-soft 0.136 on the stage)
    EXPECT_GT(r["error"]["rmse"].get<double>(), 0.0) << r.dump();
  }
  EXPECT_GT(l["reference"]["ms"].get<double>(), 0.0);
}

TEST(Stream, PicksAreAnsweredWithoutWaitingForTheRenderThread) {
  client::WsClient busy(port(), "/v1/stream?scene=default&width=256&height=256&refine=256", 20000);
  busy.read_frame();
  client::WsClient ws(port(), "/v1/stream?scene=default&width=256&height=256&refine=256", 20000);
  ws.read_frame();
  // The busy session sends nothing else: a pick now and one at the end keep it from the idle
  // timeout while the other session's frames and refinements go first.
  busy.send({{"seq", 1}, {"pick", {{"x", 128}, {"y", 128}}}});
  std::vector<double> ms;
  for (int i = 1; i <= 10; ++i) {
    auto t = std::chrono::steady_clock::now();
    ws.send({{"seq", i}, {"pick", {{"x", 128}, {"y", 90 + 4 * i}}}});
    json p = ws.read_type("pick");
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count());
    EXPECT_EQ(p["seq"], i);
    EXPECT_TRUE(p.contains("ms")) << "answered through the render queue: " << p.dump();
  }
  std::sort(ms.begin(), ms.end());
  std::printf("pick round trips while two sessions refine at 256x256: median %.2f ms, max %.2f ms\n", ms[5], ms.back());
  EXPECT_LT(ms.back(), 20.0);
  // /metrics has their latency, and the frames' wait in the queue (the header says each one's).
  std::string metrics = http("GET", "/metrics").body;
  EXPECT_NE(metrics.find("showroom_pick_seconds_count"), std::string::npos);
  EXPECT_NE(metrics.find("showroom_queue_wait_seconds_count{via=\"stream\"}"), std::string::npos);
  auto [head, image] = ws.read_frame();
  EXPECT_GE(head["queue_ms"].get<double>(), 0.0) << head.dump();
  // The refinements went on meanwhile.
  busy.send({{"seq", 2}, {"pick", {{"x", 128}, {"y", 128}}}});
  EXPECT_GT(busy.read_frame().first["samples"].get<int>(), 1);
}
