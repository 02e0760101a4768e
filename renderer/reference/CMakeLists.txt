# Filled in by the reference module.
