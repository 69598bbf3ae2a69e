#include "magpie/perception/color_table.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/imgproc.hpp>

namespace magpie::perception {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string CheckRange(const std::string& key, double lo, double hi, double min, double max) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo < min || hi > max || lo > hi) {
    return key + ": [" + Num(lo) + ", " + Num(hi) + "] expected " + Num(min) +
           " <= lo <= hi <= " + Num(max);
  }
  return "";
}

int Clamp8(double v) { return static_cast<int>(std::clamp(v, 0.0, 255.0)); }

}  // namespace

const char* ShapeName(Shape shape) {
  switch (shape) {
    case Shape::kUnknown:
      return "unknown";
    case Shape::kDisc:
      return "disc";
    case Shape::kSquare:
      return "square";
  }
  return "unknown";
}

std::string LabBox::Validate() const {
  if (auto e = CheckRange("L", l_min, l_max, 0.0, 100.0); !e.empty()) return e;
  if (auto e = CheckRange("a", a_min, a_max, -128.0, 127.0); !e.empty()) return e;
  if (auto e = CheckRange("b", b_min, b_max, -128.0, 127.0); !e.empty()) return e;
  return "";
}

std::string ColorClass::Validate() const {
  if (name.empty()) return "name: empty, expected a non-empty colour name";
  if (boxes.empty() || boxes.size() > 16) {
    return "boxes: " + std::to_string(boxes.size()) + " Lab boxes, expected 1..16";
  }
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (auto e = boxes[i].Validate(); !e.empty()) {
      return boxes.size() == 1 ? e : "boxes[" + std::to_string(i) + "]." + e;
    }
  }
  if (!(diameter_m > 0.0 && diameter_m <= 10.0)) {
    return "diameter_m: " + Num(diameter_m) + " expected in (0, 10]";
  }
  return "";
}

std::string ColorTable::Validate() const {
  if (classes.empty() || classes.size() > 254) {
    return "colors: " + std::to_string(classes.size()) + " classes, expected 1..254";
  }
  std::set<std::string> names;
  for (size_t i = 0; i < classes.size(); ++i) {
    if (auto e = classes[i].Validate(); !e.empty()) {
      return "colors[" + std::to_string(i) + "]." + e;
    }
    if (!names.insert(classes[i].name).second) {
      return "colors[" + std::to_string(i) + "].name: '" + classes[i].name +
             "' duplicated, expected unique names";
    }
  }
  return "";
}

