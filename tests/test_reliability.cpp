// Every request is answered and none can kill the daemon or grow its memory: the defects of
// "Every request answered, no request can kill the daemon, memory stays flat", each reproduced
// against the real daemon over loopback (validation layer on).
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <zip.h>

#include <boost/asio.hpp>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cache_dir.h"
#include "daemon.h"
#include "gltf_builder.h"
#include "http_client.h"
#include "raw_http.h"
#include "render_queue.h"
#include "routes.h"
#include "scene_archive.h"
#include "text.h"
#include "ws_client.h"

using namespace showroom;
using client::http_request;
using nlohmann::json;

namespace {
test::Daemon& daemon_() {
  static test::Daemon d({"--max-body-bytes", "4000000", "--header-timeout-ms", "1500"});
  return d;
}
client::HttpResponse call(const std::string& method, const std::string& target, const std::string& body = "",
                          const std::string& type = "", uint16_t port = 0) {
  return http_request("127.0.0.1", port ? port : daemon_().port(), method, target, body, type, 60);
}
std::string str(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }

// A problem+json answer with this status whose body is valid JSON.
void expect_problem(const client::HttpResponse& r, int status, const std::string& needle = "") {
  EXPECT_EQ(r.status, status) << r.body;
  EXPECT_EQ(r.header("content-type"), "application/problem+json") << r.body;
  json j = json::parse(r.body, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << "not JSON: " << protocol::printable(r.body);
  EXPECT_EQ(j["status"], status);
  if (!needle.empty()) EXPECT_NE(j["detail"].get<std::string>().find(needle), std::string::npos) << j.dump();
}

void expect_still_serving(uint16_t port = 0) {
  auto h = call("GET", "/healthz", "", "", port);
  ASSERT_EQ(h.status, 200);
  EXPECT_EQ(json::parse(h.body)["status"], "ok");
}

std::string raw_exchange(const std::string& bytes, uint16_t port = 0) {
  return test::raw_exchange(port ? port : daemon_().port(), bytes);
}

// What jobs note, in the order they ran (any thread).
struct RunOrder {
  std::mutex mu;
  std::vector<std::string> names;
  void note(std::string name) {
    std::lock_guard lock(mu);
    names.push_back(std::move(name));
  }
  std::string text() {
    std::lock_guard lock(mu);
    std::string t;
    for (auto& n : names) t += n + " ";
    return t;
  }
  ptrdiff_t at(const std::string& name) {
    std::lock_guard lock(mu);
    return std::find(names.begin(), names.end(), name) - names.begin();
  }
};
vk::ContextOptions validated() {
  vk::ContextOptions o;
  o.validation = true;
  return o;
}
}  // namespace

// One GET killed the process: the detail echoed an invalid UTF-8 byte and dump() threw on an
// I/O thread. Through the render thread (scene=, variant=) the same throw dropped the connection.
TEST(Reliability, InvalidUtf8InTheQueryIsA400) {
  for (const char* target : {"/v1/render?width=%ff", "/v1/render?format=%c3", "/v1/render?output=%ff", "/v1/render?%ff=1",
                             "/v1/render?scene=%ff", "/v1/render?variant=%ff", "/v1/scenes/%ff", "/v1/stream?scene=%ff",
                             "/v1/render?width%00=8"}) {
    SCOPED_TRACE(target);
    auto r = call("GET", target);
    EXPECT_GE(r.status, 400);
    EXPECT_LT(r.status, 500);
    expect_problem(r, r.status);
  }
  std::string reply = raw_exchange("GET /\xff HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 404", 0), 0u) << protocol::printable(reply);
  EXPECT_TRUE(protocol::valid_utf8(reply.substr(reply.find("\r\n\r\n")))) << protocol::printable(reply);
  expect_still_serving();
}

// 59 of 100 random 4 KiB bodies dropped the connection unanswered. Now each gets a 4xx with
// valid JSON: random bytes, random bytes behind a glTF header, and behind a JSON brace.
TEST(Reliability, RandomBodiesAreAnsweredWithValidProblems) {
  std::mt19937 rng(8);
  for (int i = 0; i < 100; ++i) {
    std::string body(4096, '\0');
    for (char& c : body) c = char(rng());
    if (i % 3 == 1) body.replace(0, 12, std::string("glTF\x02\x00\x00\x00\x00\x10\x00\x00", 12));
    if (i % 3 == 2) body[0] = '{';
    auto r = call("POST", "/v1/render?width=16&height=16", body, i % 2 ? "model/gltf-binary" : "application/octet-stream");
    ASSERT_GE(r.status, 400) << i;
    ASSERT_LT(r.status, 500) << i << ": " << protocol::printable(r.body);
    ASSERT_FALSE(json::parse(r.body, nullptr, false).is_discarded()) << i;
  }
  expect_still_serving();
}

