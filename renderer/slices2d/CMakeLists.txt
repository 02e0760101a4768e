# Filled in by the slices2d module.
