// Authentication, roles, tenancy and browser origins, against the real daemon over loopback.
#include <gtest/gtest.h>

#include <fstream>
#include <mutex>
#include <thread>
#include <set>
#include <nlohmann/json.hpp>

#include "daemon.h"
#include "gltf_builder.h"
#include "hdr_file.h"
#include "http_client.h"
#include "raw_http.h"
#include "ws_client.h"

using namespace showroom;
using nlohmann::json;

namespace {
const std::string kRender = "render-token-0123456789", kUpload1 = "upload-token-one-0123456789",
                  kUpload2 = "upload-token-two-0123456789", kAdmin = "admin-token-0123456789";

test::Daemon& daemon_() {
  static test::Daemon d = [] {
    std::string path = ::testing::TempDir() + "/showroom_tokens";
    std::ofstream(path) << "# tokens for test_security\n"
                        << kRender << "\n"  // the default role: render
                        << kUpload1 << " upload\n"
                        << kUpload2 << " upload  # a second tenant\n"
                        << kAdmin << " admin\n";
    return test::Daemon({"--auth-token-file", path});
  }();
  return d;
}

client::HttpResponse call(const std::string& method, const std::string& target, const std::string& token,
                          const std::string& body = "", std::map<std::string, std::string> headers = {}) {
  if (!token.empty()) headers["Authorization"] = "Bearer " + token;
  return client::http_request("127.0.0.1", daemon_().port(), method, target, body, body.empty() ? "" : "model/gltf-binary", 60,
                              headers);
}

std::string glb(float z) {
  auto g = test::quad_scene(z).glb();
  return std::string(g.begin(), g.end());
}

bool lists(const client::HttpResponse& r, const std::string& id) {
  EXPECT_EQ(r.status, 200) << r.body;
  json list = json::parse(r.body);
  for (auto& s : list["scenes"])
    if (s["id"] == id) return true;
  return false;
}
}  // namespace

TEST(Security, HealthIsOpenAndSaysNoMoreThanTheDeviceName) {
  auto r = call("GET", "/healthz", "");
  ASSERT_EQ(r.status, 200);
  auto device = json::parse(r.body)["device"];
  EXPECT_FALSE(device["name"].get<std::string>().empty());
  EXPECT_EQ(device.size(), 1u) << device.dump();  // no driver or Vulkan version
}

TEST(Security, TokensAreRequiredAndChecked) {
  auto none = call("GET", "/v1/render?width=16&height=16", "");
  EXPECT_EQ(none.status, 401);
  EXPECT_EQ(none.header("www-authenticate").rfind("Bearer", 0), 0u) << none.header("www-authenticate");
  auto bad = call("GET", "/v1/render?width=16&height=16", "not-a-token-of-ours-at-all");
  EXPECT_EQ(bad.status, 401);
  EXPECT_NE(bad.header("www-authenticate").find("invalid_token"), std::string::npos);
  EXPECT_EQ(call("GET", "/v1/render?width=16&height=16", kRender + "x").status, 401);  // a prefix is not the token
  EXPECT_EQ(call("GET", "/v1/render?width=16&height=16", kRender).status, 200);
  EXPECT_EQ(call("GET", "/v1/scenes", "").status, 401);
  EXPECT_EQ(call("GET", "/", "").status, 200);  // the page itself holds nothing
  auto api = call("GET", "/v1/openapi.json", "");  // nor does the description of the API
  ASSERT_EQ(api.status, 200);
  EXPECT_EQ(json::parse(api.body)["openapi"], "3.1.0");
}

