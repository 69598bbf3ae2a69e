// Colour classes defined by CIE L*a*b* boxes (paper, "Object Tracking Pipeline", step 1) and the
// precomputed RGB -> class lookup table that replaces the per-frame Lab conversion.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace magpie::perception {

// Shapes the classifier can tell apart from contour properties.
enum class Shape : std::uint8_t { kUnknown = 0, kDisc, kSquare };
const char* ShapeName(Shape shape);

// A box in CIE L*a*b* (CIE units: L* in [0, 100], a*, b* in [-128, 127]), closed intervals.
struct LabBox {
  double l_min = 0.0, l_max = 100.0;     // L* [0, 100], l_min <= l_max
  double a_min = -128.0, a_max = 127.0;  // a* [-128, 127], a_min <= a_max
  double b_min = -128.0, b_max = 127.0;  // b* [-128, 127], b_min <= b_max

  std::string Validate() const;
  bool Contains(double l, double a, double b) const {
    return l >= l_min && l <= l_max && a >= a_min && a <= a_max && b >= b_min && b <= b_max;
  }
};

// One colour class: the union of one or more Lab boxes. One box is the paper's thresholding;
// a stack of boxes sliced along L* (as magpie_tune_colors --fit-slices fits them) follows a
// colour whose chroma grows with brightness (shading, vignetting) without swallowing a duller
// background of similar hue (a green disc on bright grass). The first class (file order) that
// contains a colour wins.
struct ColorClass {
  std::string name;            // unique, non-empty (e.g. "red")
  std::vector<LabBox> boxes;   // 1..16 boxes
  double diameter_m = 0.2;     // expected object diameter [m], (0, 10]
  Shape shape = Shape::kDisc;  // the shape objects of this colour have (kUnknown: any shape)

  std::string Validate() const;
  bool Contains(double l, double a, double b) const {
    for (const LabBox& x : boxes) {
      if (x.Contains(l, a, b)) return true;
    }
    return false;
  }
};

struct ColorTable {
  std::vector<ColorClass> classes;  // 1..254 classes; class id = index + 1, 0 = background

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
  // Index of the class named `name`, or -1.
  int Find(const std::string& name) const;
};

// Loads
//   colors:
//     - {name: red, L: [lo, hi], a: [lo, hi], b: [lo, hi], diameter_m: 0.2, shape: disc}
//     - name: green                       # or several boxes
//       boxes: [{L: [lo, hi], a: [lo, hi], b: [lo, hi]}, ...]
//       diameter_m: 0.2
// Unknown keys are errors. Returns "" on success, else "<file>: <key>: <problem>, expected ...".
std::string LoadColorTableYaml(const std::string& path, ColorTable* table);
std::string ParseColorTableYaml(const std::string& text, const std::string& source_name,
                                ColorTable* table);
// Writes a table in the same format (used by magpie_tune_colors --fit).
std::string ColorTableToYaml(const ColorTable& table);

// Converts one 8-bit colour to CIE Lab with OpenCV's 8-bit cvtColor semantics (L in [0,100],
// a, b in [-128, 127] after undoing OpenCV's 8-bit scaling L*255/100, a+128, b+128).
void RgbToLab8(std::uint8_t r, std::uint8_t g, std::uint8_t b, double* l, double* a, double* bb);

// True if the 8-bit OpenCV Lab triple (L8 = L*255/100, a8 = a+128, b8 = b+128) is in the class.
// Exact integer semantics used by both the LUT and the OpenCV baseline's cv::inRange.
struct Lab8Box {
  int l_lo, l_hi, a_lo, a_hi, b_lo, b_hi;
};
Lab8Box ToLab8Box(const LabBox& box);

// RGB -> class id lookup, quantised to `bits` per channel ((1<<bits)^3 entries).
struct ColorLutOptions {
  int bits = 6;              // bits per channel, [4, 8]; 6 -> 64^3 = 256 KiB
  int samples_per_axis = 2;  // colours sampled per bin and axis for the majority vote,
                             // [1, 2^(8-bits)]; ties go to the background
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

class ColorLut {
public:
  ColorLut() = default;
  // Builds the table once: every sampled colour is converted with cv::cvtColor(COLOR_RGB2Lab)
  // on CV_8UC3 (the same conversion a per-frame pipeline would do) and tested against the Lab8
  // boxes; each bin gets the majority class of its samples.
  ColorLut(const ColorTable& table, const ColorLutOptions& options);

  int bits() const { return bits_; }
  bool empty() const { return lut_.empty(); }
  // Class id (0 = background) of an 8-bit RGB colour.
  std::uint8_t Classify(std::uint8_t r, std::uint8_t g, std::uint8_t b) const {
    const int s = 8 - bits_;
    return lut_[(static_cast<unsigned>(r >> s) << (2 * bits_)) |
                (static_cast<unsigned>(g >> s) << bits_) | static_cast<unsigned>(b >> s)];
  }
  const std::uint8_t* data() const { return lut_.data(); }

private:
  int bits_ = 0;
  std::vector<std::uint8_t> lut_;
};

}  // namespace magpie::perception
