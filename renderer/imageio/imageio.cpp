// PNG (libpng's simplified API) and JPEG (TurboJPEG) encoding and decoding, and image files.
// Depends on: renderer/core, libpng, libturbojpeg.
#include "renderer/imageio/imageio.h"

#include <png.h>
#include <turbojpeg.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <fstream>
#include <iterator>
#include <memory>

#include "renderer/core/errors.h"

namespace ivie::imageio {

namespace {

// Decoders refuse images larger than this many pixels (4 bytes each): a hostile header must not
// make us allocate gigabytes.
constexpr std::uint64_t kMaxDecodedPixels = std::uint64_t{1} << 28;

UserError image_error(const std::string& what) { return UserError("bad_image", "", what); }

void check_decoded_size(std::uint64_t w, std::uint64_t h, const char* format) {
  if (w == 0 || h == 0 || w * h > kMaxDecodedPixels || w > 65535 || h > 65535)
    throw image_error(std::string(format) + ": image size " + std::to_string(w) + "x" +
                      std::to_string(h) + " is empty or too large");
}

// RAII for the simplified-API png_image, which owns libpng state between begin and finish.
struct PngImage {
  png_image img{};
  PngImage() { img.version = PNG_IMAGE_VERSION; }
  ~PngImage() { png_image_free(&img); }
  PngImage(const PngImage&) = delete;
  PngImage& operator=(const PngImage&) = delete;
};

// One TurboJPEG handle per thread and direction: creating one per call costs more than small
// frames take to encode.
using TjHandle = std::unique_ptr<void, int (*)(tjhandle)>;

tjhandle compressor() {
  thread_local TjHandle h(tjInitCompress(), tjDestroy);
  assert(h && "imageio::compressor(): tjInitCompress failed");
  return h.get();
}

tjhandle decompressor() {
  thread_local TjHandle h(tjInitDecompress(), tjDestroy);
  assert(h && "imageio::decompressor(): tjInitDecompress failed");
  return h.get();
}

int tj_subsampling(ChromaSubsampling s) {
  switch (s) {
    case ChromaSubsampling::s444: return TJSAMP_444;
    case ChromaSubsampling::s422: return TJSAMP_422;
    case ChromaSubsampling::s420: return TJSAMP_420;
    case ChromaSubsampling::gray: return TJSAMP_GRAY;
  }
  return TJSAMP_420;
}

[[maybe_unused]] bool well_formed(const Image& image) {
  return image.width > 0 && image.height > 0 &&
         image.rgba.size() == static_cast<std::size_t>(image.width) * image.height * 4;
}

std::string lower_extension(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool is_png(const std::string& ext) { return ext == "png"; }
bool is_jpeg(const std::string& ext) { return ext == "jpg" || ext == "jpeg"; }

UserError extension_error(const std::string& path) {
  return UserError("invalid_field", path, path + ": unknown image type (use .png, .jpg or .jpeg)");
}

}  // namespace

ChromaSubsampling parse_subsampling(const std::string& name) {
  if (name == "444") return ChromaSubsampling::s444;
  if (name == "422") return ChromaSubsampling::s422;
  if (name == "420") return ChromaSubsampling::s420;
  if (name == "gray") return ChromaSubsampling::gray;
  throw field_error("image.subsampling", "must be one of 444, 422, 420, gray");
}

std::vector<std::uint8_t> encode_png(const Image& image) {
  assert(well_formed(image) && "imageio::encode_png(): empty or inconsistent image");
  PngImage png;
  png.img.width = static_cast<png_uint_32>(image.width);
  png.img.height = static_cast<png_uint_32>(image.height);
  png.img.format = PNG_FORMAT_RGBA;
  png_alloc_size_t size = 0;
  // First call sizes the stream, second writes it: no intermediate buffer.
  if (!png_image_write_to_memory(&png.img, nullptr, &size, 0, image.rgba.data(), 0, nullptr))
    throw image_error(std::string("PNG: ") + png.img.message);
  std::vector<std::uint8_t> out(size);
  if (!png_image_write_to_memory(&png.img, out.data(), &size, 0, image.rgba.data(), 0, nullptr))
    throw image_error(std::string("PNG: ") + png.img.message);
  out.resize(size);
  return out;
}

std::vector<std::uint8_t> encode_jpeg(const Image& image, int quality, ChromaSubsampling subsampling) {
  assert(well_formed(image) && "imageio::encode_jpeg(): empty or inconsistent image");
  if (quality < 1 || quality > 100) throw field_error("image.quality", "must be in [1, 100]");
  const int samp = tj_subsampling(subsampling);
  // Compress into a buffer of the worst-case size so TurboJPEG never reallocates or copies.
  std::vector<std::uint8_t> out(tjBufSize(image.width, image.height, samp));
  unsigned char* dst = out.data();
  unsigned long size = out.size();
  tjhandle h = compressor();
  if (tjCompress2(h, image.rgba.data(), image.width, image.width * 4, image.height, TJPF_RGBX, &dst,
                  &size, samp, quality, TJFLAG_NOREALLOC | TJFLAG_ACCURATEDCT) != 0)
    throw image_error(std::string("JPEG: ") + tjGetErrorStr2(h));
  out.resize(size);
  out.shrink_to_fit();  // the worst case is ~6x the usual JPEG: cached frames keep only theirs
  return out;
}

Image decode_png(std::span<const std::uint8_t> bytes) {
  PngImage png;
  if (!png_image_begin_read_from_memory(&png.img, bytes.data(), bytes.size()))
    throw image_error(std::string("PNG: ") + png.img.message);
  check_decoded_size(png.img.width, png.img.height, "PNG");
  png.img.format = PNG_FORMAT_RGBA;
  Image out(static_cast<int>(png.img.width), static_cast<int>(png.img.height));
  if (!png_image_finish_read(&png.img, nullptr, out.rgba.data(), 0, nullptr))
    throw image_error(std::string("PNG: ") + png.img.message);
  return out;
}

Image decode_jpeg(std::span<const std::uint8_t> bytes) {
  tjhandle h = decompressor();
  int w = 0, hgt = 0, samp = 0, colorspace = 0;
  auto* src = const_cast<unsigned char*>(bytes.data());  // TurboJPEG 2's API is not const-correct
  const auto len = static_cast<unsigned long>(bytes.size());
  if (tjDecompressHeader3(h, src, len, &w, &hgt, &samp, &colorspace) != 0)
    throw image_error(std::string("JPEG: ") + tjGetErrorStr2(h));
  check_decoded_size(static_cast<std::uint64_t>(w), static_cast<std::uint64_t>(hgt), "JPEG");
  Image out(w, hgt);
  if (tjDecompress2(h, src, len, out.rgba.data(), w, w * 4, hgt, TJPF_RGBA, TJFLAG_ACCURATEDCT) != 0)
    throw image_error(std::string("JPEG: ") + tjGetErrorStr2(h));
  return out;
}

void write_image(const std::string& path, const Image& image, int quality,
                 ChromaSubsampling subsampling) {
  const std::string ext = lower_extension(path);
  std::vector<std::uint8_t> bytes;
  if (is_png(ext))
    bytes = encode_png(image);
  else if (is_jpeg(ext))
    bytes = encode_jpeg(image, quality, subsampling);
  else
    throw extension_error(path);
  std::ofstream f(path, std::ios::binary);
  if (!f) throw file_error(path, "cannot open for writing");
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) throw file_error(path, "write failed");
}

Image read_image(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (!is_png(ext) && !is_jpeg(ext)) throw extension_error(path);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw file_error(path, "cannot open for reading");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  try {
    return is_png(ext) ? decode_png(bytes) : decode_jpeg(bytes);
  } catch (const UserError& e) {
    throw file_error(path, e.what());
  }
}

}  // namespace ivie::imageio
