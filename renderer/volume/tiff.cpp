// TIFF loader through libtiff: multi-page stacks, ImageJ hyperstack metadata and OME-XML, stripped
// or tiled, either byte order; and its plane reader (one page at a time). Depends on: detail.h,
// libtiff (4.5: per-handle error handlers), pugixml (OME-XML).
#include <tiffio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <pugixml.hpp>
#include <sstream>

#include "renderer/core/errors.h"
#include "renderer/volume/channel_colors.h"
#include "renderer/volume/detail.h"

namespace ivie::volume {
namespace {

// libtiff's messages for one open file, so errors can name the file and say what libtiff saw.
struct Messages {
  std::string last_error;
};

int on_error(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  char text[512];
  std::vsnprintf(text, sizeof text, fmt, ap);
  auto& m = *static_cast<Messages*>(user);
  m.last_error = printable(std::string(module ? module : "libtiff") + ": " + text, sizeof text);
  return 1;  // handled: libtiff's default handler would print to stderr
}

// Warnings (e.g. ImageJ's private tags 50838/50839) are not the user's problem.
int on_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct TiffCloser {
  void operator()(TIFF* t) const { TIFFClose(t); }
};

// An open TIFF with its message sink; move-only through the unique_ptr.
class TiffFile {
 public:
  TiffFile(const std::string& path, std::size_t max_alloc) : path_(path) {
    messages_ = std::make_unique<Messages>();
    TIFFOpenOptions* opts = TIFFOpenOptionsAlloc();
    TIFFOpenOptionsSetErrorHandlerExtR(opts, on_error, messages_.get());
    TIFFOpenOptionsSetWarningHandlerExtR(opts, on_warning, nullptr);
    TIFFOpenOptionsSetMaxSingleMemAlloc(
        opts, static_cast<tmsize_t>(std::min<std::size_t>(max_alloc, 1ull << 62)));
    tif_.reset(TIFFOpenExt(path.c_str(), "r", opts));
    TIFFOpenOptionsFree(opts);
    if (!tif_) throw fail("not a readable TIFF file");
  }
  TIFF* get() const { return tif_.get(); }
  // Forgets libtiff's last message, so has_error() tells whether the next call reported one.
  void clear_error() const { messages_->last_error.clear(); }
  bool has_error() const { return !messages_->last_error.empty(); }
  // A file_error with `what` and libtiff's last message.
  UserError fail(const std::string& what) const {
    const auto& e = messages_->last_error;
    return file_error(path_, e.empty() ? what : what + " (" + e + ")");
  }

 private:
  std::string path_;
  std::unique_ptr<Messages> messages_;  // stable address for libtiff's handler
  std::unique_ptr<TIFF, TiffCloser> tif_;
};

// The sample format of one page.
struct PageFormat {
  std::uint32_t width = 0, height = 0;
  std::uint16_t bits = 0, samples = 1, format = SAMPLEFORMAT_UINT;
  bool operator==(const PageFormat&) const = default;
};

PageFormat page_format(TIFF* t) {
  PageFormat f;
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &f.width);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &f.height);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &f.bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &f.samples);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &f.format);
  return f;
}

std::string describe(const PageFormat& f) {
  const char* kind = f.format == SAMPLEFORMAT_INT      ? "signed integer"
                     : f.format == SAMPLEFORMAT_IEEEFP ? "floating-point"
                     : f.format == SAMPLEFORMAT_UINT   ? "unsigned integer"
                                                       : "other";
  return std::to_string(f.width) + "x" + std::to_string(f.height) + ", " +
         std::to_string(f.samples) + " sample(s) per pixel, " + std::to_string(f.bits) + "-bit " +
         kind;
}

