# Benchmarks: programs that print tables, not tests.