int ColorTable::Find(const std::string& name) const {
  for (size_t i = 0; i < classes.size(); ++i) {
    if (classes[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::string ParseColorTableYaml(const std::string& text, const std::string& source,
                                ColorTable* table) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const std::exception& e) {
    return source + ": cannot parse YAML: " + e.what();
  }
  if (!root.IsMap()) return source + ": expected a map with key 'colors'";
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (key != "colors") return source + ": " + key + ": unknown key, expected only 'colors'";
  }
  const YAML::Node colors = root["colors"];
  if (!colors || !colors.IsSequence()) {
    return source + ": colors: missing or not a list, expected a list of colour classes";
  }
  ColorTable out;
  for (size_t i = 0; i < colors.size(); ++i) {
    const YAML::Node c = colors[i];
    const std::string where = source + ": colors[" + std::to_string(i) + "]";
    if (!c.IsMap()) return where + ": expected a map {name, L, a, b, diameter_m, shape}";
    ColorClass cc;
    LabBox single;
    bool has_single = false;
    // Reads an interval key of a box map into box; "" or an error naming key.
    auto read_interval = [&](const std::string& key, const YAML::Node& v, const std::string& at,
                             LabBox* box) -> std::string {
      if (!v.IsSequence() || v.size() != 2) return at + "." + key + ": expected a list [min, max]";
      double lo, hi;
      try {
        lo = v[0].as<double>();
        hi = v[1].as<double>();
      } catch (const std::exception&) {
        return at + "." + key + ": expected numbers [min, max]";
      }
      if (key == "L") {
        box->l_min = lo;
        box->l_max = hi;
      }
      if (key == "a") {
        box->a_min = lo;
        box->a_max = hi;
      }
      if (key == "b") {
        box->b_min = lo;
        box->b_max = hi;
      }
      return "";
    };
    for (const auto& kv : c) {
      const std::string key = kv.first.as<std::string>();
      const YAML::Node v = kv.second;
      try {
        if (key == "name") {
          cc.name = v.as<std::string>();
        } else if (key == "L" || key == "a" || key == "b") {
          if (auto e = read_interval(key, v, where, &single); !e.empty()) return e;
          has_single = true;
        } else if (key == "boxes") {
          if (!v.IsSequence() || v.size() == 0) {
            return where + ".boxes: expected a non-empty list of {L, a, b}";
          }
          for (size_t k = 0; k < v.size(); ++k) {
            const std::string at = where + ".boxes[" + std::to_string(k) + "]";
            if (!v[k].IsMap()) return at + ": expected a map {L, a, b}";
            LabBox box;
            for (const auto& bk : v[k]) {
              const std::string bkey = bk.first.as<std::string>();
              if (bkey != "L" && bkey != "a" && bkey != "b") {
                return at + "." + bkey + ": unknown key, expected L, a, b";
              }
              if (auto e = read_interval(bkey, bk.second, at, &box); !e.empty()) return e;
            }
            if (!v[k]["L"] || !v[k]["a"] || !v[k]["b"]) return at + ": L, a and b are all required";
            if (auto e = box.Validate(); !e.empty()) return at + "." + e;
            cc.boxes.push_back(box);
          }
        } else if (key == "diameter_m") {
          cc.diameter_m = v.as<double>();
        } else if (key == "shape") {
          const std::string s = v.as<std::string>();
          if (s == "disc")
            cc.shape = Shape::kDisc;
          else if (s == "square")
            cc.shape = Shape::kSquare;
          else if (s == "any")
            cc.shape = Shape::kUnknown;
          else
            return where + ".shape: '" + s + "' expected disc, square or any";
        } else {
          return where + "." + key +
                 ": unknown key, expected name, L, a, b, boxes, diameter_m, shape";
        }
      } catch (const std::exception&) {
        return where + "." + key + ": wrong type, expected " +
               (key == "name" || key == "shape" ? "a string" : "numbers");
      }
    }
    if (!c["name"]) return where + ".name: missing, expected a colour name";
    if (has_single && !cc.boxes.empty()) return where + ": give either L, a, b or boxes, not both";
    if (has_single) {
      if (!c["L"] || !c["a"] || !c["b"]) return where + ": L, a and b are all required";
      cc.boxes.push_back(single);
    }
    if (cc.boxes.empty()) return where + ": L, a and b (or boxes) are required";
    if (auto e = cc.Validate(); !e.empty()) return where + "." + e;
    out.classes.push_back(cc);
  }
  if (auto e = out.Validate(); !e.empty()) return source + ": " + e;
  *table = std::move(out);
  return "";
}

std::string LoadColorTableYaml(const std::string& path, ColorTable* table) {
  std::ifstream in(path);
  if (!in) return path + ": cannot open file";
  std::stringstream text;
  text << in.rdbuf();
  return ParseColorTableYaml(text.str(), path, table);
}

std::string ColorTableToYaml(const ColorTable& table) {
  std::ostringstream s;
  s << "# Colour classes: CIE L*a*b* boxes (L* 0..100, a*/b* -128..127), expected diameter\n"
       "# and shape. Loaded by magpie::perception::LoadColorTableYaml.\n"
       "colors:\n";
  auto box_text = [](const LabBox& b) {
    std::ostringstream t;
    t << "L: [" << b.l_min << ", " << b.l_max << "], a: [" << b.a_min << ", " << b.a_max
      << "], b: [" << b.b_min << ", " << b.b_max << "]";
    return t.str();
  };
  for (const auto& c : table.classes) {
    const std::string tail = ", diameter_m: " + Num(c.diameter_m) + ", shape: " +
                             (c.shape == Shape::kUnknown ? "any" : ShapeName(c.shape));
    if (c.boxes.size() == 1) {
      s << "  - {name: " << c.name << ", " << box_text(c.boxes[0]) << tail << "}\n";
    } else {
      s << "  - name: " << c.name << "\n    diameter_m: " << c.diameter_m
        << "\n    shape: " << (c.shape == Shape::kUnknown ? "any" : ShapeName(c.shape))
        << "\n    boxes:\n";
      for (const LabBox& b : c.boxes) s << "      - {" << box_text(b) << "}\n";
    }
  }
  return s.str();
}

void RgbToLab8(std::uint8_t r, std::uint8_t g, std::uint8_t b, double* l, double* a, double* bb) {
  cv::Mat rgb(1, 1, CV_8UC3), lab;
  rgb.at<cv::Vec3b>(0, 0) = cv::Vec3b(r, g, b);
  cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);
  const cv::Vec3b v = lab.at<cv::Vec3b>(0, 0);
  *l = v[0] * 100.0 / 255.0;
  *a = v[1] - 128.0;
  *bb = v[2] - 128.0;
}

