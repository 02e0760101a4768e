// The session's slice views: each shown channel's chain output (the frames' chain runner and
// cache), one plane classified and mixed by renderer/orthoview, encoded. Depends on:
// server/pipeline, renderer/{orthoview,imageio}, protocol.
#include "renderer/orthoview/orthoview.h"

#include <string>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "server/pipeline/pipeline.h"

namespace ivie::pipeline {

FrameService::Slice FrameService::slice(const session::Snapshot& s, int axis, std::int64_t index,
                                        int width, int height, protocol::ImageFormat format) const {
  const std::int64_t n = s.volume->dims()[static_cast<std::size_t>(axis)];
  if (index < 0 || index >= n)
    throw UserError("bad_query", "index",
                    "index: must be in [0, " + std::to_string(n - 1) + "] (the volume has " +
                        std::to_string(n) + " voxels along " + std::string(1, "xyz"[axis]) + ")");
  // Each channel's whole chain output, as the 3-D view uses it (and shares the cached result):
  // a slice of a neighbourhood filter needs its halo anyway.
  const auto specs = protocol::shown_channels(s.scene);
  const std::vector<Filtered> outputs = shown(s);
  std::vector<ChannelView> views;
  for (std::size_t i = 0; i < specs.size(); ++i)
    views.push_back({outputs[i].field.get(), &specs[i].colormap, &outputs[i].point_map});
  orthoview::image_size(orthoview::plane_axes(*views.front().field, axis), width, height);
  const Image image = orthoview::render_slice(views, axis, index, width, height);
  Slice out;
  out.width = width;
  out.height = height;
  if (format == protocol::ImageFormat::png) {
    out.bytes = imageio::encode_png(image);
    out.content_type = "image/png";
  } else {
    out.bytes = imageio::encode_jpeg(image, 90, imageio::parse_subsampling("444"));
    out.content_type = "image/jpeg";
  }
  return out;
}

}  // namespace ivie::pipeline
