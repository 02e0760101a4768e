// OME-Zarr stores as volumes: a store's info (every level), the field of any box of one level,
// and the level a memory budget allows. Depends on: renderer/zarr, load.h, volume.h.
#pragma once
#include <string>

#include "renderer/volume/load.h"
#include "renderer/volume/volume.h"
#include "renderer/zarr/zarr.h"

namespace ivie {

// The info of an opened store: level 0's dims and spacing, every level in `levels`, the omero
// colours and windows; format "ome-zarr".
VolumeInfo describe_store(const zarr::Store& store);
// The samples of `box` of one level, channel and time point as a field of the stored type
// (signed samples in an unsigned field of the same width, as renderer/volume reads them), with
// the level's own spacing. The box's bytes are checked against `options.memory_budget` first.
Field read_zarr_field(const zarr::Store& store, int level, int channel, int time,
                      const zarr::Region& box, const LoadOptions& options = {});

}  // namespace ivie
