// Classification tables: point map, colour map, iso band per table entry. Depends on: core.
#include "renderer/shearwarp/classify.h"

#include <algorithm>
#include <cmath>

namespace ivie::shearwarp {

Table make_table(const Field& field, const RenderParams& p, const Quantizer& q) {
  Table t;
  const auto n = static_cast<std::size_t>(q.n);
  t.rgba.resize(n * 4);
  t.mapped.resize(n);
  t.visible.resize(n);
  double mlo = field.range[0], mhi = field.range[1];
  if (!p.point_map.identity()) {
    const auto [a, b] = std::minmax_element(p.point_map.table.begin(), p.point_map.table.end());
    mlo = *a, mhi = *b;
  }
  // The reference's default iso band: 2% of the mapped range (any width for a constant field).
  double iso_width = p.iso.width > 0 ? p.iso.width : 0.02 * (mhi - mlo);
  if (!(iso_width > 0)) iso_width = 1.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = q.scale > 0 ? q.lo + static_cast<double>(i) / q.scale : q.lo;
    const double m = p.point_map(v);
    glm::dvec4 c = p.colormap.at(m);
    if (p.mode == Mode::iso) {
      double band = 0.0;
      for (double iso : p.iso.values) band = std::max(band, 1.0 - std::abs(m - iso) / iso_width);
      c.a *= band;
    }
    c.a = std::clamp(c.a, 0.0, 1.0);
    for (int k = 0; k < 4; ++k)
      t.rgba[i * 4 + static_cast<std::size_t>(k)] = static_cast<float>(c[k]);
    t.mapped[i] = static_cast<float>(m);
    t.visible[i] = c.a > 0.0;
  }
  return t;
}

}  // namespace ivie::shearwarp
