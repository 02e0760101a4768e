# Filled in by the gl module.
