// Writes the fuzz targets' seed corpora: small files (a few KB each) made from the shared test
// data's headers and descriptions, and synthetic files covering every layout the loaders read.
// Usage: make_seeds OUT (makes OUT/nrrd, OUT/tiff, OUT/raw, OUT/zarr, OUT/scene, OUT/query).
// Depends on: libtiff, zlib.
#include <tiffio.h>
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

fs::path out_root;

void write(const std::string& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(out_root / dir);
  std::ofstream(out_root / dir / name, std::ios::binary) << bytes;
}

std::string read(const fs::path& p, std::size_t max = std::string::npos) {
  std::ifstream in(p, std::ios::binary);
  std::string s(std::min<std::size_t>(max, fs::file_size(p)), '\0');
  in.read(s.data(), static_cast<std::streamsize>(s.size()));
  return s;
}

std::string gzip(const std::string& data) {
  z_stream z{};
  deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// A ramp of `n` bytes: samples that are not all equal, so ranges and conversions do work.
std::string ramp(std::size_t n) {
  std::string s(n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>(i * 7 + i / 13);
  return s;
}

void nrrd_seeds() {
  // The shared files' headers with the first 2 KB of their data (the rest is cut: a seed is small,
  // and the truncation path is worth a seed too).
  for (const auto& e : fs::directory_iterator(IVIE_SHARED_DATA)) {
    if (e.path().extension() != ".nrrd") continue;
    const std::string head = read(e.path(), 64 << 10);
    const auto end = head.find("\n\n");
    if (end == std::string::npos) continue;
    write("nrrd", e.path().stem().string(), head.substr(0, end + 2 + 2048));
  }
  const std::string h = "NRRD0004\n# a comment\n";
  write("nrrd", "uchar",
        h +
            "type: uchar\ndimension: 3\nsizes: 4 3 2\nspacings: 0.5 0.5 2\n"
            "space units: \"um\" \"um\" \"um\"\nencoding: raw\n\n" +
            ramp(24));
  write("nrrd", "ushort_big",
        h +
            "type: ushort\ndimension: 3\nsizes: 3 2 2\nendian: big\n"
            "encoding: raw\n\n" +
            ramp(24));
  write("nrrd", "short_negative",
        h +
            "type: short\ndimension: 3\nsizes: 2 2 2\nendian: little\n"
            "encoding: raw\n\n" +
            std::string(16, '\xF0'));
  write("nrrd", "float",
        h +
            "type: float\ndimension: 3\nsizes: 2 2 1\nendian: little\n"
            "encoding: raw\n\n" +
            std::string("\0\0\x80?\0\0\0@\0\0@@\0\0\x80@", 16));
  write("nrrd", "gzip_4d",
        h +
            "type: ushort\ndimension: 4\nsizes: 2 3 2 2\nendian: little\n"
            "space dimension: 3\nspace directions: none (0.2,0,0) (0,0.2,0) "
            "(0,0,1)\nspace origin: (0,0,0)\nencoding: gzip\nkey:=value\n\n" +
            gzip(ramp(48)));
  // The fuzz target writes its input as "d" too: a detached header reading its own tail.
  write("nrrd", "detached_tail",
        h +
            "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
            "data file: d\nbyte skip: -1\n\n" +
            ramp(8));
  write("nrrd", "detached_lines",
        h +
            "type: uchar\ndimension: 3\nsizes: 2 2 1\nencoding: raw\n"
            "datafile: d\nline skip: 2\nbyte skip: 1\n\n" +
            ramp(8));
  write("nrrd", "detached_gzip",
        h + "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gz\n"
            "data file: d\nbyte skip: 0\n\n");
}

// Sample bytes of one 8x6 page of `bits` (8, 16 or 32).
std::vector<unsigned char> page_bytes(unsigned width, unsigned height, unsigned bits, unsigned p) {
  std::vector<unsigned char> b(width * height * bits / 8);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<unsigned char>(i * 3 + p * 17);
  if (bits == 32)  // floats: small finite values, not random bit patterns
    for (std::size_t i = 0; i + 3 < b.size(); i += 4) b[i + 3] = 0x3F, b[i + 2] &= 0x7F;
  return b;
}

struct TiffSeed {
  std::string mode = "w";  // "wb" big-endian, "w8" BigTIFF
  unsigned width = 8, height = 6, pages = 2, bits = 8, format = SAMPLEFORMAT_UINT;
  unsigned compression = COMPRESSION_NONE, tile = 0, rows_per_strip = 3;
  std::string description;
  float resolution = 0;
  unsigned resolution_unit = RESUNIT_NONE;
};

void write_tiff(const std::string& name, const TiffSeed& s) {
  fs::create_directories(out_root / "tiff");
  const auto path = (out_root / "tiff" / name).string();
  TIFF* t = TIFFOpen(path.c_str(), s.mode.c_str());
  for (unsigned p = 0; p < s.pages; ++p) {
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, s.width);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, s.height);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, s.bits);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, s.format);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_COMPRESSION, s.compression);
    if (p == 0 && !s.description.empty())
      TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, s.description.c_str());
    if (s.resolution > 0) {
      TIFFSetField(t, TIFFTAG_XRESOLUTION, s.resolution);
      TIFFSetField(t, TIFFTAG_YRESOLUTION, s.resolution);
      TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, s.resolution_unit);
    }
    const auto bytes = page_bytes(s.width, s.height, s.bits, p);
    if (s.tile) {
      TIFFSetField(t, TIFFTAG_TILEWIDTH, s.tile);
      TIFFSetField(t, TIFFTAG_TILELENGTH, s.tile);
      std::vector<unsigned char> tile(s.tile * s.tile * s.bits / 8, 0x5A);
      for (unsigned y = 0; y < s.height; y += s.tile)
        for (unsigned x = 0; x < s.width; x += s.tile) TIFFWriteTile(t, tile.data(), x, y, 0, 0);
    } else {
      TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, s.rows_per_strip);
      const std::size_t row = s.width * s.bits / 8;
      for (unsigned y = 0; y < s.height; ++y)
        TIFFWriteScanline(t, const_cast<unsigned char*>(bytes.data() + y * row), y, 0);
    }
    TIFFWriteDirectory(t);
  }
  TIFFClose(t);
}

