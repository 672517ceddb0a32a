// showroom-batch: the manifest's checks (every refusal names its key, before anything renders),
// its schema against the parser, and the tool run as a CI job would run it: images, report.json,
// junit.xml, goldens written, matched, and differing (exit 1 with a heat map), a job that cannot
// render (exit 2), and the same picture twice from the same device (identical bytes); and with
// --server, through a real daemon, the same images as in-process.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/effect_param.h"
#include "daemon.h"
#include "gltf_builder.h"
#include "http_client.h"
#include "manifest.h"
#include "options.h"

using namespace showroom;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("showroom_batch_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }
std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// What ManifestError says for a manifest text in folder `dir`; "" when it is accepted.
std::string refusal(const fs::path& dir, const json& m, bool allow_outside = false) {
  try {
    batch::parse_manifest(m.dump(), dir / "manifest.json", allow_outside);
    return "";
  } catch (const batch::ManifestError& e) {
    return e.what();
  }
}

// A part of two colours with a variant: "door" red, blue under "blue".
test::GltfBuilder part() {
  test::GltfBuilder b;
  int p = b.floats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  auto mat = [](const char* name, json color) {
    return json{{"name", name}, {"pbrMetallicRoughness", {{"baseColorFactor", color}, {"metallicFactor", 0}, {"roughnessFactor", 0.5}}}};
  };
  b.j["materials"] = {mat("red", {0.8, 0.02, 0.02, 1}), mat("blue", {0.02, 0.05, 0.8, 1})};
  b.mesh(p, n, b.indices({0, 1, 2, 0, 2, 3}), 0);
  b.j["meshes"][0]["primitives"][0]["extensions"] = {{"KHR_materials_variants", {{"mappings", {{{"material", 1}, {"variants", {0}}}}}}}};
  b.j["extensions"] = {{"KHR_materials_variants", {{"variants", {{{"name", "blue"}}}}}}};
  b.j["extensionsUsed"] = {"KHR_materials_variants"};
  b.scene({b.node({{"name", "door"}, {"mesh", 0}})});
  return b;
}

struct ToolRun {
  int status = -1;
  std::string err;
};
// Runs showroom-batch with `args` (stderr captured), as a CI step would.
ToolRun batch_tool(const std::string& args, const fs::path& dir) {
  fs::path log = dir / "stderr.txt";
  std::string cmd = std::string(SHOWROOM_BATCH_PATH) + " " + args + " 2>" + log.string();
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, read(log)};
}

}  // namespace

TEST(Manifest, RefusalsNameTheKey) {
  fs::path dir = temp_dir("refusals");
  auto g = part().glb();
  std::ofstream(dir / "part.glb", std::ios::binary).write(reinterpret_cast<const char*>(g.data()), std::streamsize(g.size()));
  json ok = {{"scenes", {{"part", "part.glb"}}}, {"jobs", {{{"name", "a"}, {"scene", "part"}}}}};
  EXPECT_EQ(refusal(dir, ok), "");
  auto with = [&](auto edit) {
    json m = ok;
    edit(m);
    return refusal(dir, m);
  };
  EXPECT_NE(with([](json& m) { m["job"] = 1; }).find("job: unknown key"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"][0]["colour"] = "red"; }).find("jobs[0].colour: unknown key"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["defaults"] = {{"widht", 3}}; }).find("defaults.widht"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["defaults"] = {{"refine", 4}}; }).find("defaults.refine"), std::string::npos);  // streams only
  EXPECT_NE(with([](json& m) { m["scenes"]["gone"] = "missing.glb"; }).find("scenes.gone: no file"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"][0]["scene"] = "nope"; }).find("jobs[0].scene"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"].push_back({{"name", "a"}, {"scene", "part"}}); }).find("jobs[1].name: a is used twice"),
            std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"][0]["name"] = "../x"; }).find("jobs[0].name"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"][0]["threshold"] = {{"rmse", 2}}; }).find("jobs[0].threshold"), std::string::npos);
  EXPECT_NE(with([](json& m) { m["jobs"][0]["threshold"] = {{"psnr", 30}}; }).find("jobs[0].threshold.psnr"), std::string::npos);
  EXPECT_NE(refusal(dir, json::array()).find("JSON object"), std::string::npos);
  try {
    batch::parse_manifest("{\"jobs\": [", dir / "manifest.json", false);
    ADD_FAILURE() << "broken JSON accepted";
  } catch (const batch::ManifestError& e) {
    EXPECT_NE(std::string(e.what()).find("not JSON"), std::string::npos) << e.what();
  }
  // A path out of the manifest's folder, unless allowed.
  fs::path inner = dir / "inner";
  fs::create_directories(inner);
  json out = ok;
  out["scenes"]["part"] = "../part.glb";
  EXPECT_NE(refusal(inner, out).find("outside the manifest's folder"), std::string::npos);
  EXPECT_EQ(refusal(inner, out, true), "");
  fs::remove_all(dir);
}