TEST(Security, RolesRenderUploadAdmin) {
  EXPECT_EQ(call("POST", "/v1/scenes", kRender, glb(0.1f)).status, 403);
  auto up = call("POST", "/v1/scenes", kUpload1, glb(0.1f));
  ASSERT_EQ(up.status, 201) << up.body;
  std::string id = json::parse(up.body)["id"];
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + id, kRender).status, 403);  // deleting needs the upload role
  EXPECT_EQ(call("GET", "/v1/device", kRender).status, 403);
  auto dev = call("GET", "/v1/device", kAdmin);
  ASSERT_EQ(dev.status, 200) << dev.body;
  EXPECT_TRUE(json::parse(dev.body).contains("driver_version"));
  auto del = call("DELETE", "/v1/scenes/default", kAdmin);
  EXPECT_EQ(del.status, 405);
  EXPECT_NE(del.header("allow").find("GET"), std::string::npos);
}

// A scene belongs to the tokens that uploaded it; for the others it does not exist.
TEST(Security, TenantsSeeTheirOwnScenes) {
  auto up = call("POST", "/v1/scenes", kUpload1, glb(0.2f));
  ASSERT_EQ(up.status, 201);
  std::string id = json::parse(up.body)["id"];
  EXPECT_TRUE(lists(call("GET", "/v1/scenes", kUpload1), id));
  EXPECT_TRUE(lists(call("GET", "/v1/scenes", kUpload1), "default"));  // shared
  EXPECT_FALSE(lists(call("GET", "/v1/scenes", kUpload2), id));
  EXPECT_TRUE(lists(call("GET", "/v1/scenes", kAdmin), id));  // an admin sees every tenant's
  EXPECT_EQ(call("GET", "/v1/scenes/" + id, kUpload2).status, 404);
  EXPECT_EQ(call("GET", "/v1/render?width=16&height=16&scene=" + id, kRender).status, 404);
  EXPECT_EQ(call("GET", "/v1/render?width=16&height=16&scene=" + id, kUpload1).status, 200);
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + id, kUpload2).status, 404);  // not its own: for it, none
  try {
    client::WsClient ws(daemon_().port(), "/v1/stream?scene=" + id + "&width=16&height=16&access_token=" + kUpload2);
    ADD_FAILURE() << "another tenant streamed the scene";
  } catch (const boost::system::system_error&) {
  }
  // The same bytes from the second tenant: new to it (201, not 200, which would tell it that
  // someone else has them), the same id, and its own from now on.
  auto again = call("POST", "/v1/scenes", kUpload2, glb(0.2f));
  EXPECT_EQ(again.status, 201);
  EXPECT_EQ(json::parse(again.body)["id"], id);
  EXPECT_TRUE(lists(call("GET", "/v1/scenes", kUpload2), id));
  EXPECT_EQ(call("POST", "/v1/scenes", kUpload2, glb(0.2f)).status, 200);
  // An uploader deletes its own: the other owner keeps it.
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + id, kUpload1).status, 204);
  EXPECT_FALSE(lists(call("GET", "/v1/scenes", kUpload1), id));
  EXPECT_TRUE(lists(call("GET", "/v1/scenes", kUpload2), id));
  // An admin deletes anyone's, for every owner.
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + id, kAdmin).status, 204);
  EXPECT_FALSE(lists(call("GET", "/v1/scenes", kUpload2), id));
  auto mine = call("POST", "/v1/scenes", kAdmin, glb(0.3f));
  ASSERT_EQ(mine.status, 201);
  EXPECT_EQ(call("DELETE", "/v1/scenes/" + json::parse(mine.body)["id"].get<std::string>(), kAdmin).status, 204);
}

