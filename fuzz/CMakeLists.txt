# libFuzzer targets (IVIE_FUZZ=ON, clang; the top level instruments every library for them) and
# the seed-corpus generator. Run one: build/fuzz/fuzz_nrrd -max_total_time=600 corpus/ seeds/nrrd
# (docs/fuzzing.md).
function(ivie_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${IVIE_SOURCE_ROOT})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

ivie_add_fuzzer(fuzz_scene SOURCES fuzz_scene.cpp LIBS ivie_protocol)
ivie_add_fuzzer(fuzz_nrrd SOURCES fuzz_nrrd.cpp LIBS ivie_volume)
ivie_add_fuzzer(fuzz_tiff SOURCES fuzz_tiff.cpp LIBS ivie_volume)
ivie_add_fuzzer(fuzz_raw SOURCES fuzz_raw.cpp LIBS ivie_volume)
ivie_add_fuzzer(fuzz_zarr SOURCES fuzz_zarr.cpp LIBS ivie_volume)
# The query parser's two files only, not the whole server library (and its GL and HTTP stack).
ivie_add_fuzzer(fuzz_query SOURCES fuzz_query.cpp ${IVIE_SOURCE_ROOT}/server/http/query.cpp
                ${IVIE_SOURCE_ROOT}/server/http/errors.cpp LIBS ivie_core nlohmann_json::nlohmann_json)

# Small seeds made from the shared test data and from synthetic files (nothing big is committed).
add_executable(make_seeds make_seeds.cpp)
target_include_directories(make_seeds PRIVATE ${IVIE_SOURCE_ROOT})
target_link_libraries(make_seeds PRIVATE TIFF::TIFF ZLIB::ZLIB)
target_compile_definitions(make_seeds PRIVATE IVIE_SHARED_DATA="${IVIE_SHARED_DATA}"
                                              IVIE_SOURCE_ROOT="${IVIE_SOURCE_ROOT}")