FileType file_type_of_page(const std::string& path, const PageFormat& f) {
  if (f.samples != 1)
    throw file_error(path, "unsupported sample format: " + std::to_string(f.samples) +
                               " samples per pixel (RGB or multi-sample pixels); only one sample "
                               "per pixel is supported, channels as separate pages");
  if (f.format == SAMPLEFORMAT_UINT && f.bits == 8) return FileType::uint8;
  if (f.format == SAMPLEFORMAT_UINT && f.bits == 16) return FileType::uint16;
  if (f.format == SAMPLEFORMAT_INT && f.bits == 8) return FileType::int8;
  if (f.format == SAMPLEFORMAT_INT && f.bits == 16) return FileType::int16;
  if (f.format == SAMPLEFORMAT_IEEEFP && f.bits == 32) return FileType::float32;
  throw file_error(path, "unsupported sample format: " + describe(f) +
                             " (supported: 8/16-bit unsigned or signed integer, 32-bit float)");
}

// How pages map to (c, z, t): the axes from fastest to slowest with their sizes.
struct PageOrder {
  std::string axes = "CZT";
  std::map<char, std::int64_t> size{{'C', 1}, {'Z', 1}, {'T', 1}};
  std::int64_t planes() const { return size.at('C') * size.at('Z') * size.at('T'); }
};

struct TiffLayout {
  VolumeInfo info;
  FileType type = FileType::uint8;
  PageFormat format;
  PageOrder order;
  // ImageJ's layout for stacks over 4 GB: one directory, every plane's samples back to back
  // from the first strip on.
  bool contiguous = false;
  std::uint64_t data_offset = 0;
};