// One tenant could lock every other out of environments until a restart: 16 slots shared by all,
// which an upload token filled; other tenants and admin got 507, the uploader could not delete its
// own (403) and admin could not see or delete them (404). Now: per-tenant quotas, the owner deletes
// its own, an admin lists (with the tenant) and deletes any, and a full store evicts from the
// tenant that holds the most. Scenes the same.
TEST(Security, TenantsHaveQuotasAndNoneLocksTheOthersOut) {
  std::string path = ::testing::TempDir() + "/showroom_tokens_quota";
  std::ofstream(path) << kUpload1 << " upload\n" << kUpload2 << " upload\n" << kAdmin << " admin\n";
  test::Daemon d({"--auth-token-file", path, "--tenant-max-environments", "2", "--max-environments", "3", "--tenant-max-scenes", "2"});
  auto at = [&](const std::string& method, const std::string& target, const std::string& token, const std::string& body = "",
                const std::string& type = "") {
    return client::http_request("127.0.0.1", d.port(), method, target, body, type, 60, {{"Authorization", "Bearer " + token}});
  };
  auto env = [&](const std::string& token, uint8_t m) {
    auto r = at("POST", "/v1/environments", token, test::radiance_hdr(16, 8, m), "image/vnd.radiance");
    EXPECT_TRUE(r.status == 201 || r.status == 200) << r.body;
    return r.status < 300 ? json::parse(r.body)["id"].get<std::string>() : std::string();
  };
  auto env_ids = [&](const std::string& token) {
    std::set<std::string> ids;
    for (auto& e : json::parse(at("GET", "/v1/environments", token).body))
      if (!e["builtin"].get<bool>()) ids.insert(e["id"]);
    return ids;
  };
  // Tenant one's third environment takes the place of its own oldest.
  std::string a = env(kUpload1, 100), b = env(kUpload1, 110), c = env(kUpload1, 120);
  EXPECT_EQ(env_ids(kUpload1), (std::set<std::string>{b, c}));
  // Tenant two is not locked out: the store is full at three, so the one that holds the most gives one.
  std::string x = env(kUpload2, 130), y = env(kUpload2, 140);
  EXPECT_EQ(env_ids(kUpload2), (std::set<std::string>{x, y}));
  EXPECT_EQ(env_ids(kUpload1), (std::set<std::string>{c}));
  // The owner deletes its own; another tenant cannot see it; an admin lists every one with its
  // tenant and deletes any.
  EXPECT_EQ(at("DELETE", "/v1/environments/" + c, kUpload2).status, 404);
  json all = json::parse(at("GET", "/v1/environments", kAdmin).body);
  size_t listed = 0;
  for (auto& e : all) {
    if (e["builtin"].get<bool>()) continue;
    ++listed;
    EXPECT_EQ(e["tenants"].size(), 1u) << e.dump();
  }
  EXPECT_EQ(listed, 3u);
  EXPECT_EQ(at("DELETE", "/v1/environments/" + c, kUpload1).status, 204);
  EXPECT_EQ(at("DELETE", "/v1/environments/" + x, kAdmin).status, 204);
  EXPECT_EQ(env_ids(kUpload2), (std::set<std::string>{y}));
  (void)a;

  // Scenes: past its quota a tenant's own oldest goes; the other tenant's stay.
  std::vector<std::string> ids;
  for (float z : {0.1f, 0.2f, 0.3f}) {
    auto r = at("POST", "/v1/scenes", kUpload1, glb(z), "model/gltf-binary");
    ASSERT_EQ(r.status, 201) << r.body;
    ids.push_back(json::parse(r.body)["id"]);
  }
  auto other = at("POST", "/v1/scenes", kUpload2, glb(0.4f), "model/gltf-binary");
  ASSERT_EQ(other.status, 201);
  auto has = [&](const std::string& token, const std::string& id) {
    json list = json::parse(at("GET", "/v1/scenes", token).body);
    for (auto& s : list["scenes"])
      if (s["id"] == id) return true;
    return false;
  };
  EXPECT_FALSE(has(kUpload1, ids[0]));
  EXPECT_TRUE(has(kUpload1, ids[1]) && has(kUpload1, ids[2]));
  EXPECT_TRUE(has(kUpload2, json::parse(other.body)["id"]));
  json scenes = json::parse(at("GET", "/v1/scenes", kAdmin).body)["scenes"];
  for (auto& s : scenes) EXPECT_TRUE(s.contains("tenants")) << s.dump();
}

