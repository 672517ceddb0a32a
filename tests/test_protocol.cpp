#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "options.h"
#include "problem.h"
#include "render_params.h"
#include "routes.h"
#include "api_reference.h"
#include "text.h"

using namespace showroom::protocol;

static int status_of(const std::string& query) {
  try {
    RenderParams::from_query(parse_query_string(query), Limits{});
    return 200;
  } catch (const Problem& p) {
    return p.status;
  }
}

TEST(RenderParams, Defaults) {
  auto p = RenderParams::from_query({}, Limits{});
  EXPECT_EQ(p.width, 512);
  EXPECT_EQ(p.height, 512);
  EXPECT_EQ(p.format, ImageFormat::png);
  EXPECT_EQ(p.tonemap, Tonemap::pbr_neutral);
  EXPECT_FALSE(p.camera.has_value());
}

TEST(RenderParams, ParsesEverything) {
  auto p = RenderParams::from_query(
      parse_query_string("width=800&height=600&format=exr&tonemap=pbr-neutral&eye=1,2,3&target=0,0.5,0&up=0,1,0&yfov=35&exposure=2"),
      Limits{});
  EXPECT_EQ(p.width, 800);
  EXPECT_EQ(p.height, 600);
  EXPECT_EQ(p.format, ImageFormat::exr);
  EXPECT_EQ(p.tonemap, Tonemap::pbr_neutral);
  ASSERT_TRUE(p.eye.has_value());
  EXPECT_FLOAT_EQ((*p.eye)[2], 3.0f);
  EXPECT_FLOAT_EQ((*p.target)[1], 0.5f);
  EXPECT_FLOAT_EQ(*p.yfov_degrees, 35.0f);
  EXPECT_FLOAT_EQ(p.exposure.value_or(0.0f), 2.0f);
  // The round trip a client makes.
  auto q = RenderParams::from_query(p.to_query(), Limits{});
  EXPECT_EQ(q.width, 800);
  EXPECT_EQ(q.format, ImageFormat::exr);
  EXPECT_FLOAT_EQ((*q.eye)[1], 2.0f);
}

TEST(RenderParams, RejectsBadInput) {
  EXPECT_EQ(status_of("width=0"), 400);
  EXPECT_EQ(status_of("width=-5"), 400);
  EXPECT_EQ(status_of("width=100000"), 400);
  EXPECT_EQ(status_of("width=12.5"), 400);
  EXPECT_EQ(status_of("width=abc"), 400);
  EXPECT_EQ(status_of("width=nan"), 400);
  EXPECT_EQ(status_of("height=inf"), 400);
  EXPECT_EQ(status_of("format=gif"), 400);
  EXPECT_EQ(status_of("tonemap=reinhard9"), 400);
  EXPECT_EQ(status_of("eye=1,2"), 400);
  EXPECT_EQ(status_of("eye=1,2,3,4"), 400);
  EXPECT_EQ(status_of("eye=1,2,3&target=1,2,3"), 400);
  EXPECT_EQ(status_of("up=0,0,0"), 400);
  EXPECT_EQ(status_of("yfov=0"), 400);
  EXPECT_EQ(status_of("yfov=180"), 400);
  EXPECT_EQ(status_of("exposure=0"), 400);
  EXPECT_EQ(status_of("camera=1&eye=1,2,3"), 400);
  EXPECT_EQ(status_of("bogus=1"), 400);
  EXPECT_EQ(status_of("variant=red"), 200);
  EXPECT_EQ(status_of("variant="), 400);
  EXPECT_EQ(status_of("output=depth"), 200);
  EXPECT_EQ(status_of("output=depth&format=png"), 400);  // float data is EXR only
  EXPECT_EQ(status_of("output=color&format=jpeg"), 200);
  EXPECT_EQ(status_of("output=depth,depth"), 400);
  EXPECT_EQ(status_of("output=zdepth"), 400);
  EXPECT_EQ(status_of("output="), 400);
  EXPECT_EQ(status_of("output=depth,"), 400);
  EXPECT_EQ(status_of("output=,depth"), 400);
  EXPECT_EQ(status_of("explain=yes"), 400);
  EXPECT_EQ(status_of("width=1&width=2"), 400);
  EXPECT_EQ(status_of("width=%zz"), 400);
  EXPECT_EQ(status_of("width=64&height=64"), 200);
}

