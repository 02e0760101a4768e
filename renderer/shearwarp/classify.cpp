// The plain loops' classification table, from the sample model's. Depends on: renderer/sample.
#include "renderer/shearwarp/classify.h"

#include <algorithm>
#include <cmath>

#include "renderer/sample/sample.h"

namespace ivie::shearwarp {

Table make_table(const Field& field, const RenderParams& p, int n) {
  const sample::ChannelTables tables = sample::make_tables({&field, &p.colormap, &p.point_map}, p, n);
  const sample::Table& c = tables.classified;
  Table t;
  t.q = {c.lo, c.hi > c.lo ? (c.n - 1) / (c.hi - c.lo) : 0.0, c.n};
  t.rgba = c.values;
  if (tables.mapped.n > 0) t.mapped = tables.mapped.values;
  t.visible.resize(static_cast<std::size_t>(c.n));
  for (std::size_t i = 0; i < t.visible.size(); ++i) t.visible[i] = t.rgba[i * 4 + 3] > 0.0f;
  return t;
}

std::vector<std::uint8_t> visible_per_index(const Table& table, const Quantizer& skip) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(skip.n));
  // prefix[i]: visible entries of the table below index i.
  std::vector<int> prefix(table.visible.size() + 1, 0);
  for (std::size_t i = 0; i < table.visible.size(); ++i) prefix[i + 1] = prefix[i] + table.visible[i];
  const auto index = [&](double v) { return table.q(v); };
  for (int i = 0; i < skip.n; ++i) {
    // The raw values that round to skip index i, and the table entries interpolated between
    // for them (one either side: the loops read the table at a rounded position).
    double lo = -HUGE_VAL, hi = HUGE_VAL;
    if (skip.scale > 0) {
      if (i > 0) lo = skip.lo + (i - 0.5) / skip.scale;
      if (i < skip.n - 1) hi = skip.lo + (i + 0.5) / skip.scale;
    }
    const int a = std::max(0, index(lo) - 1), b = std::min(table.q.n - 1, index(hi) + 1);
    out[static_cast<std::size_t>(i)] = prefix[static_cast<std::size_t>(b + 1)] > prefix[static_cast<std::size_t>(a)];
  }
  return out;
}

}  // namespace ivie::shearwarp