// The schema in the repository lists exactly the settings the parser takes.
TEST(Manifest, SchemaListsTheSettingsTheParserTakes) {
  json schema = json::parse(read(MANIFEST_SCHEMA_PATH));
  std::set<std::string> in_schema, taken;
  for (auto& [k, v] : schema["$defs"]["settings"]["properties"].items()) in_schema.insert(k);
  for (auto& o : protocol::render_options())
    if (batch::is_setting_key(o.name)) taken.insert(o.name);
  taken.insert("material");
  EXPECT_EQ(in_schema, taken);
  std::set<std::string> job;
  for (auto& [k, v] : schema["$defs"]["job"]["properties"].items()) job.insert(k);
  taken.insert({"name", "scene", "threshold"});
  EXPECT_EQ(job, taken);
  for (auto& k : in_schema) EXPECT_TRUE(batch::is_setting_key(k)) << k;
}

// The committed schema is the generated one: a setting added to the option table (or an effect's
// parameter) reaches it by `showroom-batch --schema > clients/batch/manifest.schema.json`.
TEST(Manifest, SchemaIsGeneratedFromTheOptionTable) {
  json committed = json::parse(read(MANIFEST_SCHEMA_PATH));
  json generated = batch::manifest_schema();
  EXPECT_EQ(committed, generated) << "regenerate it: build/bin/showroom-batch --schema > clients/batch/manifest.schema.json";
  // Every effect parameter is a setting with its declared range and help.
  for (auto params : all_effect_params())
    for (const EffectParam& p : params) {
      const json& s = generated["$defs"]["settings"]["properties"][p.name];
      EXPECT_EQ(s.value("minimum", -1.0), p.min) << p.name;
      EXPECT_EQ(s.value("maximum", -1.0), p.max) << p.name;
      EXPECT_EQ(s.value("description", ""), p.help) << p.name;
    }
}