Lab8Box ToLab8Box(const LabBox& c) {
  constexpr double kEps = 1e-9;
  Lab8Box box;
  box.l_lo = Clamp8(std::ceil(c.l_min * 255.0 / 100.0 - kEps));
  box.l_hi = Clamp8(std::floor(c.l_max * 255.0 / 100.0 + kEps));
  box.a_lo = Clamp8(std::ceil(c.a_min + 128.0 - kEps));
  box.a_hi = Clamp8(std::floor(c.a_max + 128.0 + kEps));
  box.b_lo = Clamp8(std::ceil(c.b_min + 128.0 - kEps));
  box.b_hi = Clamp8(std::floor(c.b_max + 128.0 + kEps));
  return box;
}

std::string ColorLutOptions::Validate() const {
  if (bits < 4 || bits > 8) return "bits: " + std::to_string(bits) + " expected in [4, 8]";
  const int max_samples = 1 << (8 - bits);
  if (samples_per_axis < 1 || samples_per_axis > max_samples) {
    return "samples_per_axis: " + std::to_string(samples_per_axis) + " expected in [1, " +
           std::to_string(max_samples) + "] for bits=" + std::to_string(bits);
  }
  return "";
}

ColorLut::ColorLut(const ColorTable& table, const ColorLutOptions& options) {
  if (!options.IsValid() || !table.IsValid()) return;
  bits_ = options.bits;
  const int bins = 1 << bits_;
  const int bin_width = 1 << (8 - bits_);
  const int samples = options.samples_per_axis;
  // Sample positions inside a bin, spread evenly: offsets (k + 0.5) * width / samples.
  std::vector<int> offsets(samples);
  for (int k = 0; k < samples; ++k) offsets[k] = ((2 * k + 1) * bin_width) / (2 * samples);
  std::vector<Lab8Box> boxes;
  std::vector<int> box_class;
  for (size_t k = 0; k < table.classes.size(); ++k) {
    for (const LabBox& b : table.classes[k].boxes) {
      boxes.push_back(ToLab8Box(b));
      box_class.push_back(static_cast<int>(k) + 1);
    }
  }
  const int num_classes = static_cast<int>(table.classes.size()) + 1;

  lut_.assign(static_cast<size_t>(bins) * bins * bins, 0);
  // One cvtColor call per red bin plane: bins^2 * samples^3 colours.
  const int per_bin = samples * samples * samples;
  cv::Mat rgb(bins * bins, per_bin, CV_8UC3), lab;
  std::vector<int> votes(num_classes);
  for (int rb = 0; rb < bins; ++rb) {
    for (int gb = 0; gb < bins; ++gb) {
      for (int bb = 0; bb < bins; ++bb) {
        cv::Vec3b* row = rgb.ptr<cv::Vec3b>(gb * bins + bb);
        int k = 0;
        for (int sr : offsets) {
          for (int sg : offsets) {
            for (int sb : offsets) {
              row[k++] = cv::Vec3b(static_cast<uchar>(rb * bin_width + sr),
                                   static_cast<uchar>(gb * bin_width + sg),
                                   static_cast<uchar>(bb * bin_width + sb));
            }
          }
        }
      }
    }
    cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);
    for (int gb = 0; gb < bins; ++gb) {
      for (int bb = 0; bb < bins; ++bb) {
        const cv::Vec3b* row = lab.ptr<cv::Vec3b>(gb * bins + bb);
        std::fill(votes.begin(), votes.end(), 0);
        for (int k = 0; k < per_bin; ++k) {
          const cv::Vec3b v = row[k];
          int cls = 0;
          for (size_t c = 0; c < boxes.size(); ++c) {
            const Lab8Box& x = boxes[c];
            if (v[0] >= x.l_lo && v[0] <= x.l_hi && v[1] >= x.a_lo && v[1] <= x.a_hi &&
                v[2] >= x.b_lo && v[2] <= x.b_hi) {
              cls = box_class[c];
              break;
            }
          }
          ++votes[cls];
        }
        const int best =
            static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
        lut_[(static_cast<size_t>(rb) << (2 * bits_)) | (static_cast<size_t>(gb) << bits_) |
             static_cast<size_t>(bb)] = static_cast<std::uint8_t>(best);
      }
    }
  }
}

}  // namespace magpie::perception