TEST(Reliability, MultipartFilenameThatIsNotUtf8) {
  std::string boundary = "b0undary";
  std::string body = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"scene\"; filename=\"sc\xff\xfe.gltf\"\r\n\r\n" +
                     test::quad_scene().gltf() + "\r\n--" + boundary + "\r\nContent-Disposition: form-data; name=\"x\"; filename=\"\xc3\"\r\n\r\nzz\r\n--" +
                     boundary + "--\r\n";
  auto r = call("POST", "/v1/render?width=16&height=16", body, "multipart/form-data; boundary=" + boundary);
  EXPECT_LT(r.status, 500) << protocol::printable(r.body);
  EXPECT_FALSE(json::parse(r.status == 200 ? "{}" : r.body, nullptr, false).is_discarded());
  expect_still_serving();
}

// A chunked body with a bad chunk size got no answer.
TEST(Reliability, BadChunkSizesAre400) {
  for (const char* size : {"ZZZ", "-5"}) {
    std::string reply = raw_exchange(std::string("POST /v1/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/gltf-binary\r\n"
                                                 "Transfer-Encoding: chunked\r\n\r\n") + size + "\r\nabc\r\n0\r\n\r\n");
    EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << size << ": " << reply;
  }
  expect_still_serving();
}

// 405 says what is allowed; HEAD is GET without the body; OPTIONS lists the methods.
TEST(Reliability, AllowHeadAndOptions) {
  auto d = call("DELETE", "/v1/render");
  expect_problem(d, 405);
  EXPECT_NE(d.header("allow").find("GET"), std::string::npos);
  EXPECT_NE(d.header("allow").find("POST"), std::string::npos);
  auto get = call("GET", "/healthz"), head = call("HEAD", "/healthz");
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.body.empty());
  EXPECT_EQ(head.header("content-type"), "application/json");
  EXPECT_GT(std::stoul(head.header("content-length")), 0u);
  auto o = call("OPTIONS", "/v1/scenes");
  EXPECT_EQ(o.status, 204);
  EXPECT_NE(o.header("allow").find("POST"), std::string::npos);
  auto del_default = call("DELETE", "/v1/scenes/default");
  expect_problem(del_default, 405);
  EXPECT_EQ(del_default.header("allow").find("DELETE"), std::string::npos) << del_default.header("allow");
}

// Every route of the table answers OPTIONS with the methods the table gives it, on an id of its
// own and on a built-in one.
TEST(Reliability, OptionsAnswersWhatTheRouteTableAllows) {
  for (const protocol::RouteSpec& r : protocol::routes()) {
    std::vector<std::string> paths;
    std::string path = r.path;
    if (auto brace = path.find("{id}"); brace != std::string::npos) {
      paths.push_back(path.substr(0, brace) + "some-id");
      for (const char* b : r.builtin_ids) paths.push_back(path.substr(0, brace) + b);
    } else {
      paths.push_back(path);
      for (const char* a : r.aliases) paths.push_back(a);
    }
    for (const std::string& p : paths) {
      auto o = call("OPTIONS", p);
      EXPECT_EQ(o.status, 204) << p;
      EXPECT_EQ(o.header("allow"), protocol::match_route(p)->allow()) << p;
    }
  }
  expect_problem(call("OPTIONS", "/v1/nothing-here"), 404);
}

// A cross-site form can send these two without a preflight; no scene comes as one.
TEST(Reliability, FormAndTextBodiesAreNotScenes) {
  std::string glb = str(test::quad_scene().glb());
  for (const char* type : {"application/x-www-form-urlencoded", "text/plain", "text/plain; charset=utf-8"}) {
    expect_problem(call("POST", "/v1/scenes", glb, type), 415, "cross-site");
    expect_problem(call("POST", "/v1/render", glb, type), 415, "cross-site");
  }
  EXPECT_EQ(call("POST", "/v1/render?width=16&height=16", glb, "model/gltf-binary").status, 200);
}