// WebP keeps each side in 14 bits: a larger frame is refused before anything renders.
TEST(RenderParams, WebpSidesAreRefusedPastTheFormatsLimit) {
  Limits big;
  big.max_width = 20000;
  EXPECT_NO_THROW(RenderParams::from_query({{"format", "webp"}, {"width", "16383"}, {"height", "8"}}, big));
  try {
    RenderParams::from_query({{"format", "webp"}, {"width", "16384"}, {"height", "8"}}, big);
    ADD_FAILURE() << "a 16384-pixel WebP was accepted";
  } catch (const Problem& e) {
    EXPECT_EQ(e.status, 400);
    EXPECT_NE(e.detail().find("format=webp is at most 16383"), std::string::npos) << e.detail();
  }
  EXPECT_NO_THROW(RenderParams::from_query({{"format", "png"}, {"width", "16384"}, {"height", "8"}}, big));
}

TEST(RenderParams, ErrorNamesTheParameter) {
  try {
    RenderParams::from_query(parse_query_string("height=0"), Limits{});
    FAIL() << "no error";
  } catch (const Problem& p) {
    EXPECT_NE(std::string(p.what()).find("height"), std::string::npos);
    auto j = p.to_json();
    EXPECT_EQ(j["status"], 400);
    EXPECT_TRUE(j.contains("detail"));
    EXPECT_TRUE(j.contains("title"));
  }
}

TEST(RenderParams, OutputsDefaultToExrAndRoundTrip) {
  auto p = RenderParams::from_query(parse_query_string("output=normal,depth,node_id&width=32"), Limits{});
  EXPECT_EQ(p.format, ImageFormat::exr);
  ASSERT_EQ(p.outputs.size(), 3u);
  EXPECT_EQ(p.outputs[0], Output::normal);
  EXPECT_EQ(p.outputs[2], Output::node_id);
  auto back = RenderParams::from_query(p.to_query(), Limits{});
  EXPECT_EQ(back.outputs, p.outputs);
  EXPECT_EQ(back.width, 32);
  EXPECT_EQ(RenderParams::from_query({}, Limits{}).format, ImageFormat::png);
  EXPECT_TRUE(RenderParams::from_query(parse_query_string("explain=1"), Limits{}).explain);
}

// A client's to_query() is parsed back to the same floats, bit for bit: showroom-batch --server
// computes an orbit's eye and must get the picture it would render itself.
TEST(RenderParams, FloatsRoundTripExactly) {
  RenderParams p;
  p.eye = std::array<float, 3>{0.1f, 1.0f / 3.0f, -12345.678f};
  p.target = std::array<float, 3>{std::nextafter(2.0f, 3.0f), 1e-7f, 6.0f * std::sin(1.2f)};
  p.yfov_degrees = 100.0f / 3.0f;
  p.exposure = 0.7f;
  p.environment.rotation_degrees = std::nextafter(90.0f, 0.0f);
  RenderParams back = RenderParams::from_query(p.to_query(), Limits{});
  ASSERT_TRUE(back.eye && back.target && back.yfov_degrees);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(std::bit_cast<uint32_t>((*back.eye)[i]), std::bit_cast<uint32_t>((*p.eye)[i])) << "eye " << i;
    EXPECT_EQ(std::bit_cast<uint32_t>((*back.target)[i]), std::bit_cast<uint32_t>((*p.target)[i])) << "target " << i;
  }
  EXPECT_EQ(*back.yfov_degrees, *p.yfov_degrees);
  EXPECT_EQ(back.exposure, p.exposure);
  EXPECT_EQ(back.environment.rotation_degrees, p.environment.rotation_degrees);
}

TEST(RenderParams, ChannelNamesFollowConvention) {
  EXPECT_EQ(channel_names(Output::color), (std::vector<std::string>{"R", "G", "B", "A"}));
  EXPECT_EQ(channel_names(Output::depth), (std::vector<std::string>{"Z"}));
  EXPECT_EQ(channel_names(Output::normal), (std::vector<std::string>{"N.X", "N.Y", "N.Z"}));
  EXPECT_EQ(channel_names(Output::position), (std::vector<std::string>{"P.X", "P.Y", "P.Z"}));
  EXPECT_EQ(channel_names(Output::albedo), (std::vector<std::string>{"albedo.R", "albedo.G", "albedo.B"}));
  EXPECT_EQ(channel_names(Output::roughness), (std::vector<std::string>{"roughness.X"}));
}