// The ImageJ description of a shared file with its counts made small (at most 3 slices and 2
// frames), so the seed keeps the file's keys and units but holds a few pages.
std::string small_imagej(const std::string& description, unsigned& pages) {
  std::map<std::string, long> counts{{"channels", 1}, {"slices", 1}, {"frames", 1}};
  std::istringstream in(description);
  std::string out;
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    const std::string key = line.substr(0, eq);
    if (eq != std::string::npos && (counts.count(key) || key == "images")) {
      if (key != "images") counts[key] = std::stol(line.substr(eq + 1));
      continue;
    }
    out += line + "\n";
  }
  counts["slices"] = std::min(counts["slices"], 3l);
  counts["frames"] = std::min(counts["frames"], 2l);
  counts["channels"] = std::min(counts["channels"], 3l);
  pages = static_cast<unsigned>(counts["channels"] * counts["slices"] * counts["frames"]);
  for (const auto& [k, v] : counts) out += k + "=" + std::to_string(v) + "\n";
  return out + "images=" + std::to_string(pages) + "\n";
}

void tiff_seeds() {
  for (const auto& e : fs::directory_iterator(IVIE_SHARED_DATA)) {
    if (e.path().extension() != ".tif") continue;
    TIFF* t = TIFFOpen(e.path().c_str(), "r");
    if (!t) continue;
    TiffSeed s;
    char* desc = nullptr;
    std::uint16_t bits = 8, format = SAMPLEFORMAT_UINT, unit = RESUNIT_NONE;
    float res = 0;
    TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &format);
    if (TIFFGetField(t, TIFFTAG_XRESOLUTION, &res)) {
      s.resolution = res;
      TIFFGetFieldDefaulted(t, TIFFTAG_RESOLUTIONUNIT, &unit);
      s.resolution_unit = unit;
    }
    s.bits = bits;
    s.format = format;
    if (TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &desc) && desc) {
      s.description = desc;
      if (s.description.starts_with("ImageJ=")) s.description = small_imagej(desc, s.pages);
    }
    TIFFClose(t);
    write_tiff(e.path().stem().string(), s);
  }
  TiffSeed s;
  write_tiff("plain8", s);
  s.mode = "wb", s.bits = 16, s.compression = COMPRESSION_ADOBE_DEFLATE;
  write_tiff("big_endian_deflate16", s);
  s = {}, s.mode = "w8", s.bits = 32, s.format = SAMPLEFORMAT_IEEEFP, s.tile = 16, s.width = 20;
  s.height = 18, s.compression = COMPRESSION_LZW;
  write_tiff("bigtiff_tiled_lzw_float", s);
  s = {}, s.bits = 16, s.format = SAMPLEFORMAT_INT, s.compression = COMPRESSION_PACKBITS;
  write_tiff("int16_packbits", s);
  s = {}, s.pages = 8;
  s.description =
      "ImageJ=1.54f\nimages=8\nchannels=2\nslices=2\nframes=2\nhyperstack=true\n"
      "mode=composite\nunit=micron\nspacing=0.5\nloop=false\n";
  s.resolution = 4, s.resolution_unit = RESUNIT_NONE;
  write_tiff("imagej_hyperstack", s);
  s.description =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?><OME xmlns=\"http://www.openmicroscopy.org/"
      "Schemas/OME/2016-06\"><Image ID=\"Image:0\"><Pixels ID=\"Pixels:0\" "
      "DimensionOrder=\"XYCZT\" "
      "Type=\"uint8\" SizeX=\"8\" SizeY=\"6\" SizeZ=\"2\" SizeC=\"2\" SizeT=\"2\" "
      "PhysicalSizeX=\"0.065\" PhysicalSizeXUnit=\"&#181;m\" PhysicalSizeY=\"0.065\" "
      "PhysicalSizeZ=\"250\" PhysicalSizeZUnit=\"nm\"><Channel ID=\"Channel:0:0\" "
      "Color=\"-16776961\"/><Channel ID=\"Channel:0:1\" Color=\"16711935\"/><TiffData/>"
      "</Pixels></Image></OME>";
  write_tiff("ome_xyczt", s);
}

