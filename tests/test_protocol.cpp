#include <gtest/gtest.h>

#include "problem.h"
#include "render_params.h"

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
  EXPECT_EQ(p.tonemap, Tonemap::aces);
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
  EXPECT_FLOAT_EQ(p.exposure, 2.0f);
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
  for (const char* bad : {R"({"roughnessFactor":2})", R"({"baseColorFactor":[1,0,0]})", R"({"metallicFactor":"x"})",
                          R"({"shininess":1})", R"({"emissiveFactor":[-1,0,0]})", R"([1,2])"})
    EXPECT_THROW(MaterialOverride::from_json(nlohmann::json::parse(bad), 0), Problem) << bad;
}
