# Thin command-line programs.
