#include "magpie/perception/image_view.hpp"

namespace magpie::perception {

ImageError CheckImage(const ImageView& image, std::string* message) {
  auto fail = [&](ImageError e, const std::string& text) {
    if (message != nullptr) *message = text;
    return e;
  };
  if (image.encoding != "rgb8" && image.encoding != "bgr8") {
    return fail(ImageError::kEncoding,
                "encoding='" + image.encoding + "' expected 'rgb8' or 'bgr8'");
  }
  if (image.width <= 0 || image.height <= 0 || image.data == nullptr) {
    return fail(ImageError::kZeroSize, "width=" + std::to_string(image.width) +
                                           " height=" + std::to_string(image.height) +
                                           " expected > 0 with non-null data");
  }
  const std::size_t min_step = 3u * static_cast<std::size_t>(image.width);
  if (image.step < min_step) {
    return fail(ImageError::kStep, "step=" + std::to_string(image.step) +
                                       " expected >= " + std::to_string(min_step) + " (3 * width)");
  }
  const std::size_t needed = image.step * static_cast<std::size_t>(image.height);
  if (image.size < needed) {
    return fail(ImageError::kStep, "data size=" + std::to_string(image.size) +
                                       " expected >= step * height = " + std::to_string(needed));
  }
  if (message != nullptr) message->clear();
  return ImageError::kNone;
}

const char* ImageErrorName(ImageError error) {
  switch (error) {
    case ImageError::kNone:
      return "none";
    case ImageError::kEncoding:
      return "encoding";
    case ImageError::kZeroSize:
      return "zero_size";
    case ImageError::kStep:
      return "step";
  }
  return "unknown";
}

}  // namespace magpie::perception