// Estimated before the work: 4096x4096 with all 12 outputs peaked at 8.7 GB; it is refused at
// once with a detail naming the frame. A zip of zeros may not inflate beyond the body limit.
TEST(Reliability, RequestsOverTheMemoryBudgetAre413) {
  auto r = call("GET", "/v1/render?width=4096&height=4096&output=color,depth,position,normal,albedo,emission,roughness,metallic,"
                       "diffuse,specular,material_id,node_id");
  expect_problem(r, 413, "4096x4096 frame");
  EXPECT_NE(r.body.find("--max-request-mb"), std::string::npos);
  EXPECT_EQ(r.header("server-timing"), "");  // nothing ran

  // 8 MB of zeros in a zip (the test daemon takes 4 MB bodies).
  auto b = test::quad_scene();
  std::string gltf = b.gltf(), zeros(8 << 20, '\0');
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &err);
  zip_source_keep(src);
  zip_t* z = zip_open_from_source(src, ZIP_TRUNCATE, &err);
  zip_file_add(z, "scene.gltf", zip_source_buffer(z, gltf.data(), gltf.size(), 0), 0);
  zip_file_add(z, "zeros.bin", zip_source_buffer(z, zeros.data(), zeros.size(), 0), 0);
  ASSERT_EQ(zip_close(z), 0);
  zip_source_open(src);
  zip_source_seek(src, 0, SEEK_END);
  std::string body(size_t(zip_source_tell(src)), '\0');
  zip_source_seek(src, 0, SEEK_SET);
  zip_source_read(src, body.data(), zip_int64_t(body.size()));
  zip_source_close(src);
  zip_source_free(src);
  ASSERT_LT(body.size(), 4000000u);
  expect_problem(call("POST", "/v1/render", body, "application/zip"), 413, "inflates");
  expect_still_serving();
}

TEST(Reliability, PerRequestLimitIsAFlag) {
  test::Daemon d({"--max-request-mb", "64"});
  expect_problem(call("GET", "/v1/render?width=1024&height=1024&output=position,normal,diffuse", "", "", d.port()), 413,
                 "1024x1024 frame");
  EXPECT_EQ(call("GET", "/v1/render?width=64&height=64", "", "", d.port()).status, 200);
}

// The render queue counts the bytes of the jobs it admitted: with one job of 5 MB running, a
// second of 5 MB passes an 8 MB limit and is refused; a job alone is always admitted.
TEST(RenderQueue, AdmittedBytesAreBounded) {
  server::RenderQueue q(validated(), 8);
  q.set_memory_limit(8 << 20);
  q.wait_ready();
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::promise<void> started;
  using Admit = server::RenderQueue::Admit;
  ASSERT_EQ(q.admit([&, gate](Renderer&) { started.set_value(), gate.wait(); }, 5 << 20), Admit::ok);
  started.get_future().wait();
  EXPECT_EQ(q.admit([](Renderer&) {}, 5 << 20), Admit::memory);
  EXPECT_EQ(q.admit([](Renderer&) {}, 2 << 20), Admit::ok);
  EXPECT_EQ(q.admitted_bytes(), uint64_t(7 << 20));
  release.set_value();
  q.stop();
  EXPECT_EQ(q.admitted_bytes(), 0u);
  server::RenderQueue alone(validated(), 8);
  alone.set_memory_limit(1 << 20);
  alone.wait_ready();
  EXPECT_EQ(alone.admit([](Renderer&) {}, 64 << 20), Admit::ok);
}

