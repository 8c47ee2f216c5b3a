// The JSON writer every odgs report goes through (runtime/src/json.h).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "json.h"

using odgs::runtime::Json;
using odgs::runtime::json_text;
using odgs::runtime::number_or_null;

TEST(Json, NonFiniteNumbersAreNull) {
  EXPECT_TRUE(number_or_null(std::numeric_limits<double>::quiet_NaN()).is_null());
  EXPECT_TRUE(number_or_null(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_EQ(number_or_null(2.5), Json(2.5));
  // Even a raw NaN never reaches a file as the invalid token "nan".
  Json j;
  j["x"] = std::nan("");
  EXPECT_EQ(json_text(j), "{\n  \"x\": null\n}\n");
}

// Keys in insertion order; flat containers on one line, the rest one member per line; the
// layout a reader of a diff sees.
TEST(Json, LayoutKeepsOrderAndInlinesFlatContainers) {
  Json j;
  j["zeta"] = "a \"quoted\"\nname";
  j["psnr"] = 26.5;
  j["resolution"] = {512, 256};
  j["face_size"] = nullptr;
  j["timing"] = {{"render", 0.25}, {"loss", 1e-3}};
  j["views"] = Json::array();
  j["views"].push_back({{"name", "000000.png"}, {"psnr", 20.0}});
  j["views"].push_back({{"name", "000008.png"}, {"psnr", 21.5}});
  j["empty"] = Json::array();
  j["flag"] = true;
  EXPECT_EQ(json_text(j),
            "{\n"
            "  \"zeta\": \"a \\\"quoted\\\"\\nname\",\n"
            "  \"psnr\": 26.5,\n"
            "  \"resolution\": [512, 256],\n"
            "  \"face_size\": null,\n"
            "  \"timing\": {\"render\": 0.25, \"loss\": 0.001},\n"
            "  \"views\": [\n"
            "    {\"name\": \"000000.png\", \"psnr\": 20.0},\n"
            "    {\"name\": \"000008.png\", \"psnr\": 21.5}\n"
            "  ],\n"
            "  \"empty\": [],\n"
            "  \"flag\": true\n"
            "}\n");
  EXPECT_EQ(Json::parse(json_text(j)), j);
}

TEST(Json, NumbersRoundTripAndBadUtf8IsReplaced) {
  Json j;
  j["v"] = 0.1 + 0.2;
  j["path"] = std::string("caf\xe9");  // Latin-1, not UTF-8
  const Json back = Json::parse(json_text(j));
  EXPECT_EQ(back["v"].get<double>(), 0.1 + 0.2);
  EXPECT_EQ(back["path"].get<std::string>(), "caf\xef\xbf\xbd");
}

TEST(Json, WriteAtomic) {
  const auto p = (std::filesystem::temp_directory_path() / "odgs_json_test.json").string();
  Json j;
  j["a"] = 1;
  odgs::runtime::write_json_atomic(p, j);
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "{\n  \"a\": 1\n}\n");
  std::filesystem::remove(p);
}
