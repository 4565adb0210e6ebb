cmake_minimum_required(VERSION 3.18)
project(shadowlayers C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SL_WERROR "Treat warnings as errors" ON)
option(SL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SL_FUZZ "Build the libFuzzer targets of fuzz/ only (clang; make fuzz)" OFF)

find_package(embree 3 REQUIRED)
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(MPI REQUIRED COMPONENTS C)

add_compile_options(-Wall -Wextra -Wshadow -Wundef -Wdouble-promotion -Wmissing-prototypes
                    -Wstrict-prototypes -Wno-unused-parameter)
add_compile_definitions(_DEFAULT_SOURCE)
if(SL_WERROR)
  add_compile_options(-Werror)
endif()
if(SL_SANITIZE)
  # The release build's instruction set, so that the sanitizers check the code
  # it runs (SSE4.1 paths such as the sampler's batches).
  add_compile_options(-march=x86-64-v2)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SL_FUZZ)
  # clang's -Wdouble-promotion also flags float initialisers of doubles, which gcc does not.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g -Wno-double-promotion)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG -march=x86-64-v2")

# Profile-guided optimisation of the release build; `make build` runs both
# steps (tools/pgo-train.sh). SL_PGO=generate: the binary writes branch and
# call counts to SL_PGO_DIR when it runs; SL_PGO=use: the compiler lays out
# and inlines the code by them. Floating-point semantics do not change, so
# images are identical with and without. The counts' file names are taken
# relative to the build directory, so the training build's profile applies
# to the release build. Code the training does not run keeps its usual -O3.
set(SL_PGO "" CACHE STRING "Profile-guided optimisation (release, gcc): empty, generate or use")
set(SL_PGO_DIR "${CMAKE_BINARY_DIR}/pgo-profile" CACHE PATH "Directory of the PGO counts")
if(SL_PGO AND NOT SL_PGO MATCHES "^(generate|use)$")
  message(FATAL_ERROR "SL_PGO must be empty, generate or use, not '${SL_PGO}'")
endif()
if(SL_PGO AND NOT (CMAKE_BUILD_TYPE STREQUAL "Release" AND CMAKE_C_COMPILER_ID STREQUAL "GNU"))
  message(FATAL_ERROR "SL_PGO needs a Release build with gcc")
endif()
set(SL_PGO_FLAGS "-fprofile-dir=${SL_PGO_DIR}" "-fprofile-prefix-path=${CMAKE_BINARY_DIR}")
if(SL_PGO STREQUAL "generate")
  add_compile_options(-fprofile-generate -fprofile-update=prefer-atomic ${SL_PGO_FLAGS})
  add_link_options(-fprofile-generate)
elseif(SL_PGO STREQUAL "use")
  # Sources the training never reaches (tests, tools) have no counts; a
  # source edited since the training (cmake --build without make) keeps the
  # counts that still match and compiles, less well tuned, instead of failing.
  # GCC's note on a stale profile, "Missing counts for called function", has
  # no -W option of its own, so this build does not make warnings errors: the
  # same sources are compiled with -Werror by the training build (build-pgo)
  # and the sanitizer build, which make test runs.
  add_compile_options(-fprofile-use -fprofile-partial-training -Wno-missing-profile
                      -Wno-coverage-mismatch -Wno-error ${SL_PGO_FLAGS})
  add_link_options(-fprofile-use -fprofile-partial-training)
endif()

file(GLOB SL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.c)
list(REMOVE_ITEM SL_SOURCES ${CMAKE_SOURCE_DIR}/src/cli/main.c)
add_library(slcore STATIC ${SL_SOURCES})
target_include_directories(slcore PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(slcore PUBLIC embree OpenEXR::OpenEXRCore PNG::PNG Threads::Threads MPI::MPI_C m)

add_executable(shadowlayers ${CMAKE_SOURCE_DIR}/src/cli/main.c)
target_link_libraries(shadowlayers PRIVATE slcore)
# The release binary is optimised across modules (link-time optimisation: the
# hot path crosses sampler, shading and integrator files). The library's
# objects stay fat, so the unit tests link them without LTO, as before. The
# PGO training build skips it: counts are taken before inlining, so they
# are the same with or without.
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT SL_FUZZ AND NOT SL_PGO STREQUAL "generate")
  target_compile_options(slcore PRIVATE -flto=auto -ffat-lto-objects)
  target_compile_options(shadowlayers PRIVATE -flto=auto)
  target_link_options(shadowlayers PRIVATE -flto=auto)