// A CI run: goldens written, then matched with identical bytes, then a changed job differs
// (exit 1, a heat map, a junit failure); a job that cannot render fails the run (exit 2).
TEST(Batch, RendersReportsAndComparesWithGoldens) {
  fs::path dir = temp_dir("run");
  auto g = part().glb();
  std::ofstream(dir / "part.glb", std::ios::binary).write(reinterpret_cast<const char*>(g.data()), std::streamsize(g.size()));
  json m = json::parse(R"({
    "defaults": {"width": 48, "height": 48, "format": "png", "quality": "draft"},
    "scenes": {"part": "part.glb", "demo": "builtin:default"},
    "jobs": [
      {"name": "part-front", "scene": "part", "camera": {"eye": [0, 0, 4], "target": [0, 0, 0]}},
      {"name": "part-blue", "scene": "part", "variant": "blue", "camera": {"orbit": {"yaw": 20, "pitch": 10, "distance": 4}}},
      {"name": "demo-aovs", "scene": "demo", "output": ["color", "depth"], "format": "exr", "effects": {"ao": "hbao-8"}, "width": 40}
    ]})");
  write(dir / "manifest.json", m.dump(2));
  std::string base = (dir / "manifest.json").string() + " --golden " + (dir / "golden").string();

  ToolRun first = batch_tool(base + " --update-golden --out " + (dir / "a").string(), dir);
  ASSERT_EQ(first.status, 0) << first.err;
  EXPECT_NE(first.err.find("[3/3] demo-aovs"), std::string::npos) << "a progress line a job: " << first.err;
  for (const char* f : {"a/part-front.png", "a/part-blue.png", "a/demo-aovs.exr", "golden/part-front.png", "a/report.json", "a/junit.xml"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  json report = json::parse(read(dir / "a/report.json"));
  ASSERT_EQ(report["jobs"].size(), 3u);
  EXPECT_EQ(report["validation_messages"], 0);
  EXPECT_EQ(report["nonfinite_values"], 0);
  for (auto& j : report["jobs"]) {
    EXPECT_EQ(j["status"], "updated") << j.dump();
    EXPECT_GT(j["gpu_ms"].get<double>(), 0.0);
    EXPECT_FALSE(j["passes"].empty());
  }
  EXPECT_EQ(report["jobs"][2]["effects"]["ao"], "hbao-8");
  EXPECT_EQ(report["jobs"][2]["width"], 40);
  EXPECT_EQ(report["totals"]["upload_ms"].size(), 2u) << "each scene uploaded once";

  // The same manifest again: every image matches its golden, byte for byte.
  ToolRun second = batch_tool(base + " --out " + (dir / "b").string(), dir);
  ASSERT_EQ(second.status, 0) << second.err;
  json r2 = json::parse(read(dir / "b/report.json"));
  for (auto& j : r2["jobs"]) {
    EXPECT_EQ(j["status"], "ok") << j.dump();
    EXPECT_EQ(j["compare"]["rmse"], 0.0);
  }
  for (const char* f : {"part-front.png", "part-blue.png", "demo-aovs.exr"})
    EXPECT_TRUE(read(dir / "a" / f) == read(dir / "b" / f)) << f << ": not the same bytes from the same renderer and device";
  std::string junit = read(dir / "b/junit.xml");
  EXPECT_NE(junit.find("tests=\"3\" failures=\"0\" errors=\"0\""), std::string::npos) << junit;
  EXPECT_NE(junit.find("name=\"part-blue\""), std::string::npos) << junit;

  // The blue job without its variant: it differs from its golden.
  m["jobs"][1].erase("variant");
  write(dir / "manifest.json", m.dump(2));
  ToolRun third = batch_tool(base + " --out " + (dir / "c").string(), dir);
  EXPECT_EQ(third.status, 1) << third.err;
  json r3 = json::parse(read(dir / "c/report.json"));
  EXPECT_EQ(r3["jobs"][0]["status"], "ok");
  EXPECT_EQ(r3["jobs"][1]["status"], "differs");
  EXPECT_GT(r3["jobs"][1]["compare"]["rmse"].get<double>(), 0.01);
  EXPECT_TRUE(fs::exists(dir / "c/part-blue.diff.png"));
  EXPECT_NE(read(dir / "c/junit.xml").find("<failure message=\"differs from its golden"), std::string::npos);

  // A job that cannot render (256 samples at 1280x1024 pass the 2^28 pixel-sample limit): exit 2.
  m["jobs"][1]["samples"] = 256;
  m["jobs"][1]["width"] = 1280;
  m["jobs"][1]["height"] = 1024;
  write(dir / "manifest.json", m.dump(2));
  ToolRun fourth = batch_tool(base + " --out " + (dir / "d").string(), dir);
  EXPECT_EQ(fourth.status, 2) << fourth.err;
  json r4 = json::parse(read(dir / "d/report.json"));
  EXPECT_EQ(r4["jobs"][1]["status"], "error");
  EXPECT_NE(r4["jobs"][1]["error"].get<std::string>().find("2^28"), std::string::npos) << r4["jobs"][1].dump();
  EXPECT_NE(read(dir / "d/junit.xml").find("<error message="), std::string::npos);
  fs::remove_all(dir);
}

// A refused manifest renders nothing and says which key: exit 2, no output folder.
TEST(Batch, RefusedManifestRendersNothing) {
  fs::path dir = temp_dir("refused");
  json m = {{"scenes", {{"demo", "builtin:default"}}},
            {"jobs", {{{"name", "ok"}, {"scene", "demo"}, {"width", 32}, {"height", 32}},
                      {{"name", "bad"}, {"scene", "demo"}, {"variant", "purple"}}}}};
  write(dir / "manifest.json", m.dump());
  ToolRun r = batch_tool((dir / "manifest.json").string() + " --out " + (dir / "out").string(), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("jobs[1] (bad): variant"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out")) << "something was written before the manifest was checked";
  m["jobs"][1] = {{"name", "bad"}, {"scene", "demo"}, {"camera", {{"orbit", {{"yaw", 1}}}}}};
  write(dir / "manifest.json", m.dump());
  r = batch_tool((dir / "manifest.json").string() + " --out " + (dir / "out").string(), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("jobs[1] (bad): camera"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

// A .gltf's files come from beside it, and only from inside the manifest's folder: a uri through
// a symlink to a file outside is refused (exit 2), as a typo in a camera is.
TEST(Batch, GltfFilesStayInTheFolder) {
  fs::path dir = temp_dir("gltf");
  test::GltfBuilder b = part();
  json gltf = b.j;
  gltf["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "part.bin"}}};
  write(dir / "part.gltf", gltf.dump());
  std::ofstream(dir / "part.bin", std::ios::binary).write(reinterpret_cast<const char*>(b.bin.data()), std::streamsize(b.bin.size()));
  json m = {{"defaults", {{"width", 32}, {"height", 32}}}, {"scenes", {{"part", "part.gltf"}}}, {"jobs", {{{"name", "a"}, {"scene", "part"}}}}};
  write(dir / "manifest.json", m.dump());
  ToolRun ok = batch_tool((dir / "manifest.json").string() + " --out " + (dir / "out").string(), dir);
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_TRUE(fs::exists(dir / "out/a.png"));

  fs::path outside = temp_dir("gltf_outside");
  fs::rename(dir / "part.bin", outside / "part.bin");
  fs::create_symlink(outside / "part.bin", dir / "part.bin");
  ToolRun escaped = batch_tool((dir / "manifest.json").string() + " --out " + (dir / "out2").string(), dir);
  EXPECT_EQ(escaped.status, 2);
  EXPECT_NE(escaped.err.find("scenes.part: part.bin is outside the manifest's folder"), std::string::npos) << escaped.err;
  ToolRun allowed = batch_tool((dir / "manifest.json").string() + " --allow-outside --out " + (dir / "out3").string(), dir);
  EXPECT_EQ(allowed.status, 0) << allowed.err;

  m["jobs"][0]["camera"] = {{"eye", {0, 0, 4}}, {"target", {0, 0, 0}}, {"fov", 30}};
  write(dir / "manifest.json", m.dump());
  ToolRun typo = batch_tool((dir / "manifest.json").string() + " --allow-outside --out " + (dir / "out4").string(), dir);
  EXPECT_EQ(typo.status, 2);
  EXPECT_NE(typo.err.find("jobs[0] (a): camera.fov: unknown key"), std::string::npos) << typo.err;
  ToolRun nan = batch_tool((dir / "manifest.json").string() + " --threshold-rmse nan --out " + (dir / "out5").string(), dir);
  EXPECT_EQ(nan.status, 2);
  EXPECT_NE(nan.err.find("--threshold-rmse takes a number"), std::string::npos) << nan.err;
  fs::remove_all(dir);
  fs::remove_all(outside);
}

// --server: the same manifest through a real daemon gives the same images as in-process (same
// renderer, same device), each scene uploaded once (a .glb as it is, a .gltf with its buffer as
// multipart); a job the daemon refuses is that job's error (exit 2); what /v1/render cannot take
// (a material override) is refused before anything renders.
TEST(Batch, ServerModeGivesTheInProcessImages) {
  fs::path dir = temp_dir("server");
  test::GltfBuilder b = part();
  auto g = b.glb();
  std::ofstream(dir / "part.glb", std::ios::binary).write(reinterpret_cast<const char*>(g.data()), std::streamsize(g.size()));
  json gltf = b.j;
  gltf["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "part.bin"}}};
  write(dir / "split.gltf", gltf.dump());
  std::ofstream(dir / "part.bin", std::ios::binary).write(reinterpret_cast<const char*>(b.bin.data()), std::streamsize(b.bin.size()));
  json m = json::parse(R"({
    "defaults": {"width": 40, "height": 40, "quality": "draft"},
    "scenes": {"glb": "part.glb", "split": "split.gltf", "demo": "builtin:default"},
    "jobs": [
      {"name": "glb-blue", "scene": "glb", "variant": "blue", "camera": {"orbit": {"yaw": 20, "pitch": 10, "distance": 4}}},
      {"name": "split-front", "scene": "split", "camera": {"eye": [0, 0, 4], "target": [0, 0, 0]}},
      {"name": "split-side", "scene": "split", "camera": {"eye": [2, 0, 3], "target": [0, 0, 0]}},
      {"name": "demo-depth", "scene": "demo", "output": ["depth"], "format": "exr", "effects": {"ao": "hbao-8"}}
    ]})");
  write(dir / "manifest.json", m.dump(2));
  std::string manifest = (dir / "manifest.json").string();
  ToolRun local = batch_tool(manifest + " --out " + (dir / "local").string(), dir);
  ASSERT_EQ(local.status, 0) << local.err;

  test::Daemon d({"--quiet"});
  std::string server = " --server http://127.0.0.1:" + std::to_string(d.port());
  ToolRun remote = batch_tool(manifest + server + " --out " + (dir / "remote").string() + " --golden " + (dir / "local").string(), dir);
  ASSERT_EQ(remote.status, 0) << remote.err;
  json report = json::parse(read(dir / "remote/report.json"));
  EXPECT_EQ(report["server"], "http://127.0.0.1:" + std::to_string(d.port()));
  EXPECT_NE(report["device"].get<std::string>().find("127.0.0.1"), std::string::npos) << report["device"];
  EXPECT_EQ(report["validation_messages"], 0);
  EXPECT_EQ(report["totals"]["upload_ms"].size(), 3u);
  for (auto& j : report["jobs"]) {
    EXPECT_EQ(j["status"], "ok") << j.dump();
    EXPECT_EQ(j["compare"]["rmse"], 0.0) << j.dump();
    EXPECT_GT(j["gpu_ms"].get<double>(), 0.0) << "the passes come from Server-Timing";
  }
  EXPECT_EQ(report["jobs"][3]["effects"]["ao"], "hbao-8") << "the effects come from X-Showroom-Effects";
  for (const char* f : {"glb-blue.png", "split-front.png", "split-side.png", "demo-depth.exr"})
    EXPECT_TRUE(read(dir / "local" / f) == read(dir / "remote" / f)) << f << ": not the in-process bytes";
  // Two uploads (the default scene is the daemon's own), not one per job.
  auto listed = json::parse(client::http_request("127.0.0.1", d.port(), "GET", "/v1/scenes", "", "").body);
  size_t stored = 0;
  for (auto& s : listed["scenes"]) stored += s.value("id", "") != "default";
  EXPECT_EQ(stored, 2u) << listed.dump();

  // A job the daemon refuses (the 2^28 pixel-sample limit): that job's error, exit 2.
  m["jobs"][1]["samples"] = 256;
  m["jobs"][1]["width"] = 1280;
  m["jobs"][1]["height"] = 1024;
  write(dir / "manifest.json", m.dump(2));
  ToolRun refused = batch_tool(manifest + server + " --out " + (dir / "refused").string(), dir);
  EXPECT_EQ(refused.status, 2) << refused.err;
  json r2 = json::parse(read(dir / "refused/report.json"));
  EXPECT_EQ(r2["jobs"][0]["status"], "rendered");
  EXPECT_EQ(r2["jobs"][1]["status"], "error");
  EXPECT_NE(r2["jobs"][1]["error"].get<std::string>().find("HTTP 4"), std::string::npos) << r2["jobs"][1].dump();

  // A material override and a bad URL: refused before anything renders.
  m["jobs"][1] = {{"name", "paint"}, {"scene", "glb"}, {"material", {{"name", "red"}, {"baseColorFactor", {0, 1, 0, 1}}}}};
  write(dir / "manifest.json", m.dump(2));
  ToolRun material = batch_tool(manifest + server + " --out " + (dir / "material").string(), dir);
  EXPECT_EQ(material.status, 2);
  EXPECT_NE(material.err.find("jobs[1] (paint).material: --server"), std::string::npos) << material.err;
  EXPECT_FALSE(fs::exists(dir / "material"));
  ToolRun url = batch_tool(manifest + " --server https://example.com --out " + (dir / "url").string(), dir);
  EXPECT_EQ(url.status, 2);
  EXPECT_NE(url.err.find("--server takes http://HOST:PORT"), std::string::npos) << url.err;
  fs::remove_all(dir);
}
