// PNG picture of the parameter domain: render_domain() written through libpng's simplified
// API (png_image_write_to_file), which reports errors by return value, so no longjmp
// crosses C++ frames.
#include <png.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/render.hpp"

namespace isoparam {

void write_domain_png(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options) {
  const RgbImage img = render_domain(mesh, uv, lines, options);
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = img.width;
  image.height = img.height;
  image.format = PNG_FORMAT_RGB;
  const auto stride = static_cast<png_int_32>(img.width * 3);
  const int ok =
      png_image_write_to_file(&image, path.c_str(), 0, img.pixels.data(), stride, nullptr);
  if (!ok) {
    const std::string message = image.message;
    png_image_free(&image);
    std::remove(path.c_str());
    throw IoError("domain PNG '" + path + "': " + message +
                  "; check that the folder exists and is writable");
  }
  png_image_free(&image);
}

}  // namespace isoparam