// GET /metrics says what the daemon serves and how busy it is: a token of any role, a scraper's
// (metrics) the least, and that token does nothing else.
TEST(Security, MetricsNeedAToken) {
  std::string path = ::testing::TempDir() + "/showroom_tokens_metrics";
  const std::string scraper = "scrape-token-0123456789";
  std::ofstream(path) << scraper << " metrics\n" << kRender << "\n";
  test::Daemon d({"--auth-token-file", path});
  auto at = [&](const std::string& target, const std::string& token) {
    std::map<std::string, std::string> h;
    if (!token.empty()) h["Authorization"] = "Bearer " + token;
    return client::http_request("127.0.0.1", d.port(), "GET", target, "", "", 60, h);
  };
  EXPECT_EQ(at("/metrics", "").status, 401);
  auto m = at("/metrics", scraper);
  EXPECT_EQ(m.status, 200);
  EXPECT_NE(m.body.find("showroom_state"), std::string::npos);
  EXPECT_EQ(at("/metrics", kRender).status, 200);
  EXPECT_EQ(at("/v1/render?width=16&height=16", scraper).status, 403);
  EXPECT_EQ(at("/v1/scenes", scraper).status, 403);
  EXPECT_EQ(at("/healthz", "").status, 200);
}

// A browser cannot set Authorization on a WebSocket: the token may come as access_token.
TEST(Security, StreamsNeedAToken) {
  EXPECT_THROW(client::WsClient(daemon_().port(), "/v1/stream?scene=default&width=16&height=16"), boost::system::system_error);
  client::WsClient q(daemon_().port(), "/v1/stream?scene=default&width=16&height=16&access_token=" + kRender);
  EXPECT_EQ(q.read_fresh_frame().first["type"], "frame");
  client::WsClient h(daemon_().port(), "/v1/stream?scene=default&width=16&height=16", 60000, 0,
                     {{"Authorization", "Bearer " + kRender}});
  EXPECT_EQ(h.read_fresh_frame().first["type"], "frame");
}

// Origins: a page of another site may not open a stream, post or delete; the daemon's own page
// may; CORS headers go only to allowed origins.
TEST(Security, OriginsAreChecked) {
  std::string self = "http://127.0.0.1:" + std::to_string(daemon_().port());
  EXPECT_THROW(client::WsClient(daemon_().port(), "/v1/stream?scene=default&width=16&height=16&access_token=" + kRender, 60000, 0,
                                {{"Origin", "http://evil.example"}}),
               boost::system::system_error);
  client::WsClient ok(daemon_().port(), "/v1/stream?scene=default&width=16&height=16&access_token=" + kRender, 60000, 0,
                      {{"Origin", self}});
  EXPECT_EQ(ok.read_fresh_frame().first["type"], "frame");
  EXPECT_EQ(call("POST", "/v1/scenes", kUpload1, glb(0.4f), {{"Origin", "http://evil.example"}}).status, 403);
  auto get = call("GET", "/healthz", "", "", {{"Origin", "http://evil.example"}});
  EXPECT_EQ(get.status, 200);
  EXPECT_EQ(get.header("access-control-allow-origin"), "");

  test::Daemon open({"--allow-origin", "https://shop.example"});
  auto port = open.port();
  auto cors = client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 60, {{"Origin", "https://shop.example"}});
  EXPECT_EQ(cors.header("access-control-allow-origin"), "https://shop.example");
  auto other = client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 60, {{"Origin", "https://else.example"}});
  EXPECT_EQ(other.header("access-control-allow-origin"), "");
  auto pre = client::http_request("127.0.0.1", port, "OPTIONS", "/v1/scenes", "", "", 60,
                                  {{"Origin", "https://shop.example"}, {"Access-Control-Request-Method", "POST"}});
  EXPECT_EQ(pre.status, 204);
  EXPECT_NE(pre.header("access-control-allow-methods").find("POST"), std::string::npos);
  EXPECT_NE(pre.header("access-control-allow-headers").find("Authorization"), std::string::npos);
  // The daemon's own page stays allowed beside --allow-origin.
  std::string own = "http://127.0.0.1:" + std::to_string(port);
  auto same = client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 60,
                                   {{"Origin", own}, {"Host", "127.0.0.1:" + std::to_string(port)}});
  EXPECT_EQ(same.header("access-control-allow-origin"), own);
}