void raw_seeds() {
  // 8 layout bytes (see fuzz_raw.cpp), then the file.
  write("raw", "uint8", std::string("\x03\x02\x01\x00\x00\x00\x00\x00", 8) + ramp(24));
  write("raw", "uint16_big_2ch", std::string("\x01\x01\x01\x01\x01\x01\x04\x00", 8) + ramp(12));
  write("raw", "float", std::string("\x01\x00\x00\x02\x00\x00\x00\x00", 8) + ramp(8));
}

// fuzz_zarr's input: a version byte (even: Zarr v2, odd: v3), then group metadata, array
// metadata and the first chunk, split at "\n--\n" (see fuzz_zarr.cpp).
void zarr_seeds() {
  const std::string sep = "\n--\n";
  const std::string v2_group =
      R"({"multiscales": [{"version": "0.4", "axes": [{"name": "z", "type": "space"},)"
      R"( {"name": "y", "type": "space"}, {"name": "x", "type": "space", "unit": "micrometer"}],)"
      R"( "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale",)"
      R"( "scale": [2, 1, 1]}]}]}], "omero": {"channels": [{"color": "FF0000",)"
      R"( "window": {"start": 0, "end": 9}}]}})";
  auto v2_array = [](const std::string& compressor, const std::string& extra) {
    return R"({"zarr_format": 2, "shape": [2, 3, 4], "chunks": [2, 3, 4], "dtype": "<u2",)"
           R"( "compressor": )" +
           compressor + R"(, "fill_value": 0, "order": "C", "filters": null)" + extra + "}";
  };
  write("zarr", "v2_none",
        std::string(1, '\0') + v2_group + sep + v2_array("null", "") + sep + ramp(48));
  write("zarr", "v2_slash",
        std::string(1, '\0') + v2_group + sep +
            v2_array("null", R"(, "dimension_separator": "/")") + sep + ramp(48));
  for (const char* id : {"zlib", "gzip", "zstd", "blosc"})
    write("zarr", std::string("v2_") + id,
          std::string(1, '\0') + v2_group + sep +
              v2_array(std::string(R"({"id": ")") + id + "\"}", "") + sep + ramp(64));
  const std::string v3_group =
      R"({"zarr_format": 3, "node_type": "group", "attributes": {"ome": {"version": "0.5",)"
      R"( "multiscales": [{"axes": [{"name": "z", "type": "space"}, {"name": "y", "type":)"
      R"( "space"}, {"name": "x", "type": "space"}], "datasets": [{"path": "0",)"
      R"( "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 1]}]}]}]}}})";
  auto v3_array = [](const std::string& codecs) {
    return R"({"zarr_format": 3, "node_type": "array", "shape": [2, 2, 4], "data_type":)"
           R"( "uint16", "chunk_grid": {"name": "regular", "configuration": {"chunk_shape":)"
           R"( [2, 2, 4]}}, "chunk_key_encoding": {"name": "default"}, "fill_value": 9,)"
           R"( "codecs": )" +
           codecs + "}";
  };
  write("zarr", "v3_bytes",
        "\x01" + v3_group + sep +
            v3_array(R"([{"name": "transpose", "configuration": {"order": [2, 1, 0]}},)"
                     R"( {"name": "bytes", "configuration": {"endian": "big"}}])") +
            sep + ramp(32));
  // One shard of four 1x2x2 inner chunks: the first and last present, the index at the end
  // (its crc32c is wrong: the fuzzer finds the right one or explores the mismatch path).
  std::string index;
  for (std::uint64_t v : {0ull, 8ull, ~0ull, ~0ull, ~0ull, ~0ull, 8ull, 8ull})
    for (int b = 0; b < 8; ++b) index += static_cast<char>((v >> (8 * b)) & 0xFF);
  write("zarr", "v3_shard",
        "\x01" + v3_group + sep +
            v3_array(R"([{"name": "sharding_indexed", "configuration": {"chunk_shape": [1, 2, 2],)"
                     R"( "codecs": [{"name": "bytes", "configuration": {"endian": "little"}}],)"
                     R"( "index_codecs": [{"name": "bytes", "configuration": {"endian":)"
                     R"( "little"}}, {"name": "crc32c"}], "index_location": "end"}}])") +
            sep + ramp(16) + index + std::string(4, '\0'));
}

