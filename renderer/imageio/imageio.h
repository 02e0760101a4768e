// Image files and streams: PNG through libpng, JPEG through TurboJPEG straight from the RGBA
// buffer. Depends on: renderer/core (Image, errors), libpng, libturbojpeg.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "renderer/core/image.h"

namespace ivie::imageio {

enum class ChromaSubsampling { s444, s422, s420, gray };

// The scene's image.subsampling ("444", "422", "420", "gray"); anything else is a UserError.
ChromaSubsampling parse_subsampling(const std::string& name);

// A lossless RGBA PNG of the image.
std::vector<std::uint8_t> encode_png(const Image& image);
// A baseline JPEG (quality 1..100); the alpha channel is ignored.
std::vector<std::uint8_t> encode_jpeg(const Image& image, int quality,
                                      ChromaSubsampling subsampling = ChromaSubsampling::s420);
// Decodes a PNG of any colour type and bit depth to 8-bit RGBA; UserError when it is not one.
Image decode_png(std::span<const std::uint8_t> bytes);
// Decodes a JPEG to RGBA with alpha 255; UserError when it is not one.
Image decode_jpeg(std::span<const std::uint8_t> bytes);

// Writes a .png, or a .jpg/.jpeg with the given quality and subsampling (extension in any case).
void write_image(const std::string& path, const Image& image, int quality = 90,
                 ChromaSubsampling subsampling = ChromaSubsampling::s420);
// Reads a .png, .jpg or .jpeg file.
Image read_image(const std::string& path);

}  // namespace ivie::imageio