// DNS rebinding: a page of evil.example rebinds its name to 127.0.0.1 and calls the daemon as
// its own origin (same Host, same Origin). A daemon on loopback answers loopback names only.
TEST(Security, LoopbackDaemonAnswersLoopbackHostsOnly) {
  test::Daemon open;
  auto port = open.port();
  std::string evil = "evil.example:" + std::to_string(port);
  auto r = client::http_request("127.0.0.1", port, "GET", "/v1/scenes", "", "", 60, {{"Host", evil}});
  EXPECT_EQ(r.status, 403);
  EXPECT_NE(r.body.find("host-not-allowed"), std::string::npos) << r.body;
  auto post = client::http_request("127.0.0.1", port, "POST", "/v1/scenes", glb(0.5f), "model/gltf-binary", 60,
                                   {{"Host", evil}, {"Origin", "http://" + evil}});
  EXPECT_EQ(post.status, 403);
  for (std::string host : {"localhost:" + std::to_string(port), std::string("127.0.0.1"), "[::1]:" + std::to_string(port)})
    EXPECT_EQ(client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 60, {{"Host", host}}).status, 200) << host;
}

// Bodies are refused at the header: a client without a valid token never gets to send 3 MB.
TEST(Security, RefusedBeforeTheBody) {
  std::string head = "POST /v1/scenes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/gltf-binary\r\n"
                     "Content-Length: 3000000\r\nExpect: 100-continue\r\n\r\n";
  std::string reply = test::raw_exchange(daemon_().port(), head);
  EXPECT_EQ(reply.rfind("HTTP/1.1 401", 0), 0u) << reply;
  EXPECT_EQ(reply.find("100 Continue"), std::string::npos) << reply;
}

