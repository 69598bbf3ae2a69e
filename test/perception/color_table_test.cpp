#include "magpie/perception/color_table.hpp"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace magpie::perception {
namespace {

const char* kTable = R"(colors:
  - {name: red, L: [20, 80], a: [35, 127], b: [15, 127], diameter_m: 0.2, shape: disc}
  - {name: blue, L: [10, 70], a: [-20, 80], b: [-128, -35], diameter_m: 0.2, shape: disc}
  - {name: white, L: [85, 100], a: [-10, 10], b: [-10, 10], diameter_m: 0.5, shape: square}
)";

bool InBox(const Lab8Box& x, const cv::Vec3b& v) {
  return v[0] >= x.l_lo && v[0] <= x.l_hi && v[1] >= x.a_lo && v[1] <= x.a_hi && v[2] >= x.b_lo &&
         v[2] <= x.b_hi;
}

TEST(ColorTable, ParsesYaml) {
  ColorTable t;
  ASSERT_EQ(ParseColorTableYaml(kTable, "test.yaml", &t), "");
  ASSERT_EQ(t.classes.size(), 3u);
  EXPECT_EQ(t.classes[1].name, "blue");
  EXPECT_DOUBLE_EQ(t.classes[1].boxes[0].b_min, -128.0);
  EXPECT_EQ(t.classes[2].shape, Shape::kSquare);
  EXPECT_EQ(t.Find("white"), 2);
  // Round trip through the writer used by magpie_tune_colors.
  ColorTable back;
  ASSERT_EQ(ParseColorTableYaml(ColorTableToYaml(t), "back.yaml", &back), "");
  EXPECT_EQ(back.classes.size(), 3u);
  EXPECT_DOUBLE_EQ(back.classes[0].boxes[0].a_min, 35.0);
}

TEST(ColorTable, SeveralBoxesPerColour) {
  const char* text = R"(colors:
  - name: green
    diameter_m: 0.2
    boxes:
      - {L: [20, 40], a: [-60, -30], b: [20, 60]}
      - {L: [40, 70], a: [-80, -45], b: [30, 70]}
)";
  ColorTable t;
  ASSERT_EQ(ParseColorTableYaml(text, "boxes.yaml", &t), "");
  ASSERT_EQ(t.classes[0].boxes.size(), 2u);
  EXPECT_TRUE(t.classes[0].Contains(30, -35, 30));
  EXPECT_FALSE(t.classes[0].Contains(50, -35, 40));  // bright dull green (grass) is out
  EXPECT_TRUE(t.classes[0].Contains(50, -50, 40));
  ColorTable back;
  ASSERT_EQ(ParseColorTableYaml(ColorTableToYaml(t), "back.yaml", &back), "");
  ASSERT_EQ(back.classes[0].boxes.size(), 2u);
  EXPECT_DOUBLE_EQ(back.classes[0].boxes[1].a_max, -45.0);
  std::string e = ParseColorTableYaml(
      "colors:\n  - {name: g, L: [1, 2], a: [1, 2], b: [1, 2], boxes: [{L: [1, 2], a: [1, 2], "
      "b: [1, 2]}]}\n",
      "both.yaml", &t);
  EXPECT_NE(e.find("not both"), std::string::npos) << e;
  e = ParseColorTableYaml("colors:\n  - {name: g, boxes: [{L: [1, 2], a: [1, 200], b: [1, 2]}]}\n",
                          "bad.yaml", &t);
  EXPECT_NE(e.find("boxes[0].a"), std::string::npos) << e;
}