// ImageJ's "key=value" lines.
std::map<std::string, std::string> imagej_fields(const std::string& description) {
  std::map<std::string, std::string> out;
  std::istringstream in(description);
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    if (eq != std::string::npos) out[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return out;
}

// The name of an XML element without its namespace prefix ("ome:Pixels" -> "Pixels").
std::string_view local_name(const pugi::xml_node& node) {
  const std::string_view name = node.name();
  const auto colon = name.rfind(':');
  return colon == std::string_view::npos ? name : name.substr(colon + 1);
}

// The first element named `name` (any namespace prefix) at or below `node`, depth first.
pugi::xml_node find_element(const pugi::xml_node& node, std::string_view name) {
  for (auto child : node.children()) {
    if (child.type() != pugi::node_element) continue;
    if (local_name(child) == name) return child;
    if (auto found = find_element(child, name)) return found;
  }
  return {};
}

// An attribute's value, or nothing when the element does not have it.
std::optional<std::string> xml_attribute(const pugi::xml_node& element, const std::string& name) {
  const auto a = element.attribute(name.c_str());
  if (!a) return std::nullopt;
  return std::string(a.value());
}

// Pixel counts along an axis, multiplied without overflow: ImageJ's and OME's counts are the
// file's word, and a product past 2^62 planes is a corrupt file, not a stack.
std::int64_t checked_product(const std::string& path, const char* what,
                             std::initializer_list<std::int64_t> counts) {
  std::int64_t n = 1;
  for (auto c : counts)
    if (__builtin_mul_overflow(n, c, &n) || n > (std::int64_t{1} << 62))
      throw file_error(path, std::string(what) + ": the plane count overflows");
  return n;
}

// x/y spacing from XResolution/YResolution (pixels per unit). `unit` is ImageJ's when it gave
// one; otherwise ResolutionUnit decides (inch and cm are converted to µm).
bool resolution_spacing(TIFF* t, const std::string& imagej_unit, Spacing& spacing,
                        std::string& unit) {
  float xres = 0, yres = 0;
  if (!TIFFGetField(t, TIFFTAG_XRESOLUTION, &xres) || !(xres > 0)) return false;
  if (!TIFFGetField(t, TIFFTAG_YRESOLUTION, &yres) || !(yres > 0)) yres = xres;
  double scale = 1.0;
  unit = imagej_unit;
  if (imagej_unit.empty()) {
    std::uint16_t resunit = RESUNIT_INCH;  // TIFF's default when the tag is absent
    TIFFGetFieldDefaulted(t, TIFFTAG_RESOLUTIONUNIT, &resunit);
    if (resunit == RESUNIT_INCH) scale = 25400.0, unit = "µm";
    if (resunit == RESUNIT_CENTIMETER) scale = 10000.0, unit = "µm";
  }
  spacing[0] = scale / static_cast<double>(xres);
  spacing[1] = scale / static_cast<double>(yres);
  return true;
}

void layout_imagej(const std::string& path, const std::string& description, std::int64_t pages,
                   TiffLayout& l, std::string& unit, std::optional<double>& z_spacing) {
  auto f = imagej_fields(description);
  auto count = [&](const char* key, std::int64_t fallback) {
    const auto it = f.find(key);
    const auto v =
        it == f.end() ? fallback : parse_integer(path, std::string("ImageJ ") + key, it->second);
    if (v < 1)
      throw file_error(path, std::string("ImageJ metadata: ") + key + "=" + std::to_string(v));
    return v;
  };
  const auto images = count("images", pages);
  const auto channels = count("channels", 1);
  const auto frames = count("frames", 1);
  const auto per_slice = checked_product(path, "ImageJ metadata", {channels, frames});
  if (!f.count("slices") && images % per_slice != 0)
    throw file_error(path, "inconsistent channel count: ImageJ images=" + std::to_string(images) +
                               " is not divisible by channels=" + std::to_string(channels) +
                               " x frames=" + std::to_string(frames));
  const auto slices = count("slices", images / per_slice);
  l.order.axes = "CZT";  // ImageJ hyperstacks: channel fastest, then slice, then frame
  l.order.size = {{'C', channels}, {'Z', slices}, {'T', frames}};
  if (checked_product(path, "ImageJ metadata", {channels, slices, frames}) != images)
    throw file_error(
        path, "inconsistent channel count: ImageJ channels=" + std::to_string(channels) +
                  " x slices=" + std::to_string(slices) + " x frames=" + std::to_string(frames) +
                  " is not images=" + std::to_string(images));
  if (images != pages && pages != 1)
    throw file_error(
        path, "inconsistent page count: ImageJ metadata says images=" + std::to_string(images) +
                  " but the file has " + std::to_string(pages) + " pages");
  l.contiguous = images != pages;
  if (f.count("unit")) unit = normalize_unit(f["unit"]);
  if (f.count("spacing")) z_spacing = parse_number(path, "ImageJ spacing", f["spacing"]);
  l.info.format = "imagej-tiff";
}

void layout_ome(const std::string& path, const std::string& xml, std::int64_t pages, TiffLayout& l,
                Spacing& spacing, std::string& unit, bool& have_xy,
                std::optional<double>& z_spacing) {
  pugi::xml_document doc;
  // Entities (&#181;m) are decoded; the description is OME's, so a malformed one is a bad file.
  const auto parsed = doc.load_buffer(xml.data(), xml.size(), pugi::parse_default);
  if (!parsed)
    throw file_error(path, std::string("OME-XML is not well-formed: ") + parsed.description() +
                               " at byte " + std::to_string(parsed.offset));
  const auto root = doc.document_element();
  if (local_name(root) != "OME")
    throw file_error(path,
                     "OME-XML: the root element is '" + printable(root.name()) + "', not OME");
  const auto tag = find_element(find_element(root, "Image"), "Pixels");
  if (!tag) throw file_error(path, "OME-XML without an Image with a Pixels element");
  // The channels' display colours, in order, up to the first channel without one.
  for (auto c : tag.children()) {
    if (local_name(c) != "Channel") continue;
    const auto rgb = ome_color(c.attribute("Color").value());
    if (!rgb) break;
    l.info.channel_colors.push_back(*rgb);
  }
  auto count = [&](const char* key) -> std::int64_t {
    const auto v = xml_attribute(tag, key);
    if (!v) return 1;
    const auto n = parse_integer(path, std::string("OME-XML ") + key, *v);
    if (n < 1)
      throw file_error(path,
                       std::string("OME-XML ") + key + "=" + printable(*v) + ": zero or negative");
    return n;
  };
  if (count("SizeX") != l.format.width || count("SizeY") != l.format.height)
    throw file_error(path, "OME-XML SizeX/SizeY do not match the TIFF page size " +
                               std::to_string(l.format.width) + "x" +
                               std::to_string(l.format.height));
  const std::string order = xml_attribute(tag, "DimensionOrder").value_or("XYZCT");
  std::string zct = order.size() == 5 && order.starts_with("XY") ? order.substr(2) : "";
  std::string sorted = zct;
  std::sort(sorted.begin(), sorted.end());
  if (sorted != "CTZ")
    throw file_error(
        path, "OME-XML DimensionOrder '" + printable(order) + "' is not XY followed by Z, C, T");
  l.order.axes = zct;
  l.order.size = {{'C', count("SizeC")}, {'Z', count("SizeZ")}, {'T', count("SizeT")}};
  if (pages < checked_product(path, "OME-XML SizeZ x SizeC x SizeT",
                              {l.order.size['C'], l.order.size['Z'], l.order.size['T']}))
    throw file_error(path, "inconsistent channel count: OME-XML SizeZ x SizeC x SizeT = " +
                               std::to_string(l.order.planes()) + " planes but the file has " +
                               std::to_string(pages) +
                               " pages (multi-file OME-TIFF is not supported)");
  if (pages > l.order.planes())
    l.info.notes.push_back("the file has more pages than its first OME image: only that is loaded");

  // Physical sizes, each in its own unit (µm by default); y and z are brought into x's unit.
  auto physical = [&](const char* axis) -> std::optional<std::pair<double, std::string>> {
    const auto v = xml_attribute(tag, std::string("PhysicalSize") + axis);
    if (!v) return std::nullopt;
    const auto u = xml_attribute(tag, std::string("PhysicalSize") + axis + "Unit");
    return std::pair{parse_number(path, std::string("OME-XML PhysicalSize") + axis, *v),
                     normalize_unit(u.value_or("µm"))};
  };
  const auto px = physical("X"), py = physical("Y"), pz = physical("Z");
  if (px) {
    unit = px->second;
    auto in_x_unit = [&](const std::pair<double, std::string>& p) {
      const double from = unit_in_metres(p.second), to = unit_in_metres(unit);
      return from > 0 && to > 0 ? p.first * from / to : p.first;
    };
    spacing[0] = px->first;
    spacing[1] = py ? in_x_unit(*py) : px->first;
    if (pz) z_spacing = in_x_unit(*pz);
    have_xy = true;
  }
  l.info.format = "ome-tiff";
}

// Checks that the single directory's strips are uncompressed and back to back, and that the file
// holds all planes after them; sets the layout's data offset.
void check_contiguous(const std::string& path, TIFF* t, TiffLayout& l) {
  std::uint16_t compression = COMPRESSION_NONE;
  TIFFGetFieldDefaulted(t, TIFFTAG_COMPRESSION, &compression);
  std::uint64_t* offsets = nullptr;
  std::uint64_t* counts = nullptr;
  const auto strips = TIFFNumberOfStrips(t);
  if (compression != COMPRESSION_NONE || TIFFIsTiled(t) ||
      !TIFFGetField(t, TIFFTAG_STRIPOFFSETS, &offsets) ||
      !TIFFGetField(t, TIFFTAG_STRIPBYTECOUNTS, &counts) || strips == 0)
    throw file_error(path, "inconsistent page count: ImageJ metadata says images=" +
                               std::to_string(l.order.planes()) +
                               " but the file has 1 page, and not ImageJ's uncompressed "
                               "contiguous layout");
  for (std::uint32_t s = 0; s + 1 < strips; ++s)
    if (offsets[s + 1] != offsets[s] + counts[s])
      throw file_error(path,
                       "ImageJ contiguous stack: the first page's strips are not back to back");
  const std::uint64_t plane = std::uint64_t{l.format.width} * l.format.height * (l.format.bits / 8);
  std::uint64_t end = 0;
  const bool overflows =
      __builtin_mul_overflow(plane, static_cast<std::uint64_t>(l.order.planes()), &end) ||
      __builtin_add_overflow(end, offsets[0], &end);
  const std::size_t size = file_size_of(path);
  if (overflows || size < end)
    throw file_error(path, "truncated: ImageJ says " + std::to_string(l.order.planes()) +
                               " contiguous planes, which end at byte " + std::to_string(end) +
                               ", but the file has " + std::to_string(size) + " bytes");
  l.data_offset = offsets[0];
}

TiffLayout read_layout(const std::string& path, const TiffFile& file) {
  TIFF* t = file.get();
  TiffLayout l;
  l.format = page_format(t);
  l.type = file_type_of_page(path, l.format);
  file.clear_error();
  const auto pages = static_cast<std::int64_t>(TIFFNumberOfDirectories(t));
  // libtiff stops counting where the chain of directories breaks, and says so.
  if (file.has_error())
    throw file.fail("truncated or corrupt: the page directories end after page " +
                    std::to_string(pages));
  if (l.format.width == 0 || l.format.height == 0)
    throw file_error(path, "zero dims: the first page is " + std::to_string(l.format.width) + "x" +
                               std::to_string(l.format.height));

  char* desc = nullptr;
  const std::string description =
      TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &desc) && desc ? desc : "";
  Spacing spacing{1, 1, 1};
  std::string unit;
  bool have_xy = false;
  std::optional<double> z_spacing;
  l.info.format = "tiff";
  l.order.size['Z'] = pages;
  if (description.find("<OME") != std::string::npos ||
      description.find(":OME") != std::string::npos) {
    layout_ome(path, description, pages, l, spacing, unit, have_xy, z_spacing);
  } else if (description.starts_with("ImageJ=")) {
    layout_imagej(path, description, pages, l, unit, z_spacing);
    // The channels' LUTs (IJMetadata tags 50838/50839, which libtiff keeps as unknown tags).
    std::uint32_t n_counts = 0, n_bytes = 0;
    std::uint32_t* counts = nullptr;
    std::uint8_t* blob = nullptr;
    if (TIFFGetField(t, 50838, &n_counts, &counts) && TIFFGetField(t, 50839, &n_bytes, &blob))
      l.info.channel_colors = imagej_lut_colors({blob, n_bytes}, {counts, n_counts});
  }
  if (l.contiguous) check_contiguous(path, t, l);
  if (!have_xy) have_xy = resolution_spacing(t, unit, spacing, unit);
  if (!have_xy) l.info.notes.push_back("x/y spacing not stored: 1 assumed");
  if (z_spacing) {
    spacing[2] = *z_spacing;
  } else {
    spacing[2] = spacing[0];
    l.info.notes.push_back("z spacing not stored: set equal to the x spacing");
  }
  for (int a = 0; a < 3; ++a)
    if (!(spacing[a] > 0) || !std::isfinite(spacing[a]))
      throw file_error(path, std::string("spacing of axis ") + "xyz"[a] + " is " +
                                 std::to_string(spacing[a]) + ": must be positive");
  if (l.order.size['T'] > 1)
    l.info.notes.push_back(std::to_string(l.order.size['T']) +
                           " time points: volume.time picks one (the first by default)");

  auto notes = std::move(l.info.notes);
  auto colors = std::move(l.info.channel_colors);
  const auto format = l.info.format;
  const Dims dims{l.format.width, l.format.height, l.order.size['Z']};
  l.info =
      make_info(path, format, dims, static_cast<int>(l.order.size['C']), l.type, spacing, unit);
  l.info.notes.insert(l.info.notes.end(), notes.begin(), notes.end());
  l.info.channel_colors = std::move(colors);
  l.info.times = static_cast<int>(std::min<std::int64_t>(l.order.size['T'], 1 << 30));
  return l;
}