// --scene-dir: replicas that share the folder share the uploads and their tenants. A scene
// stored through one daemon renders, streams and deletes through another; a scene evicted from
// memory (--max-scenes) comes back from it; a file that is not what its name says, or a name that
// is not an id, is never read.
TEST(Security, ReplicasShareTheSceneFolder) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(::testing::TempDir()) / ("showroom_scene_dir_" + std::to_string(getpid()));
  fs::remove_all(dir);
  daemon_();  // writes the token file
  std::string tokens = ::testing::TempDir() + "/showroom_tokens";
  std::vector<std::string> flags{"--auth-token-file", tokens, "--scene-dir", dir.string(), "--quiet"};
  test::Daemon a(flags), b(flags);
  auto on = [](test::Daemon& d, const std::string& method, const std::string& target, const std::string& token,
               const std::string& body = "") {
    return client::http_request("127.0.0.1", d.port(), method, target, body, body.empty() ? "" : "model/gltf-binary", 60,
                                {{"Authorization", "Bearer " + token}});
  };
  auto up = on(a, "POST", "/v1/scenes", kUpload1, glb(0.25f));
  ASSERT_EQ(up.status, 201) << up.body;
  std::string id = json::parse(up.body)["id"];
  EXPECT_TRUE(fs::exists(dir / (id + ".scene")) && fs::exists(dir / (id + ".json")));

  std::string frame = "/v1/render?width=24&height=24&scene=" + id;
  auto from_a = on(a, "GET", frame, kUpload1), from_b = on(b, "GET", frame, kUpload1);
  ASSERT_EQ(from_b.status, 200) << from_b.body;
  EXPECT_EQ(from_a.body, from_b.body) << "the same scene, the same picture";
  EXPECT_EQ(on(b, "GET", "/v1/scenes/" + id, kUpload1).status, 200);
  EXPECT_EQ(on(b, "GET", frame, kUpload2).status, 404) << "another tenant's scene, through another replica";
  EXPECT_EQ(on(b, "GET", frame, kRender).status, 404);
  client::WsClient ws(b.port(), "/v1/stream?scene=" + id + "&width=16&height=16&access_token=" + kUpload1);
  EXPECT_EQ(ws.read_fresh_frame().first["type"], "frame");
  ws.close();

  // Named for an id but holding other bytes: not that scene. Not an id: no file is touched.
  std::string fake(40, 'a');
  std::ofstream(dir / (fake + ".scene"), std::ios::binary) << glb(0.5f);
  std::ofstream(dir / (fake + ".json")) << json{{"content_type", "model/gltf-binary"}, {"owners", json::array()}}.dump();
  EXPECT_EQ(on(b, "GET", "/v1/render?width=16&height=16&scene=" + fake, kAdmin).status, 404);
  EXPECT_EQ(on(b, "GET", "/v1/render?width=16&height=16&scene=..%2Fshowroom_tokens", kAdmin).status, 404);

  // Evicted from memory, back from the folder.
  test::Daemon c({"--auth-token-file", tokens, "--scene-dir", dir.string(), "--quiet", "--max-scenes", "2"});
  auto second = on(c, "POST", "/v1/scenes", kUpload1, glb(0.35f));  // the default scene and this one: id goes
  ASSERT_EQ(second.status, 201) << second.body;
  // Not in c's memory, yet listed (from the folder, "loaded": false) to its owner only.
  auto loaded = [&](const std::string& token) -> json {
    json list = json::parse(on(c, "GET", "/v1/scenes", token).body);
    for (auto& s : list["scenes"])
      if (s["id"] == id) return s["loaded"];
    return nullptr;
  };
  EXPECT_EQ(loaded(kUpload1), false);
  EXPECT_EQ(loaded(kUpload2), nullptr) << "another tenant's scene is not listed";
  EXPECT_EQ(on(c, "GET", frame, kUpload1).status, 200);
  EXPECT_EQ(loaded(kUpload1), true);

  // Deleted through b (an admin's own: deleting takes the admin role): gone from the folder, so a
  // replica that never held it answers 404.
  auto own = on(a, "POST", "/v1/scenes", kAdmin, glb(0.45f));
  ASSERT_EQ(own.status, 201) << own.body;
  std::string own_id = json::parse(own.body)["id"];
  EXPECT_EQ(on(b, "DELETE", "/v1/scenes/" + own_id, kAdmin).status, 204);
  EXPECT_FALSE(fs::exists(dir / (own_id + ".scene")) || fs::exists(dir / (own_id + ".json")));
  EXPECT_TRUE(fs::exists(dir / (id + ".scene"))) << "another tenant's scene stays";
  test::Daemon fresh(flags);
  EXPECT_EQ(on(fresh, "GET", "/v1/scenes/" + own_id, kAdmin).status, 404);
  EXPECT_EQ(on(fresh, "GET", frame, kUpload1).status, 200);
  // Held in memory by a replica that rendered it, then deleted through another: gone there too.
  auto held = on(a, "POST", "/v1/scenes", kAdmin, glb(0.55f));
  std::string held_id = json::parse(held.body)["id"];
  EXPECT_EQ(on(b, "GET", "/v1/render?width=16&height=16&scene=" + held_id, kAdmin).status, 200);
  EXPECT_EQ(on(a, "DELETE", "/v1/scenes/" + held_id, kAdmin).status, 204);
  EXPECT_EQ(on(b, "GET", "/v1/render?width=16&height=16&scene=" + held_id, kAdmin).status, 404);

  // The same files again in another container (a multipart body of another boundary) have the
  // same id: the folder keeps the bytes and type first stored, so every replica still reads it.
  auto part = [&](const std::string& boundary) {
    return "--" + boundary + "\r\nContent-Disposition: form-data; name=\"f\"; filename=\"quad.glb\"\r\n\r\n" + glb(0.65f) +
           "\r\n--" + boundary + "--\r\n";
  };
  auto first = client::http_request("127.0.0.1", a.port(), "POST", "/v1/scenes", part("first-boundary"),
                                    "multipart/form-data; boundary=first-boundary", 60, {{"Authorization", "Bearer " + kUpload1}});
  auto again = client::http_request("127.0.0.1", b.port(), "POST", "/v1/scenes", part("other-boundary"),
                                     "multipart/form-data; boundary=other-boundary", 60, {{"Authorization", "Bearer " + kUpload2}});
  ASSERT_EQ(first.status, 201) << first.body;
  ASSERT_EQ(again.status, 201) << again.body;
  std::string multi_id = json::parse(first.body)["id"];
  EXPECT_EQ(json::parse(again.body)["id"], multi_id);
  test::Daemon later(flags);
  EXPECT_EQ(on(later, "GET", "/v1/render?width=16&height=16&scene=" + multi_id, kUpload1).status, 200);
  EXPECT_EQ(on(later, "GET", "/v1/render?width=16&height=16&scene=" + multi_id, kUpload2).status, 200);
  fs::remove_all(dir);
}