void scene_seeds() {
  const std::string demo = read(fs::path(IVIE_SOURCE_ROOT) / "tools/demo_scene.json");
  write("scene", "demo", demo);
  const std::string contract =
      R"({"volume": {"path": "name-in-data-root.tif", "channel": 0},
 "camera": {"azimuth_deg": 30, "elevation_deg": 20, "zoom": 1.0},
 "transfer": {"chain": [{"op": "gaussian", "sigma": [1, 1, 0.5]}],
              "colormap": [[40, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]]},
 "render": {"method": "slices2d", "slices": 0, "mode": "composite", "background": [0, 0, 0]},
 "image": {"width": 512, "height": 512, "format": "jpeg", "quality": 90}})";
  write("scene", "contract", contract);
  write("scene", "microscopy",
        R"({"volume": {"path": "cell.tif", "time": 0},
 "channels": [{"channel": 0, "colormap": [[100, 0, 1, 0, 0], [900, 0, 1, 0, 0.3]], "chain": [], "visible": true},
              {"channel": 1, "colormap": [[50, 1, 0, 1, 0], [400, 1, 0, 1, 0.3]]}],
 "render": {"mode": "composite", "shading": {"ambient": 0.3, "diffuse": 0.7, "specular": 0.2, "shininess": 16},
            "iso": [{"value": 42, "color": [1, 0.8, 0.6], "opacity": 1.0}]},
 "clip": {"box": [[0, 0, 0], [20, 40, 10]], "planes": [[1, 0, 0, -12.5]]},
 "image": {"scale_bar": true, "axes": true}})");
  write("scene", "explicit_camera",
        R"({"camera": {"eye": [0, 0, 300], "center": [0, 0, 0], "up": [0, 1, 0],
 "projection": "orthographic", "parallel_scale": 40},
 "transfer": {"chain": [{"op": "median", "size": 3}, {"op": "window", "center": 100, "width": 50},
 {"op": "intensity_table", "points": [[0, 0], [255, 1]]}, {"op": "unsharp", "gamma": 1, "sigma": 2},
 {"op": "gradient_threshold", "threshold": 3, "enabled": false}], "colormap": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 1]]},
 "render": {"method": "raycast", "mode": "mip", "step": 0.5}})");
  write("scene", "patch_camera",
        contract + std::string(1, '\0') +
            R"({"camera": {"azimuth_deg": 90}, "image": {"width": 64}})");
  write("scene", "patch_eye",
        contract + std::string(1, '\0') +
            R"({"camera": {"eye": [1, 2, 3]}, "transfer": {"chain": []}})");
}

void query_seeds() {
  write("query", "frame", "/api/v1/sessions/abc/frame?motion=1");
  write("query", "slice", "/api/v1/sessions/abc/slice?axis=z&index=3&format=png&width=64");
  write("query", "escapes", "/api/v1/volumes?%41xis=%7a&index=+1%2B2&q=%ff%fe%");
  write("query", "repeated", "/x?axis=x&axis=y&&=&bins");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT\n");
    return 2;
  }
  out_root = argv[1];
  TIFFSetWarningHandler(nullptr);  // the shared files' ImageJ tags are not news
  nrrd_seeds();
  tiff_seeds();
  raw_seeds();
  zarr_seeds();
  scene_seeds();
  query_seeds();
  return 0;
}