// What a job hands on with then() (encoding) runs off the render thread, which takes the next
// job meanwhile; at most kFollowUpsInFlight follow-ups exist, past that the render thread waits;
// a job's admitted bytes are held until its follow-up has run.
TEST(RenderQueue, FollowUpsOverlapTheNextJobAndAreBounded) {
  server::RenderQueue q(validated(), 16);
  q.wait_ready();
  ASSERT_EQ(server::RenderQueue::kFollowUpsInFlight, 2u);
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::atomic<int> started{0}, done{0};
  std::atomic<bool> on_render_thread{false};
  std::atomic<std::thread::id> render_thread{};
  for (int i = 0; i < 4; ++i)
    ASSERT_EQ(q.admit(
                  [&, gate](Renderer&) {
                    render_thread = std::this_thread::get_id();
                    started++;
                    q.then([&, gate] {
                      on_render_thread = on_render_thread || std::this_thread::get_id() == render_thread;
                      gate.wait();
                      done++;
                    });
                  },
                  1 << 20),
              server::RenderQueue::Admit::ok);
  // Jobs 0 and 1 handed their follow-ups on and job 2 waits in then(): job 3 has not started.
  for (int i = 0; i < 200 && started < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(started.load(), 3);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(started.load(), 3);
  EXPECT_EQ(done.load(), 0);
  EXPECT_EQ(q.admitted_bytes(), uint64_t(4 << 20));  // two in follow-ups, one running, one queued
  release.set_value();
  q.stop();
  EXPECT_EQ(done.load(), 4);
  EXPECT_FALSE(on_render_thread.load());
  EXPECT_EQ(q.admitted_bytes(), 0u);
}

// The queue is not FIFO: the highest class first; within a class tenants take turns, then a
// tenant's clients; then the oldest. Here one gate job holds the render thread while the rest queue.
TEST(RenderQueue, ClassesThenTenantsThenClientsTakeTurns) {
  server::RenderQueue q(validated(), 32);
  q.wait_ready();
  using server::JobClass;
  std::promise<void> release, started;
  std::shared_future<void> gate = release.get_future().share();
  ASSERT_TRUE(q.try_push([&, gate](Renderer&) { started.set_value(), gate.wait(); }));
  started.get_future().wait();
  RunOrder order;
  auto job = [&](std::string name, JobClass cls, std::string tenant, uint64_t client) {
    ASSERT_TRUE(q.try_push([&, name](Renderer&) { order.note(name); }, nullptr, {cls, tenant, client}));
  };
  job("A-batch", JobClass::batch, "A", 9);
  job("A-refine", JobClass::refine, "A", 8);
  job("A1-first", JobClass::interactive, "A", 1);
  job("A1-second", JobClass::interactive, "A", 1);
  job("A1-third", JobClass::interactive, "A", 1);
  job("A2", JobClass::interactive, "A", 2);
  job("B", JobClass::interactive, "B", 1);
  release.set_value();
  q.stop();
  EXPECT_EQ(order.names, (std::vector<std::string>{"A1-first", "B", "A2", "A1-second", "A1-third", "A-refine", "A-batch"}));
}

// Aging: a batch job under a steady stream of interactive ones (each 100 ms, one always queued)
// still runs, after about two age steps (kAgeStep, 2 s each), while the stream goes on.
TEST(RenderQueue, BatchIsNotStarvedByInteractiveWork) {
  server::RenderQueue q(validated(), 32);
  q.wait_ready();
  using server::JobClass;
  std::atomic<bool> feeding{true}, batch_ran{false};
  std::atomic<int> interactive_done{0};
  auto start = std::chrono::steady_clock::now();
  double batch_at = -1;
  std::thread feeder([&] {
    while (feeding) {
      if (q.depth() < 2)
        q.try_push([&](Renderer&) { std::this_thread::sleep_for(std::chrono::milliseconds(100)), ++interactive_done; }, nullptr,
                   {JobClass::interactive, "t", 1});
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the stream is under way
  ASSERT_TRUE(q.try_push(
      [&](Renderer&) {
        batch_at = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        batch_ran = true;
      },
      nullptr, {JobClass::batch, "t", 2}));
  for (int i = 0; i < 120 && !batch_ran; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  bool ran_while_fed = batch_ran.load();
  feeding = false;
  feeder.join();
  q.stop();
  EXPECT_TRUE(ran_while_fed) << "the batch job waited out 12 s of interactive work";
  std::printf("a batch job behind a steady interactive stream ran after %.2f s (%d interactive jobs ran)\n", batch_at - 0.3,
              interactive_done.load());
}

// Aging never lets lower-class work take two turns while interactive clients wait: after an aged
// job, every client waiting in the interactive class goes once.
TEST(RenderQueue, AnAgedJobIsFollowedByEveryInteractiveClientWaiting) {
  server::RenderQueue q(validated(), 32);
  q.wait_ready();
  using server::JobClass;
  RunOrder order;
  auto job = [&](std::string name) { return [&, name](Renderer&) { order.note(name); }; };
  std::atomic<bool> hold{true};
  ASSERT_TRUE(q.try_push([&](Renderer&) { while (hold) std::this_thread::sleep_for(std::chrono::milliseconds(5)); }, nullptr,
                         {JobClass::interactive, "t", 99}));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the blocker runs
  auto long_ago = std::chrono::steady_clock::now() - std::chrono::seconds(10);  // aged past every class
  for (int b = 0; b < 3; ++b) ASSERT_TRUE(q.try_push(job("b" + std::to_string(b)), nullptr, {JobClass::batch, "t", uint64_t(10 + b), long_ago}));
  for (int i = 1; i <= 3; ++i) ASSERT_TRUE(q.try_push(job("i" + std::to_string(i)), nullptr, {JobClass::interactive, "t", uint64_t(i)}));
  hold = false;
  q.stop();
  // An aged job first (it was queued first), then the three interactive clients, then the next.
  EXPECT_EQ(order.text(), "b0 i1 i2 i3 b1 b2 ") << "between two aged turns every waiting interactive client has one";
}

// RenderQueue::again: a long job is a sequence of slices with other jobs between them, its bytes
// admitted throughout; work handed beside runs on the CPU worker (another thread, at nice
// kWorkerNice) while the render thread takes other jobs; stop() waits for the job to come back.
TEST(RenderQueue, ASlicedJobLetsOthersRunBetweenItsSlices) {
  server::RenderQueue q(validated(), 32);
  q.wait_ready();
  using server::JobClass;
  RunOrder order;
  auto note = [&](std::string what) { order.note(std::move(what)); };
  std::atomic<int> slices{0};
  std::atomic<bool> beside_other_thread{false}, beside_niced{false};
  std::atomic<uint64_t> admitted_beside{0};
  std::thread::id render_thread;
  auto beside_done = std::make_shared<std::atomic<bool>>(false);
  ASSERT_EQ(q.admit(
                [&](Renderer&) {
                  render_thread = std::this_thread::get_id();
                  int k = ++slices;
                  note("slice " + std::to_string(k));
                  std::this_thread::sleep_for(std::chrono::milliseconds(40));
                  if (k == 2)
                    return q.again([&] {
                      beside_other_thread = std::this_thread::get_id() != render_thread;
                      errno = 0;
                      beside_niced = getpriority(PRIO_PROCESS, 0) == server::RenderQueue::kWorkerNice;
                      admitted_beside = q.admitted_bytes();
                      std::this_thread::sleep_for(std::chrono::milliseconds(300));
                      note("beside");
                    });
                  if (k < 4) q.again();
                },
                1000, nullptr, {JobClass::batch, "a", 1}),
            server::RenderQueue::Admit::ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the first slice runs
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(q.try_push([&, i](Renderer&) { note("interactive " + std::to_string(i)); }, nullptr, {JobClass::interactive, "b", 2}));
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
  }
  q.stop();  // runs out: the job on the worker comes back first
  EXPECT_EQ(slices.load(), 4);
  EXPECT_TRUE(beside_other_thread);
  EXPECT_TRUE(beside_niced);
  EXPECT_EQ(admitted_beside.load(), 1000u) << "a sliced job's bytes stay admitted between its slices";
  EXPECT_EQ(q.admitted_bytes(), 0u);
  std::string seen = order.text();
  auto at = [&](const std::string& s) { return order.at(s); };
  // Interactive work came between the slices, and while the worker had the job.
  EXPECT_LT(at("interactive 0"), at("slice 3")) << seen;
  EXPECT_LT(at("interactive 2"), at("slice 4")) << seen;
  EXPECT_LT(at("interactive 1"), at("beside")) << seen;
  EXPECT_LT(at("beside"), at("slice 3")) << seen;
}

// --max-connections: beyond it a connection is answered 503 and closed; when the held ones go,
// the daemon serves again.
TEST(Reliability, ConnectionLimit) {
  test::Daemon d({"--max-connections", "4", "--header-timeout-ms", "20000"});
  boost::asio::io_context ioc;
  std::vector<std::unique_ptr<boost::asio::ip::tcp::socket>> held;
  for (int i = 0; i < 4; ++i) {
    held.push_back(std::make_unique<boost::asio::ip::tcp::socket>(ioc));
    held.back()->connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // all four accepted
  auto over = call("GET", "/healthz", "", "", d.port());
  EXPECT_EQ(over.status, 503);
  EXPECT_EQ(over.header("retry-after"), "1");
  held.clear();
  for (int i = 0; i < 50 && call("GET", "/healthz", "", "", d.port()).status != 200; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto h = json::parse(call("GET", "/healthz", "", "", d.port()).body);
  EXPECT_EQ(h["status"], "ok");
  EXPECT_GE(h["connections"]["refused"].get<int>(), 1);
}

// Under ulimit -n 64 with 120 connections held, the accept loop spun at full CPU and /healthz
// timed out. The limit now follows RLIMIT_NOFILE and a failing accept backs off.
TEST(Reliability, FewDescriptorsDoNotMakeTheAcceptLoopSpin) {
  test::Daemon d({"--max-connections", "1000"}, 64);
  boost::asio::io_context ioc;
  std::vector<std::unique_ptr<boost::asio::ip::tcp::socket>> held;
  for (int i = 0; i < 120; ++i) {
    held.push_back(std::make_unique<boost::asio::ip::tcp::socket>(ioc));
    boost::system::error_code ec;
    held.back()->connect({boost::asio::ip::make_address("127.0.0.1"), d.port()}, ec);
  }
  long before = d.cpu_ticks();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  long spent = d.cpu_ticks() - before;
  EXPECT_LT(spent, 40) << "CPU ticks in 2 s with 120 connections held";  // a spinning loop takes ~200
  auto busy = call("GET", "/healthz", "", "", d.port());  // answered, if only with a 503
  EXPECT_TRUE(busy.status == 200 || busy.status == 503) << busy.status;
  held.clear();
  client::HttpResponse h;
  for (int i = 0; i < 100 && h.status != 200; ++i) {
    h = call("GET", "/healthz", "", "", d.port());
    if (h.status != 200) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(h.status, 200);
  EXPECT_LE(json::parse(h.body)["connections"]["limit"].get<int>(), 32);
}

// SIGTERM drains: renders in flight and queued finish and are answered, streams get close 1001
// (going away), and the process exits 0.
TEST(Reliability, SigtermDrains) {
  test::Daemon d;
  client::WsClient ws(d.port(), "/v1/stream?scene=default&width=32&height=32&format=jpeg", 20000);
  ws.read_fresh_frame();
  std::vector<std::future<int>> renders;
  for (int i = 0; i < 3; ++i)
    renders.push_back(std::async(std::launch::async, [&d] {
      return http_request("127.0.0.1", d.port(), "GET", "/v1/render?width=256&height=256", "", "", 60).status;
    }));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // sent and queued
  auto stopped = std::async(std::launch::async, [&d] { return d.stop(); });
  for (auto& r : renders) EXPECT_EQ(r.get(), 200);
  boost::beast::websocket::close_reason reason;
  try {
    for (int i = 0; i < 20; ++i) ws.read();
    ADD_FAILURE() << "the stream was not closed";
  } catch (const boost::system::system_error&) {
    reason = ws.close_reason();
  }
  EXPECT_EQ(reason.code, boost::beast::websocket::close_code::going_away) << reason.reason;
  int status = stopped.get();
  EXPECT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// Long work is stopped at its next slice (a sample of the frame: about 1.5 s here), not run to its
// end: a client that hangs up cancels its render (three abandoned renders held the render thread
// for minutes, and a 16x16 render sent next had no answer in 600 s); SIGTERM exits 0 within the
// drain timeout plus a slice, though a 256-sample render runs (it kept the process 45-85 s past it);
// --max-request-s bounds a request that nobody abandons (503 time-limit).
// Clients that leave take their queued jobs with them, in every class: an interactive render, a
// ladder (batch) and a refining stream (refine), all queued behind a long reference render whose
// client leaves too. The cancelled jobs go first and end at once, so the queue is empty right after.
TEST(Reliability, QueuedJobsOfEveryClassGoWithTheirClient) {
  test::Daemon d({"--max-request-s", "120"});
  boost::asio::io_context ioc;  // before the sockets: they go first
  auto sent = [&](const std::string& target) {
    auto sock = std::make_unique<boost::asio::ip::tcp::socket>(ioc);
    sock->connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
    boost::asio::write(*sock, boost::asio::buffer("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    return sock;
  };
  auto depth = [&] { return json::parse(call("GET", "/healthz", "", "", d.port()).body)["queue"]["depth"].get<int>(); };
  // Two streams, open before the long work: one refining (a sample a job), one that will move.
  // The refining one at 256x256, so that its 256 samples outlast the long render's CPU rays (at
  // 64x64 they were all done by then once the shadow maps were kept: issue 40).
  auto refining = std::make_unique<client::WsClient>(d.port(), "/v1/stream?scene=default&width=256&height=256&refine=256", 60000);
  refining->read_frame();
  auto moving = std::make_unique<client::WsClient>(d.port(), "/v1/stream?scene=default&width=64&height=64&refine=false", 60000);
  moving->read_frame();
  // Minutes of work: its CPU rays on the worker, then its 256 samples in one slice (a CPU
  // reference's staged image is one per effect, so they are not cut).
  auto running = sent("/v1/render?width=128&height=128&quality=reference&samples=256");
  bool traced = false;
  for (int i = 0; i < 1000; ++i) {  // until the rays were traced and the render thread is on the samples
    json q = json::parse(call("GET", "/v1/queue", "", "", d.port()).body);
    traced = traced || q["on_cpu_worker"] == 1;
    if (traced && q["on_cpu_worker"] == 0 && q["running"].is_object() && q["running"]["for_ms"].get<double>() > 300) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(traced) << "the reference's rays were never on the CPU worker";
  moving->send({{"seq", 1}, {"camera", {{"orbit", {{"yaw", 40}, {"pitch", 10}, {"distance", 4}}}}}});  // interactive
  auto interactive = sent("/v1/render?width=64&height=64");
  auto batch = sent("/v1/ladder?effect=ao&width=64&height=64&truth=model");
  int waiting = 0;
  for (int i = 0; i < 100 && (waiting = depth()) < 4; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_GE(waiting, 4) << "a render, a ladder, a stream frame and a refinement sample wait behind the long render";
  refining.reset();  // every client leaves
  moving.reset();
  interactive.reset();
  batch.reset();
  running.reset();
  auto gone = std::chrono::steady_clock::now();
  int left = waiting;
  for (int i = 0; i < 500 && (left = depth()) > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - gone).count();
  EXPECT_EQ(left, 0) << "jobs of clients that left are still queued";
  std::printf("%d jobs of every class queued behind a long render: the queue emptied %.2f s after their clients left\n", waiting, s);
  EXPECT_GE(json::parse(call("GET", "/healthz", "", "", d.port()).body)["cancelled"].get<int>(), 3);
  EXPECT_EQ(http_request("127.0.0.1", d.port(), "GET", "/v1/render?width=16&height=16", "", "", 30).status, 200);
}

TEST(Reliability, LongWorkStopsAtTheNextSlice) {
  // The path tracer at 900 samples of 8 bounces at 128x128 (about 10 s on the CPU worker, which
  // stops between blocks of pixels when the job is cancelled), then 256 renders of the frame. A
  // job parked on the worker, or between its slices, when the drain deadline passes runs once more,
  // cancelled, and answers; it was dropped unanswered like a job that never ran.
  const std::string long_render = "/v1/render?width=128&height=128&quality=reference&trace_samples=900&samples=256";
  test::Daemon d({"--drain-timeout-s", "2", "--max-request-s", "120"});
  {  // Sent, then abandoned.
    boost::asio::io_context ioc;
    boost::asio::ip::tcp::socket sock(ioc);
    sock.connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
    boost::asio::write(sock, boost::asio::buffer("GET " + long_render + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  }
  // Answered after the slice the abandoned render was in, well inside the client's 30 s.
  auto small = http_request("127.0.0.1", d.port(), "GET", "/v1/render?width=16&height=16", "", "", 30);
  EXPECT_EQ(small.status, 200);
  EXPECT_EQ(json::parse(call("GET", "/healthz", "", "", d.port()).body)["cancelled"], 1);

  // SIGTERM while a long render runs: the render is answered (503, shutting down) and the process exits 0.
  auto running = std::async(std::launch::async, [&] {
    try {
      return http_request("127.0.0.1", d.port(), "GET", long_render, "", "", 60);
    } catch (const std::exception&) {
      return client::HttpResponse{};
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  auto t = std::chrono::steady_clock::now();
  int status = d.stop();
  double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_LT(waited, 2.0 + 15.0) << "s from SIGTERM to exit; the drain timeout is 2 s";
  std::printf("SIGTERM to exit with a 256-sample render running: %.2f s (--drain-timeout-s 2)\n", waited);
  expect_problem(running.get(), 503, "shutting down");

  // Nobody abandons it, but it takes longer than the daemon allows a request.
  test::Daemon limited({"--max-request-s", "3"});
  auto over = http_request("127.0.0.1", limited.port(), "GET", long_render, "", "", 60);
  expect_problem(over, 503, "--max-request-s");
  EXPECT_NE(over.body.find("time-limit"), std::string::npos) << over.body;
  EXPECT_EQ(call("GET", "/v1/render?width=16&height=16", "", "", limited.port()).status, 200);
}

// Memory came back never: about 5.6 MB per frame (lavapipe compiled a shader variant at every
// bind of a branch-feeding uniform buffer and leaked it). 40 more small frames after a warm-up
// must not grow the daemon by more than the noise.
TEST(Reliability, MemoryStaysFlat) {
  for (int i = 0; i < 10; ++i) ASSERT_EQ(call("GET", "/v1/render?width=32&height=32").status, 200);
  long before = daemon_().rss_kb();
  for (int i = 0; i < 40; ++i) ASSERT_EQ(call("GET", "/v1/render?width=32&height=32").status, 200);
  long grown = daemon_().rss_kb() - before;
  EXPECT_LT(grown, 20 * 1024) << "KiB grown over 40 renders";
}

TEST(Reliability, NoValidationMessages) {
  auto v = json::parse(call("GET", "/healthz").body)["validation"];
  EXPECT_EQ(v["messages"], 0);
  EXPECT_EQ(v["nonfinite_values"], 0);
}

// --cache-dir (issue 40): made where it is asked for, with the pipeline cache and Mesa's shaders
// inside; by default under $XDG_CACHE_HOME; none at all for "none"; and a folder that cannot be
// made (under a regular file) is no cache with a reason, never a failed start. (A foreign or
// broken pipelines.bin is ignored: GraphGpu.PipelineCacheFileIsWrittenAndReadBack.)
TEST(Reliability, TheCacheFolderIsMadeOrDoneWithout) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(::testing::TempDir()) / "showroom-cache-test";
  fs::remove_all(root);
  server::CacheDir asked = server::make_cache_dir((root / "asked").string());
  EXPECT_EQ(asked.dir, (root / "asked").string());
  EXPECT_TRUE(fs::is_directory(asked.shader_cache));
  EXPECT_EQ(asked.pipeline_cache, (root / "asked" / "pipelines.bin").string());
  EXPECT_TRUE(asked.problem.empty());

  EXPECT_TRUE(server::make_cache_dir("none").dir.empty());
  EXPECT_TRUE(server::make_cache_dir("none").problem.empty());

  const char* old = std::getenv("XDG_CACHE_HOME");
  const std::string saved = old ? old : "";
  setenv("XDG_CACHE_HOME", (root / "xdg").c_str(), 1);
  server::CacheDir fallback = server::make_cache_dir("");
  if (old) setenv("XDG_CACHE_HOME", saved.c_str(), 1);
  else unsetenv("XDG_CACHE_HOME");
  EXPECT_EQ(fallback.dir, (root / "xdg" / "showroom").string());

  std::ofstream(root / "a-file") << "not a folder";
  server::CacheDir blocked = server::make_cache_dir((root / "a-file" / "cache").string());
  EXPECT_TRUE(blocked.dir.empty());
  EXPECT_TRUE(blocked.pipeline_cache.empty());
  EXPECT_NE(blocked.problem.find("cannot be made"), std::string::npos) << blocked.problem;
  fs::remove_all(root);
}

// Replicas read the shared folder while another writes it: an upload is read whole or not at
// all, never a part (its bytes are written first, its record, which makes them readable, last;
// each under a temporary name, then renamed). A writer stores uploads of 4 MiB while two
// readers, other SceneArchive objects on the folder as other daemons are, load every id in a
// loop. Fails when the record goes first (tried: 14 torn reads).
TEST(Reliability, AnUploadIsReadWholeOrNotAtAllWhileItIsWritten) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(::testing::TempDir()) / ("showroom_archive_race_" + std::to_string(getpid()));
  fs::remove_all(dir);
  constexpr int kUploads = 24;
  std::vector<std::string> ids, bodies;
  for (int i = 0; i < kUploads; ++i) {
    char id[41];
    std::snprintf(id, sizeof id, "%040x", 0xabc000 + i);
    ids.push_back(id);
    bodies.push_back(std::string(4 << 20, char('a' + i % 26)) + std::to_string(i));
  }
  server::SceneArchive writer(dir);
  std::atomic<bool> done{false};
  std::atomic<int> missing{0}, whole{0}, torn{0};
  auto read = [&] {
    server::SceneArchive reader(dir);
    while (!done) {
      for (int i = 0; i < kUploads; ++i) {
        bool recorded = reader.record(ids[i]).has_value();
        auto up = reader.load(ids[i]);
        if (recorded && !up) ++torn;  // a record whose bytes were not (all) there: a 404 for a stored scene
        else if (!up) ++missing;
        else if (up->bytes == bodies[i] && up->content_type == "model/gltf-binary") ++whole;
        else ++torn;
      }
    }
  };
  std::thread r1(read), r2(read);
  for (int i = 0; i < kUploads; ++i) writer.save(ids[i], "model/gltf-binary", bodies[i], "tenant-" + std::to_string(i % 3));
  done = true;
  r1.join(), r2.join();
  EXPECT_EQ(torn, 0) << "a reader saw a part of an upload";
  EXPECT_GT(missing, 0) << "the readers never looked before an upload was stored: the race was not run";
  EXPECT_GT(whole, 0) << "the readers never found an upload stored";
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << "a temporary file was left: " << e.path();
  fs::remove_all(dir);
}