// One tenant's burst does not hold another: tenant A queues 20 renders (twenty connections), then
// tenant B sends one. B's answer comes within two of A's, not after all twenty (it came after
// them: 2.67 s against 0.26 s alone). Each answer names its class.
// --tenant-max-queued: a tenant past its jobs of a class waiting is told 429 with Retry-After, while
// another tenant is still served; an admin sees the queue by class and tenant (GET /v1/queue).
TEST(Security, ATenantPastItsQueuedJobsIsToldToRetry) {
  std::string path = ::testing::TempDir() + "/showroom_tokens_queued";
  std::ofstream(path) << kUpload1 << " upload\n" << kUpload2 << " upload\n" << kAdmin << " admin\n";
  test::Daemon d({"--auth-token-file", path, "--queue", "32", "--tenant-max-queued", "3"});
  auto get = [&](const std::string& token, const std::string& target) {
    return client::http_request("127.0.0.1", d.port(), "GET", target, "", "", 120, {{"Authorization", "Bearer " + token}});
  };
  ASSERT_EQ(get(kUpload1, "/v1/render?width=128&height=128").status, 200);  // warm
  std::mutex mu;
  std::vector<client::HttpResponse> a;
  std::vector<std::thread> burst;
  for (int i = 0; i < 10; ++i)
    burst.emplace_back([&] {
      // 16 samples each (about 0.5 s here): the three waiting stay in the queue long enough for
      // the poll below to see them even on a loaded machine (at one sample, 35 ms each, it missed).
      auto r = get(kUpload1, "/v1/render?width=192&height=192&samples=16");
      std::lock_guard lock(mu);
      a.push_back(r);
    });
  json seen;
  for (int i = 0; i < 300 && seen.is_null(); ++i) {  // the queue as an admin sees it while A's burst waits
    auto q = get(kAdmin, "/v1/queue");
    ASSERT_EQ(q.status, 200) << q.body;
    json j = json::parse(q.body);
    if (j["classes"][0]["depth"].get<int>() >= 3) seen = j;
    else std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  auto b = get(kUpload2, "/v1/render?width=64&height=64");
  for (auto& t : burst) t.join();
  EXPECT_EQ(b.status, 200) << "another tenant is not held to A's limit: " << b.body;
  int ok = 0, refused = 0;
  for (auto& r : a) {
    if (r.status == 200) ++ok;
    if (r.status == 429) {
      ++refused;
      EXPECT_NE(r.body.find("--tenant-max-queued"), std::string::npos) << r.body;
      EXPECT_GE(std::stoi(r.header("retry-after")), 1);
    }
  }
  EXPECT_EQ(ok + refused, 10);
  EXPECT_GE(refused, 1) << "ten at once, three may wait and one run";
  EXPECT_GE(ok, 3);
  std::printf("tenant A's burst of 10 with --tenant-max-queued 3: %d answered, %d told 429\n", ok, refused);
  ASSERT_FALSE(seen.is_null()) << "the queue never showed three of A's jobs waiting";
  EXPECT_EQ(seen["tenant_limit"], 3);
  EXPECT_EQ(seen["classes"][0]["class"], "interactive");
  ASSERT_EQ(seen["classes"][0]["tenants"].size(), 1u) << seen.dump();
  EXPECT_LE(seen["classes"][0]["tenants"][0]["depth"].get<int>(), 3) << seen.dump();
  EXPECT_GE(seen["classes"][0]["tenants"][0]["oldest_wait_ms"].get<double>(), 0.0);
  // The queue is the admins': a tenant's token does not see the others'.
  EXPECT_EQ(get(kUpload1, "/v1/queue").status, 403);
}

TEST(Security, TenantsTakeTurnsInTheRenderQueue) {
  std::string path = ::testing::TempDir() + "/showroom_tokens_turns";
  std::ofstream(path) << kUpload1 << " upload\n" << kUpload2 << " upload\n";
  test::Daemon d({"--auth-token-file", path, "--queue", "32"});
  auto render = [&](const std::string& token, const std::string& query) {
    return client::http_request("127.0.0.1", d.port(), "GET", "/v1/render?" + query, "", "", 120,
                                {{"Authorization", "Bearer " + token}});
  };
  ASSERT_EQ(render(kUpload1, "width=128&height=128").status, 200);  // warm
  std::mutex mu;
  std::vector<std::chrono::steady_clock::time_point> a_done;
  std::vector<std::thread> burst;
  for (int i = 0; i < 20; ++i)
    burst.emplace_back([&] {
      auto r = render(kUpload1, "width=128&height=128");
      std::lock_guard lock(mu);
      EXPECT_EQ(r.status, 200) << r.body;
      a_done.push_back(std::chrono::steady_clock::now());
    });
  for (int i = 0; i < 200; ++i) {  // until most of the burst is queued
    auto h = client::http_request("127.0.0.1", d.port(), "GET", "/healthz", "", "");
    if (json::parse(h.body)["queue"]["depth"].get<int>() >= 12) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  auto sent = std::chrono::steady_clock::now();
  auto b = render(kUpload2, "width=128&height=128");
  auto answered = std::chrono::steady_clock::now();
  for (auto& t : burst) t.join();
  EXPECT_EQ(b.status, 200);
  EXPECT_EQ(b.header("x-showroom-class"), "interactive");
  int between = 0;
  for (auto t : a_done) between += t > sent && t < answered;
  EXPECT_LE(between, 2) << "of tenant A's renders were answered between tenant B's request and its answer";
  std::printf("tenant B's render, sent behind a burst of 20: %d of A's answered before it\n", between);
  // The class a request asks for: a reference rung or more than 16 samples is batch, and a client may lower its own.
  EXPECT_EQ(render(kUpload2, "width=16&height=16&effects=ao:reference&ao_rays=4").header("x-showroom-class"), "batch");
  EXPECT_EQ(render(kUpload2, "width=16&height=16&samples=64").header("x-showroom-class"), "batch");
  EXPECT_EQ(render(kUpload2, "width=16&height=16&priority=batch").header("x-showroom-class"), "batch");
  EXPECT_EQ(render(kUpload2, "width=16&height=16&samples=16").header("x-showroom-class"), "interactive");
  EXPECT_EQ(render(kUpload2, "width=16&height=16&priority=fast").status, 400);
}
