// A non-owning view of an 8-bit, 3-channel image, shaped like sensor_msgs/Image so that a DDS
// adapter can pass the message's bytes without copying.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace magpie::perception {

struct ImageView {
  int width = 0;                       // [px], > 0
  int height = 0;                      // [px], > 0
  std::size_t step = 0;                // bytes per row, >= 3 * width (sensor_msgs/Image.step)
  std::string encoding;                // "rgb8" or "bgr8" (sensor_msgs/image_encodings)
  const std::uint8_t* data = nullptr;  // first byte of row 0; not owned
  std::size_t size = 0;                // bytes available at data (sensor_msgs/Image.data.size()),
                                       // >= step * height
};

enum class ImageError {
  kNone = 0,
  kEncoding,  // encoding is not "rgb8"/"bgr8"
  kZeroSize,  // width or height <= 0, or data == nullptr
  kStep,      // step < 3 * width, or size < step * height
};

// Checks a view; on error *message (if given) names the field and the expected value.
ImageError CheckImage(const ImageView& image, std::string* message = nullptr);

const char* ImageErrorName(ImageError error);

}  // namespace magpie::perception