TEST(MaterialOverride, ParsesAndRefusesBadFactors) {
  auto o = MaterialOverride::from_json(nlohmann::json::parse(R"({"baseColorFactor":[1,0,0,1],"roughnessFactor":0.2})"), 3);
  EXPECT_EQ(o.material, 3u);
  ASSERT_TRUE(o.base_color);
  EXPECT_EQ((*o.base_color)[0], 1.0f);
  EXPECT_FALSE(o.metallic);
  EXPECT_EQ(*o.roughness, 0.2f);
  auto sheen = MaterialOverride::from_json(nlohmann::json::parse(R"({"sheenColorFactor":[1,0.5,0],"sheenRoughnessFactor":0.3})"), 0);
  ASSERT_TRUE(sheen.sheen_color && sheen.sheen_roughness);
  EXPECT_EQ((*sheen.sheen_color)[1], 0.5f);
  EXPECT_EQ(*sheen.sheen_roughness, 0.3f);
  for (const char* bad : {R"({"roughnessFactor":2})", R"({"baseColorFactor":[1,0,0]})", R"({"metallicFactor":"x"})",
                          R"({"shininess":1})", R"({"emissiveFactor":[-1,0,0]})", R"([1,2])", R"({"sheenColorFactor":[2,0,0]})",
                          R"({"sheenRoughnessFactor":-0.5})"})
    EXPECT_THROW(MaterialOverride::from_json(nlohmann::json::parse(bad), 0), Problem) << bad;
}