// Reads the current page into `plane` (width * height samples), strips or tiles.
void read_page(const std::string& path, const TiffFile& file, std::int64_t page,
               const PageFormat& f, std::span<std::byte> plane) {
  TIFF* t = file.get();
  const std::size_t width = f.bits / 8;
  const std::size_t row = f.width * width;
  const auto where = "page " + std::to_string(page);
  if (TIFFIsTiled(t)) {
    std::uint32_t tw = 0, th = 0;
    TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw);
    TIFFGetField(t, TIFFTAG_TILELENGTH, &th);
    const auto tile_bytes = TIFFTileSize64(t);
    if (tw == 0 || th == 0 || tile_bytes != std::uint64_t{tw} * th * width)
      throw file_error(path, where + ": bad tile size");
    std::vector<std::byte> tile(tile_bytes);
    for (std::uint32_t y0 = 0; y0 < f.height; y0 += th)
      for (std::uint32_t x0 = 0; x0 < f.width; x0 += tw) {
        const auto index = TIFFComputeTile(t, x0, y0, 0, 0);
        if (TIFFReadEncodedTile(t, index, tile.data(), static_cast<tmsize_t>(tile.size())) < 0)
          throw file_error(path, where + ": cannot read tile " + std::to_string(index) +
                                     " (truncated or corrupt)");
        const std::size_t cols = std::min(tw, f.width - x0) * width;
        for (std::uint32_t y = 0; y < th && y0 + y < f.height; ++y)
          std::memcpy(plane.data() + (y0 + y) * row + x0 * width, tile.data() + y * tw * width,
                      cols);
      }
    return;
  }
  if (static_cast<std::size_t>(TIFFScanlineSize64(t)) != row)
    throw file_error(path, where + ": unexpected scanline size");
  std::uint32_t rows_per_strip = f.height;
  TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rows_per_strip);
  rows_per_strip = std::clamp<std::uint32_t>(rows_per_strip, 1, f.height);
  const auto strips = TIFFNumberOfStrips(t);
  for (std::uint32_t s = 0; s < strips; ++s) {
    const std::size_t y0 = std::size_t{s} * rows_per_strip;
    if (y0 >= f.height) break;
    const std::size_t bytes = std::min<std::size_t>(rows_per_strip, f.height - y0) * row;
    const auto got =
        TIFFReadEncodedStrip(t, s, plane.data() + y0 * row, static_cast<tmsize_t>(bytes));
    if (got < 0 || static_cast<std::size_t>(got) < bytes)
      throw file.fail(where + ": cannot read strip " + std::to_string(s) +
                      " (truncated or corrupt)");
  }
}