TEST(ColorTable, ErrorsNameFileKeyAndExpectedValue) {
  ColorTable t;
  std::string e = ParseColorTableYaml(
      "colors:\n  - {name: red, L: [20, 180], a: [0, 1], b: [0, 1]}\n", "my.yaml", &t);
  EXPECT_NE(e.find("my.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("colors[0].L"), std::string::npos) << e;
  EXPECT_NE(e.find("100"), std::string::npos) << e;
  e = ParseColorTableYaml("colors:\n  - {name: red, L: [20, 80], a: [0, 1], b: [0, 1], hue: 3}\n",
                          "my.yaml", &t);
  EXPECT_NE(e.find("hue"), std::string::npos) << e;
  e = ParseColorTableYaml("colours: []\n", "my.yaml", &t);
  EXPECT_NE(e.find("colours"), std::string::npos) << e;
  e = ParseColorTableYaml("colors:\n  - {name: red, L: [20, 80], a: [0, 1]}\n", "my.yaml", &t);
  EXPECT_NE(e.find("required"), std::string::npos) << e;
  e = ParseColorTableYaml(
      "colors:\n  - {name: red, L: [2, 8], a: [0, 1], b: [0, 1]}\n"
      "  - {name: red, L: [2, 8], a: [0, 1], b: [0, 1]}\n",
      "my.yaml", &t);
  EXPECT_NE(e.find("duplicated"), std::string::npos) << e;
  e = ParseColorTableYaml(
      "colors:\n  - {name: red, L: [2, 8], a: [0, 1], b: [0, 1], shape: star}\n", "my.yaml", &t);
  EXPECT_NE(e.find("shape"), std::string::npos) << e;
  EXPECT_NE(LoadColorTableYaml("/nonexistent.yaml", &t).find("/nonexistent.yaml"),
            std::string::npos);
}

TEST(ColorTable, ShippedColorsYamlLoads) {
  ColorTable t;
  EXPECT_EQ(LoadColorTableYaml(std::string(MAGPIE_SOURCE_DIR) + "/bringup/config/colors.yaml", &t),
            "");
  EXPECT_GE(t.classes.size(), 3u);
}

// With 8 bits and one sample per bin the LUT is exactly OpenCV's 8-bit Lab + inRange.
TEST(ColorLut, FullResolutionLutIsExact) {
  ColorTable t;
  ASSERT_EQ(ParseColorTableYaml(kTable, "t", &t), "");
  ColorLut lut(t, ColorLutOptions{8, 1});
  ASSERT_FALSE(lut.empty());
  std::mt19937 rng(1);
  cv::Mat rgb(1, 20000, CV_8UC3), lab;
  for (int i = 0; i < rgb.cols; ++i) {
    rgb.at<cv::Vec3b>(0, i) = cv::Vec3b(rng() & 255, rng() & 255, rng() & 255);
  }
  cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);
  for (int i = 0; i < rgb.cols; ++i) {
    int expected = 0;
    for (size_t k = 0; k < t.classes.size() && expected == 0; ++k) {
      for (const LabBox& box : t.classes[k].boxes) {
        if (InBox(ToLab8Box(box), lab.at<cv::Vec3b>(0, i))) expected = static_cast<int>(k) + 1;
      }
    }
    const cv::Vec3b c = rgb.at<cv::Vec3b>(0, i);
    ASSERT_EQ(lut.Classify(c[0], c[1], c[2]), expected) << i;
  }
}

// The quantised 64^3 LUT differs from the exact classification only near box faces.
TEST(ColorLut, QuantisedLutAgreesAlmostEverywhere) {
  ColorTable t;
  ASSERT_EQ(ParseColorTableYaml(kTable, "t", &t), "");
  ColorLut lut(t, ColorLutOptions{6, 2});
  ColorLut exact(t, ColorLutOptions{8, 1});
  std::mt19937 rng(2);
  int differ = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const std::uint8_t r = rng() & 255, g = rng() & 255, b = rng() & 255;
    if (lut.Classify(r, g, b) != exact.Classify(r, g, b)) ++differ;
  }
  EXPECT_LT(differ, n / 100);  // < 1 %
  // Pure class colours far from the faces are classified.
  EXPECT_EQ(lut.Classify(200, 30, 30), 1);
  EXPECT_EQ(lut.Classify(30, 60, 200), 2);
  EXPECT_EQ(lut.Classify(250, 250, 250), 3);
  EXPECT_EQ(lut.Classify(90, 110, 70), 0);
}

TEST(ColorLut, OptionsValidate) {
  EXPECT_TRUE((ColorLutOptions{6, 2}).IsValid());
  EXPECT_NE((ColorLutOptions{3, 1}).Validate().find("bits"), std::string::npos);
  EXPECT_NE((ColorLutOptions{6, 5}).Validate().find("samples_per_axis"), std::string::npos);
}

}  // namespace
}  // namespace magpie::perception