// Client bytes reach a detail escaped: invalid UTF-8 and control characters become \xNN (a
// dump of the problem cannot throw), NUL does not cut the text, valid UTF-8 stays readable.
TEST(Text, PrintableEscapesWhatIsNotSafeText) {
  EXPECT_EQ(printable("width"), "width");
  EXPECT_EQ(printable(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(printable("\xff"), "\\xFF");
  EXPECT_EQ(printable("\xc3"), "\\xC3");            // half of a two-byte character
  EXPECT_EQ(printable("caf\xc3\xa9"), "caf\xc3\xa9");  // é stays
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xED\\xA0\\x80");  // a UTF-16 surrogate is not UTF-8
  EXPECT_EQ(printable("\xc0\xaf"), "\\xC0\\xAF");   // overlong '/'
  EXPECT_EQ(printable("a\\b\r\n"), "a\\x5Cb\\x0D\\x0A");
  EXPECT_EQ(printable(std::string(300, 'x')).size(), 160u + 3);
  for (int b = 0; b < 256; ++b) {
    std::string s = printable(std::string(1, char(b)) + "\xe2\x82");
    EXPECT_TRUE(valid_utf8(s)) << b;
  }
}

TEST(Text, ProblemDetailsAreAlwaysValidJson) {
  Problem p = bad_request(std::string("raw \xff\xfe and \0 NUL", 16));
  std::string text = json_text(p.to_json());  // nlohmann's dump() would throw type_error.316
  auto back = nlohmann::json::parse(text);
  EXPECT_NE(back["detail"].get<std::string>().find("\\xFF"), std::string::npos) << text;
  EXPECT_NE(back["detail"].get<std::string>().find("NUL"), std::string::npos) << text;  // not cut at the NUL
  // A JSON value holding bad bytes (a glTF node name, say) dumps with U+FFFD.
  nlohmann::json j = {{"name", std::string("\xff")}};
  EXPECT_NO_THROW(json_text(j));
}

// The one-request crashes: a percent-encoded byte that is not UTF-8 in any part of the query.
TEST(RenderParams, BadBytesInTheQueryAre400sWithValidDetails) {
  for (const char* q : {"width=%ff", "format=%c3", "output=%ff", "%ff=1", "tonemap=%c3%28", "width%00=8", "eye=1,%ff,3"}) {
    try {
      RenderParams::from_query(parse_query_string(q), Limits{});
      ADD_FAILURE() << q << " accepted";
    } catch (const Problem& p) {
      EXPECT_EQ(p.status, 400) << q;
      EXPECT_TRUE(valid_utf8(p.detail())) << q;
      EXPECT_NO_THROW(p.to_json().dump()) << q;
    }
  }
  // A NUL is escaped, never a place to cut: the detail names all of the key.
  try {
    RenderParams::from_query(parse_query_string("width%00=8"), Limits{});
  } catch (const Problem& p) {
    EXPECT_NE(p.detail().find("'width\\x00'"), std::string::npos) << p.detail();
  }
}

// Numbers are decimal and range-checked after conversion to float, the type the renderer uses.
TEST(RenderParams, NumbersAreStrict) {
  EXPECT_EQ(status_of("width=0x40"), 400);
  EXPECT_EQ(status_of("width=%2064"), 400);  // " 64"
  EXPECT_EQ(status_of("width=64%20"), 400);
  EXPECT_EQ(status_of("width=+64"), 400);
  EXPECT_EQ(status_of("width=64.0"), 400);
  EXPECT_EQ(status_of("width=99999999999999999999"), 400);
  EXPECT_EQ(status_of("eye=1e39,0,0"), 400);   // overflows float
  EXPECT_EQ(status_of("eye=1e31,0,0"), 400);   // beyond the coordinate range
  EXPECT_EQ(status_of("eye=inf,0,0"), 400);
  EXPECT_EQ(status_of("eye=nan,0,0"), 400);
  EXPECT_EQ(status_of("exposure=1e-46"), 400);  // underflows float to 0
  EXPECT_EQ(status_of("exposure=0x1p3"), 400);
  EXPECT_EQ(status_of("yfov=1e-30"), 400);
  EXPECT_EQ(status_of("yfov=180"), 400);
  EXPECT_EQ(status_of("width=64&eye=-1.5e2,.5,3.&exposure=1E-3&yfov=0.5"), 200);
  EXPECT_EQ(status_of("width=-64"), 400);
}

// An inclusive bound is accepted at the bound: 1e30 and 1e-9 were compared after rounding to float
// (1.0000000150e30, 9.99999972e-10) and refused by a 400 whose text said the range includes them.
TEST(RenderParams, BoundsAreInclusiveAsWritten) {
  EXPECT_EQ(status_of("eye=1e30,-1e30,0&target=0,0,0"), 200);
  EXPECT_EQ(status_of("exposure=1e-9"), 200);
  EXPECT_EQ(status_of("exposure=1e9"), 200);
  EXPECT_EQ(status_of("yfov=179.9"), 200);
  EXPECT_EQ(status_of("eye=1.0000001e30,0,0"), 400);
  EXPECT_EQ(status_of("exposure=0.99e-9"), 400);
}

// One table defines the options: the parser accepts each, the 400 for a bad choice lists them
// all, unknown parameters are answered with every name, and to_query gives back what parsed.
TEST(Options, TheTableDrivesParsingAndTheErrors) {
  using Kind = OptionSpec::Kind;
  std::map<Kind, std::string> sample = {{Kind::integer, "7"}, {Kind::number, "2.5"}, {Kind::vec3, "1,2,3"},
                                        {Kind::list, "depth,normal"}, {Kind::flag, "1"}, {Kind::text, "abc"},
                                        {Kind::map, "ao:hbao-8"}};
  for (auto& o : render_options()) {
    SCOPED_TRACE(o.name);
    EXPECT_FALSE(o.help.empty());
    std::string v = o.kind == Kind::choice ? o.choices.back() : sample[o.kind];
    if (o.kind == Kind::number && o.max < 2.5) v = "0.5";  // a value in range (bloom_strength: 0 to 1)
    if (o.kind == Kind::integer && o.max > 0 && o.max < 7) v = std::to_string(int64_t(o.max));  // a flag (shadow_cache: 0 or 1)
    if (o.kind == Kind::vec3 && o.max < 3.0) v = "0.1,0.2,0.3";  // an albedo (floor_color)
    std::map<std::string, std::string> q = {{o.name, v}};
    if (o.name == "target") q["eye"] = "0,0,0";
    if (o.name == "jpeg_quality") q["format"] = "jpeg";  // a codec's settings go with its format
    if (o.name == "webp_quality" || o.name == "webp_lossless") q["format"] = "webp";
    RenderParams p = RenderParams::from_query(q, Limits{}, o.stream_only);
    auto back = p.to_query();
    ASSERT_TRUE(back.count(o.name)) << "to_query lost " << o.name;
    if (o.kind == Kind::choice) {
      try {
        RenderParams::from_query({{o.name, "bogus"}}, Limits{}, o.stream_only);
        ADD_FAILURE() << "accepted bogus";
      } catch (const Problem& e) {
        for (auto& c : o.choices) EXPECT_NE(e.detail().find(c), std::string::npos) << c;
      }
    }
  }
  try {
    RenderParams::from_query({{"nope", "1"}}, Limits{});
    ADD_FAILURE();
  } catch (const Problem& e) {
    for (auto& o : render_options()) EXPECT_NE(e.detail().find(o.name), std::string::npos) << o.name;
  }
  EXPECT_NE(options_usage().find("--tonemap aces|pbr-neutral|linear"), std::string::npos) << options_usage();
  // auto is the quality's rung and survives a round trip, so that an unknown effect named with it
  // is still refused where the query lands; budget_ms=off drops a budget.
  RenderParams a = RenderParams::from_query({{"effects", "ao:ssao,foo:auto"}}, Limits{});
  EXPECT_EQ(a.to_query().at("effects"), "ao:ssao,foo:auto");
  EXPECT_TRUE(a.effects.at("foo").enabled);
  EXPECT_TRUE(a.effects.at("foo").rung.empty());
  RenderParams b = RenderParams::from_query({{"budget_ms", "20"}}, Limits{});
  find_option("budget_ms")->apply(b, "off", Limits{});
  EXPECT_FALSE(b.budget_ms.has_value());
  EXPECT_FALSE(b.to_query().count("budget_ms"));
}

// docs/api.md is what the tables generate: a parameter, a route or a problem type added in code
// shows there, and a hand edit there is caught.
TEST(Docs, ApiReferenceMatchesTheTables) {
  std::ifstream in(std::string(DOCS_DIR) + "/api.md");
  ASSERT_TRUE(in) << DOCS_DIR << "/api.md";
  std::string checked_in((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string generated = showroom::protocol::api_reference_markdown();
  EXPECT_TRUE(checked_in == generated) << "docs/api.md differs from the tables: regenerate it with "
                                          "build/bin/showroomd --api-reference > docs/api.md";
  for (auto& o : render_options()) EXPECT_NE(generated.find("`" + o.name + "`"), std::string::npos) << o.name;
  for (const RouteSpec& r : routes()) EXPECT_NE(generated.find(std::string("`") + r.path + "`"), std::string::npos) << r.path;
}

// The README stays a front page (at most ~150 lines), and every relative link in it and in
// docs/ names a file that exists.
TEST(Docs, ReadmeIsShortAndEveryLinkResolves) {
  namespace fs = std::filesystem;
  std::vector<fs::path> pages = {README_PATH};
  for (auto& e : fs::directory_iterator(DOCS_DIR))
    if (e.path().extension() == ".md") pages.push_back(e.path());
  EXPECT_GE(pages.size(), 10u);
  size_t links = 0;
  for (const fs::path& page : pages) {
    std::ifstream in(page);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (page == fs::path(README_PATH)) {
      EXPECT_LE(std::count(text.begin(), text.end(), '\n'), 150) << page;
    }
    for (size_t at = text.find("]("); at != std::string::npos; at = text.find("](", at + 2)) {
      size_t end = text.find(')', at);
      if (end == std::string::npos) break;
      std::string target = text.substr(at + 2, end - at - 2);
      if (target.rfind("http", 0) == 0 || target.rfind("#", 0) == 0) continue;
      target = target.substr(0, target.find('#'));
      EXPECT_TRUE(fs::exists(page.parent_path() / target)) << page.filename() << " links to " << target;
      ++links;
    }
  }
  EXPECT_GE(links, 30u);
}

TEST(Options, OpenApiDocumentsEveryParameter) {
  auto doc = openapi_document(Limits{});
  EXPECT_EQ(doc["openapi"], "3.1.0");
  std::set<std::string> in_doc;
  for (auto& p : doc["paths"]["/v1/render"]["get"]["parameters"]) in_doc.insert(p["name"]);
  std::set<std::string> in_stream;
  for (auto& p : doc["paths"]["/v1/stream"]["get"]["parameters"]) in_stream.insert(p["name"]);
  for (auto& o : render_options()) {
    EXPECT_EQ(in_doc.count(o.name), o.stream_only ? 0u : 1u) << o.name;  // stream settings are not /v1/render's
    if (o.stream_url) EXPECT_TRUE(in_stream.count(o.name)) << o.name;
  }
  EXPECT_EQ(doc["paths"]["/v1/render"]["get"]["parameters"][0]["schema"]["maximum"], Limits{}.max_width);
  EXPECT_TRUE(doc["components"]["x-problem-types"].contains("invalid-scene"));
  // Every image a render answers is listed (image/webp was missing).
  for (const char* method : {"get", "post"}) {
    auto& content = doc["paths"]["/v1/render"][method]["responses"]["200"]["content"];
    for (showroom::ImageFormat f : showroom::kImageFormats) EXPECT_TRUE(content.contains(content_type(f))) << method << " " << content_type(f);
    EXPECT_TRUE(content.contains("application/json")) << method;
  }
}

// The route table: paths, {id} segments, built-in ids and the Allow header come from one place.
TEST(Routes, MatchPathsIdsAndBuiltIns) {
  auto page = match_route("/index.html");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->spec->id, Route::page);
  EXPECT_EQ(page->path, "/index.html");  // the metrics label: the alias as asked
  auto scene = match_route("/v1/scenes/abc123");
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->spec->id, Route::scene);
  EXPECT_EQ(scene->id, "abc123");
  EXPECT_EQ(scene->path, "/v1/scenes/{id}");
  EXPECT_FALSE(scene->builtin);
  ASSERT_TRUE(scene->method("DELETE"));
  EXPECT_EQ(scene->method("DELETE")->access, Access::upload);
  EXPECT_EQ(scene->allow(), "GET, DELETE, HEAD, OPTIONS");
  auto builtin = match_route(std::string("/v1/scenes/") + kDefaultSceneId);
  ASSERT_TRUE(builtin);
  EXPECT_TRUE(builtin->builtin);
  EXPECT_EQ(builtin->method("DELETE"), nullptr);  // the default scene cannot be deleted
  EXPECT_EQ(builtin->allow(), "GET, HEAD, OPTIONS");
  EXPECT_TRUE(match_route("/v1/environments/studio")->builtin);
  EXPECT_EQ(match_route("/v1/render")->allow(), "GET, POST, HEAD, OPTIONS");
  EXPECT_EQ(match_route("/v1/render")->method("HEAD"), match_route("/v1/render")->method("GET"));
  EXPECT_EQ(match_route("/v1/render")->method("PUT"), nullptr);
  EXPECT_EQ(match_route("/v1/stream")->allow(), "GET, OPTIONS");
  EXPECT_TRUE(match_route("/v1/stream")->spec->token_at_upgrade);
  for (const char* none : {"/v1/scenes/", "/v1/scenes/a/b", "/nope", "/v1/render/", "", "/V1/render"})
    EXPECT_FALSE(match_route(none)) << none;
}

// The OpenAPI document has every route's every method, with the role the table gives it, and
// no path the table lacks.
TEST(Routes, OpenApiHasEveryRouteWithItsRole) {
  auto doc = openapi_document(Limits{});
  size_t methods = 0;
  for (const RouteSpec& r : routes()) {
    ASSERT_TRUE(doc["paths"].contains(r.path)) << r.path;
    for (const RouteMethod& m : r.methods) {
      const std::string verb = m.operation_key();
      auto& op = doc["paths"][r.path][verb];
      ASSERT_TRUE(op.is_object()) << r.path << " " << verb;
      EXPECT_EQ(op["x-role"], to_string(m.access)) << r.path << " " << verb;
      EXPECT_EQ(op.contains("security") && op["security"].empty(), m.access == Access::open) << r.path << " " << verb;
      ++methods;
    }
    EXPECT_EQ(doc["paths"][r.path].size(), r.methods.size()) << r.path;
  }
  EXPECT_EQ(doc["paths"].size(), routes().size());
  EXPECT_GE(methods, 17u);
}