// The page holding plane (c, z, t): the axes' indices weighted by the page order's strides.
std::int64_t page_of(const PageOrder& order, std::map<char, std::int64_t> at) {
  std::int64_t page = 0, stride = 1;
  for (char axis : order.axes) {
    page += at[axis] * stride;
    stride *= order.size.at(axis);
  }
  return page;
}

// Any plane of any channel and time point: the page it is on, through libtiff, or read from its
// offset in ImageJ's contiguous layout.
class TiffPlanes final : public PlaneReader {
 public:
  // libtiff may allocate up to 1 GiB at once: a strip or tile of a page, never a stack.
  explicit TiffPlanes(const std::string& path)
      : path_(path), file_(path, std::size_t{1} << 30), layout_(read_layout(path, file_)) {
    info_ = layout_.info;
    type_ = layout_.type;
    plane_bytes_ =
        std::size_t{layout_.format.width} * layout_.format.height * file_type_size(type_);
  }

  void read_plane(int t, std::int64_t z, std::span<const std::span<std::byte>> out) override {
    for (std::size_t c = 0; c < out.size(); ++c) {
      const std::int64_t page =
          page_of(layout_.order, {{'C', static_cast<std::int64_t>(c)}, {'Z', z}, {'T', t}});
      if (layout_.contiguous) {
        if (page != next_page_ || !source_)
          source_ = open_plain(path_,
                               layout_.data_offset + static_cast<std::size_t>(page) * plane_bytes_);
        source_->read(out[c]);
        if (TIFFIsByteSwapped(file_.get())) swap_bytes(out[c], file_type_size(type_));
      } else {
        go_to(page);
        const PageFormat f = page_format(file_.get());
        if (!(f == layout_.format))
          throw file_error(path_, "page " + std::to_string(page) + " is " + describe(f) +
                                      " but page 0 is " + describe(layout_.format));
        read_page(path_, file_, page, f, out[c]);
      }
      next_page_ = page + 1;
    }
  }

