// What parses client bytes without a socket: /v1/stream messages and multipart bodies. Built
// with the sanitizers in scripts/test.sh, beside the fuzz targets that feed them random bytes.
#include <gtest/gtest.h>

#include "multipart.h"
#include "problem.h"
#include "stream_messages.h"
#include "text.h"

using namespace showroom;
using protocol::parse_stream_message;
using protocol::StreamMessageError;

namespace {
protocol::StreamScene test_scene() {
  protocol::StreamScene s;
  s.id = "x";
  s.variants = {"blue"};
  s.materials = {"paint", "glass"};
  s.center = {0, 1, 0};
  return s;
}
StreamMessageError refusal(const std::string& text, int64_t last = 0) {
  try {
    parse_stream_message(text, last, protocol::RenderParams{}, test_scene(), protocol::Limits{}, protocol::ImageFormat::jpeg);
  } catch (const StreamMessageError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text;
  return StreamMessageError(std::nullopt, 0, "");
}
}  // namespace

TEST(Parsers, StreamMessagesApplyToACopyOfTheState) {
  protocol::RenderParams current;
  auto u = parse_stream_message(R"({"seq":3,"camera":{"orbit":{"yaw":90,"pitch":0,"distance":2}},"variant":"blue"})", 2, current,
                                test_scene(), protocol::Limits{}, protocol::ImageFormat::jpeg);
  EXPECT_EQ(u.seq, 3);
  EXPECT_TRUE(u.changes_frame);
  ASSERT_TRUE(u.params.eye.has_value());
  EXPECT_NEAR((*u.params.eye)[0], 2.0f, 1e-5);  // yaw 90: +X of the centre
  EXPECT_NEAR((*u.params.eye)[1], 1.0f, 1e-5);
  EXPECT_EQ(u.params.variant, "blue");
  EXPECT_FALSE(current.eye.has_value());
  auto p = parse_stream_message(R"({"seq":4,"pick":{"x":3,"y":4}})", 3, current, test_scene(), {}, protocol::ImageFormat::jpeg);
  EXPECT_FALSE(p.changes_frame);
  EXPECT_EQ(p.pick, (std::pair<uint32_t, uint32_t>{3, 4}));
}

// A material message changes the factors it names; what earlier messages set stays.
TEST(Parsers, MaterialMessagesMergeWithEarlierOnes) {
  protocol::RenderParams p;
  for (const char* m : {R"({"seq":1,"material":{"name":"paint","sheenColorFactor":[1,0,0],"clearcoatFactor":1}})",
                        R"({"seq":2,"material":{"name":"paint","sheenRoughnessFactor":0.5,"flipStrength":0.3}})",
                        R"({"seq":3,"material":{"name":"paint","roughnessFactor":0.2}})"})
    p = parse_stream_message(m, 0, p, test_scene(), protocol::Limits{}, protocol::ImageFormat::jpeg).params;
  ASSERT_EQ(p.materials.size(), 1u);
  const auto& o = p.materials[0];
  ASSERT_TRUE(o.sheen_color && o.sheen_roughness && o.clearcoat && o.flip_strength && o.roughness);
  EXPECT_EQ((*o.sheen_color)[0], 1.0f);
  EXPECT_EQ(*o.sheen_roughness, 0.5f);
  EXPECT_EQ(*o.clearcoat, 1.0f);
  EXPECT_EQ(*o.flip_strength, 0.3f);
}

TEST(Parsers, StreamMessageRefusalsSayWhetherTheSeqIsUsedUp) {
  EXPECT_FALSE(refusal("not json").seq);
  EXPECT_FALSE(refusal("\xc3\xa9").seq);
  EXPECT_FALSE(refusal(R"({"camera":{}})").seq);
  EXPECT_FALSE(refusal(R"({"seq":2,"variant":"blue"})", 5).seq);  // not above the last
  auto e = refusal(R"({"seq":6,"variant":"red"})", 5);
  EXPECT_EQ(e.seq, 6);
  EXPECT_EQ(e.status, 400);
  EXPECT_NE(std::string(e.what()).find("'red'"), std::string::npos);
  EXPECT_EQ(refusal(R"({"seq":1,"camera":{"eye":[1e31,0,0],"target":[0,0,0]}})").seq, 1);
  EXPECT_EQ(refusal(R"({"seq":1,"camera":{"eye":[0,0,1],"target":[0,0,0],"yfov":1e-30}})").seq, 1);
  EXPECT_EQ(refusal(R"({"seq":1,"size":{"width":10.5,"height":10}})").seq, 1);
  EXPECT_EQ(refusal(R"({"seq":1,"material":{"name":"paint","metallicFactor":"1"}})").seq, 1);
  EXPECT_EQ(refusal(R"({"seq":99999999999999999999,"variant":"blue"})").status, 400);
  EXPECT_TRUE(protocol::valid_utf8(refusal(R"({"seq":1,"variant":"\u00e9\u0000x"})").what()));
}

TEST(Parsers, MultipartNamesAreBundlePaths) {
  std::string body = "--B\r\nContent-Disposition: form-data; name=\"a\"; filename=\"dir/s.gltf\"\r\n\r\n{}\r\n--B\r\n"
                     "Content-Disposition: form-data; name=\"b.bin\"\r\n\r\nxy\r\n--B--\r\n";
  auto b = protocol::parse_multipart("multipart/form-data; boundary=B", body);
  ASSERT_EQ(b.files.size(), 2u);
  EXPECT_EQ(std::string(b.files["dir/s.gltf"].begin(), b.files["dir/s.gltf"].end()), "{}");
  EXPECT_EQ(b.files.count("b.bin"), 1u);
  EXPECT_THROW(protocol::parse_multipart("multipart/form-data", body), protocol::Problem);
  EXPECT_THROW(protocol::parse_multipart("multipart/form-data; boundary=B", "--B\r\nno end"), protocol::Problem);
  try {
    protocol::parse_multipart("multipart/form-data; boundary=B",
                            "--B\r\nContent-Disposition: form-data; filename=\"../\xff\"\r\n\r\nx\r\n--B--\r\n");
    ADD_FAILURE() << "accepted a name with ..";
  } catch (const protocol::Problem& p) {
    EXPECT_TRUE(protocol::valid_utf8(p.detail()));
  }
}

// Options of the table marked for streams are message keys too, parsed as their query values.
TEST(Parsers, StreamMessagesTakeTheTablesStreamOptions) {
  auto u = parse_stream_message(R"({"seq":1,"tonemap":"linear","exposure":2.5})", 0, protocol::RenderParams{}, test_scene(),
                                protocol::Limits{}, protocol::ImageFormat::jpeg);
  EXPECT_TRUE(u.changes_frame);
  EXPECT_EQ(u.params.tonemap, protocol::Tonemap::linear);
  EXPECT_FLOAT_EQ(u.params.exposure.value_or(0.0f), 2.5f);
  EXPECT_EQ(refusal(R"({"seq":1,"exposure":0})").status, 400);
  EXPECT_EQ(refusal(R"({"seq":1,"tonemap":["aces"]})").status, 400);
  EXPECT_NE(std::string(refusal(R"({"seq":1,"width":3})").what()).find("tonemap"), std::string::npos);  // the known keys
}

// refine: the session's refinement cap, as a boolean or one of the rungs' counts; it changes no
// frame (a refinement goes on or stops), and it is no /v1/render parameter.
TEST(Parsers, RefineIsAStreamSetting) {
  auto parse = [](const char* text) {
    return parse_stream_message(text, 0, protocol::RenderParams{}, test_scene(), protocol::Limits{}, protocol::ImageFormat::png);
  };
  EXPECT_EQ(protocol::RenderParams{}.refine, 64u);
  auto off = parse(R"({"seq":1,"refine":false})");
  EXPECT_EQ(off.params.refine, 1u);
  EXPECT_FALSE(off.changes_frame);
  EXPECT_EQ(parse(R"({"seq":1,"refine":true})").params.refine, 64u);
  EXPECT_EQ(parse(R"({"seq":1,"refine":16})").params.refine, 16u);
  EXPECT_EQ(parse(R"({"seq":1,"refine":"256"})").params.refine, 256u);
  EXPECT_EQ(refusal(R"({"seq":1,"refine":5})").status, 400);
  EXPECT_EQ(refusal(R"({"seq":1,"refine":[4]})").status, 400);
  EXPECT_EQ(protocol::RenderParams::from_query({{"refine", "4"}}, protocol::Limits{}, true).refine, 4u);
  try {
    protocol::RenderParams::from_query({{"refine", "4"}}, protocol::Limits{});
    ADD_FAILURE() << "refine taken by a single render";
  } catch (const protocol::Problem& p) {
    EXPECT_EQ(p.status, 400);
    EXPECT_NE(p.detail().find("/v1/stream"), std::string::npos) << p.detail();
  }
}
