// PNG through libpng's simplified API (png_image_write_to_file), which reports errors by
// return value, so no longjmp crosses C++ frames.
#include "isoparam/detail/image_io.hpp"

#include <png.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "isoparam/atomic_file.hpp"
#include "isoparam/error.hpp"

namespace isoparam::detail {

void write_whole_file(const std::string& path, std::string_view data, const std::string& what) {
  write_file_atomically(path, data, what);
}

namespace {

void write_png(const std::string& path, std::uint32_t width, std::uint32_t height,
               png_uint_32 format, const void* pixels, png_int_32 stride, const std::string& what) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = width;
  image.height = height;
  image.format = format;
  AtomicFile out(path);  // libpng writes the temporary through our stream; renamed when done
  const int ok = png_image_write_to_stdio(&image, out.file(), 0, pixels, stride, nullptr);
  if (!ok) {
    const std::string message = image.message;
    png_image_free(&image);
    throw IoError(what + " '" + path + "': " + message +
                  "; check that the folder exists and is writable");
  }
  png_image_free(&image);
  out.commit();
}

}  // namespace

void write_png_rgb8(const std::string& path, std::uint32_t width, std::uint32_t height,
                    std::span<const std::uint8_t> pixels, const std::string& what) {
  if (width == 0 || height == 0 || pixels.size() != static_cast<std::size_t>(width) * height * 3)
    throw InvalidInput(what + " '" + path + "': image of " + std::to_string(width) + " x " +
                       std::to_string(height) + " pixels has " + std::to_string(pixels.size()) +
                       " bytes; expected 3 per pixel");
  write_png(path, width, height, PNG_FORMAT_RGB, pixels.data(), static_cast<png_int_32>(width * 3),
            what);
}

void write_png_rgba16(const std::string& path, std::uint32_t width, std::uint32_t height,
                      std::span<const std::uint16_t> pixels, const std::string& what) {
  if (width == 0 || height == 0 || pixels.size() != static_cast<std::size_t>(width) * height * 4)
    throw InvalidInput(what + " '" + path + "': image of " + std::to_string(width) + " x " +
                       std::to_string(height) + " pixels has " + std::to_string(pixels.size()) +
                       " samples; expected 4 per pixel");
  // The stride is in components for 16-bit formats.
  write_png(path, width, height, PNG_FORMAT_LINEAR_RGB_ALPHA, pixels.data(),
            static_cast<png_int_32>(width * 4), what);
}

}  // namespace isoparam::detail