 private:
  // Makes `page` libtiff's current directory: the next one read on, any other looked up.
  void go_to(std::int64_t page) {
    if (page == current_) return;
    file_.clear_error();
    const bool ok = page == current_ + 1
                        ? TIFFReadDirectory(file_.get()) != 0
                        : TIFFSetDirectory(file_.get(), static_cast<tdir_t>(page)) != 0;
    if (!ok) throw file_.fail("page " + std::to_string(page) + " cannot be read");
    current_ = page;
  }

  std::string path_;
  TiffFile file_;
  TiffLayout layout_;
  std::size_t plane_bytes_ = 0;
  std::int64_t current_ = 0;    // libtiff's current directory
  std::int64_t next_page_ = 0;  // where source_ stands (contiguous layout)
  std::unique_ptr<ByteSource> source_;
};

}  // namespace

VolumeInfo probe_tiff(const std::string& path) {
  const TiffFile file(path, 64 << 20);
  return read_layout(path, file).info;
}

Volume load_tiff(const std::string& path, const LoadOptions& options) {
  const TiffFile file(path, options.memory_budget);
  TiffLayout l = read_layout(path, file);
  auto fields = allocate_channels(path, l.info, l.type, options);
  const std::size_t plane_bytes =
      std::size_t{l.format.width} * l.format.height * file_type_size(l.type);
  const std::int64_t needed = l.order.planes();
  // The planes of one time point; reading stops once all are read.
  const std::int64_t per_time = l.order.size['C'] * l.order.size['Z'];
  std::int64_t read = 0;
  // The contiguous layout is read plane by plane from the file; libtiff only for directories.
  // ImageJ's order puts time slowest: a time point's planes lie back to back.
  const auto source =
      l.contiguous
          ? open_plain(path, l.data_offset +
                                 static_cast<std::size_t>(options.time * per_time) * plane_bytes)
          : nullptr;
  for (std::int64_t page = 0; page < needed && read < per_time; ++page) {
    if (page > 0 && !source && !TIFFReadDirectory(file.get()))
      throw file.fail("page " + std::to_string(page) + " cannot be read");
    std::map<char, std::int64_t> at;
    std::int64_t rest = page;
    for (char axis : l.order.axes) {
      at[axis] = rest % l.order.size[axis];
      rest /= l.order.size[axis];
    }
    if (source) {
      auto plane = std::span(fields[static_cast<std::size_t>(at['C'])].bytes)
                       .subspan(static_cast<std::size_t>(at['Z']) * plane_bytes, plane_bytes);
      source->read(plane);
      if (TIFFIsByteSwapped(file.get())) swap_bytes(plane, file_type_size(l.type));
      ++read;
      continue;
    }
    if (at['T'] != options.time) continue;
    const PageFormat f = page_format(file.get());
    if (!(f == l.format))
      throw file_error(path, "page " + std::to_string(page) + " is " + describe(f) +
                                 " but page 0 is " + describe(l.format));
    auto& field = fields[static_cast<std::size_t>(at['C'])];
    read_page(path, file, page, f,
              std::span(field.bytes)
                  .subspan(static_cast<std::size_t>(at['Z']) * plane_bytes, plane_bytes));
    ++read;
  }
  return finish_volume(path, std::move(fields), l.type, std::move(l.info), options);
}

std::unique_ptr<PlaneReader> open_tiff_planes(const std::string& path) {
  return std::make_unique<TiffPlanes>(path);
}

}  // namespace ivie::volume