endif()

# fuzz/: one libFuzzer target per reader (SL_FUZZ), or, in the other builds,
# the same code replaying the seeds and every regression input (ctest).
file(GLOB SL_FUZZERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/fuzz/fuzz_*.c)
foreach(fuzz_src ${SL_FUZZERS})
  get_filename_component(fuzz_name ${fuzz_src} NAME_WE)
  string(REPLACE "fuzz_" "" fuzz_target ${fuzz_name})
  if(SL_FUZZ)
    add_executable(${fuzz_name} ${fuzz_src})
    target_link_options(${fuzz_name} PRIVATE -fsanitize=fuzzer)
    set(fuzz_exe ${fuzz_name})
  else()
    # The render target starts from the scene target's seeds.
    set(fuzz_seeds ${CMAKE_SOURCE_DIR}/fuzz/seeds/${fuzz_target})
    if(fuzz_target STREQUAL "render")
      list(APPEND fuzz_seeds ${CMAKE_SOURCE_DIR}/fuzz/seeds/scene)
    endif()
    add_executable(replay_${fuzz_target} ${fuzz_src} ${CMAKE_SOURCE_DIR}/fuzz/standalone.c)
    add_test(NAME fuzz_replay_${fuzz_target}
             COMMAND replay_${fuzz_target} ${fuzz_seeds}
                     ${CMAKE_SOURCE_DIR}/tests/fuzz-regressions/${fuzz_target})
    set_tests_properties(fuzz_replay_${fuzz_target} PROPERTIES TIMEOUT 300)
    set(fuzz_exe replay_${fuzz_target})
  endif()
  target_include_directories(${fuzz_exe} PRIVATE ${CMAKE_SOURCE_DIR}/fuzz)
  target_link_libraries(${fuzz_exe} PRIVATE slcore)
endforeach()
if(SL_FUZZ)
  return()
endif()

enable_testing()
set(SL_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared scenes and documents")
file(GLOB SL_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.c)
foreach(test_src ${SL_TESTS})
  get_filename_component(test_name ${test_src} NAME_WE)
  add_executable(${test_name} ${test_src})
  target_link_libraries(${test_name} PRIVATE slcore)
  add_test(NAME ${test_name} COMMAND ${test_name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${test_name} PROPERTIES
    ENVIRONMENT "SL_SOURCE_DIR=${CMAKE_SOURCE_DIR};SL_SHARED_DIR=${SL_SHARED_DIR};SL_BINARY=$<TARGET_FILE:shadowlayers>"
    SKIP_RETURN_CODE 77 TIMEOUT 900)
endforeach()

# The commands on every fuzz regression input and seed: no signal, no hang,
# failures name the file.
add_test(NAME fuzz_regressions_cli
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/fuzz_regressions_cli.sh $<TARGET_FILE:shadowlayers>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(fuzz_regressions_cli PROPERTIES TIMEOUT 900)

# The folder layering of src/ (docs/ARCHITECTURE.md): a forbidden include fails the suite.
add_test(NAME include_rules COMMAND sh ${CMAKE_SOURCE_DIR}/tools/check-includes.sh ${CMAKE_SOURCE_DIR}/src)

# STYLE: a function over about 100 lines says why above it (tools/long-functions.sh lists them).
add_test(NAME function_lengths COMMAND sh ${CMAKE_SOURCE_DIR}/tools/long-functions.sh ${CMAKE_SOURCE_DIR}/src 100)
