# The Zarr v2 stores are written by Debian's python3-zarr: the system interpreter, whatever
# python3 comes first on PATH (a pyenv one has no Debian modules).
find_program(IVIE_ZARR_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT IVIE_ZARR_PYTHON)
  set(IVIE_ZARR_PYTHON ${Python3_EXECUTABLE})
endif()
ivie_add_test(test_zarr SOURCES test_zarr.cpp test_malformed.cpp LIBS ivie_zarr ivie_volume TIFF::TIFF ZLIB::ZLIB)
target_compile_definitions(test_zarr PRIVATE IVIE_ZARR_PYTHON="${IVIE_ZARR_PYTHON}")
# The v3 stores are also read by zarrita (npm) where Node.js is found: tests/zarr/zarrita.
find_program(IVIE_NODE node)
if(NOT IVIE_NODE)
  set(IVIE_NODE "")
endif()
target_compile_definitions(test_zarr PRIVATE IVIE_NODE="${IVIE_NODE}")
# ivie-convert: the library's conversions (read back here and by zarrita) and the program.
ivie_add_test(test_zarr_convert SOURCES test_convert.cpp LIBS ivie_zarr ivie_volume TIFF::TIFF ZLIB::ZLIB
              nlohmann_json::nlohmann_json)
target_compile_definitions(test_zarr_convert PRIVATE IVIE_NODE="${IVIE_NODE}")
ivie_add_test(test_zarr_convert_tool SOURCES test_convert_tool.cpp LIBS ivie_zarr TIFF::TIFF ZLIB::ZLIB)
target_compile_definitions(test_zarr_convert_tool PRIVATE IVIE_CONVERT_EXE="$<TARGET_FILE:ivie-convert>")
add_dependencies(test_zarr_convert_tool ivie-convert)
