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
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG -march=x86-64-v2")

file(GLOB SL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.c)
list(REMOVE_ITEM SL_SOURCES ${CMAKE_SOURCE_DIR}/src/cli/main.c)
add_library(slcore STATIC ${SL_SOURCES})
target_include_directories(slcore PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(slcore PUBLIC embree OpenEXR::OpenEXRCore PNG::PNG Threads::Threads MPI::MPI_C m)

add_executable(shadowlayers ${CMAKE_SOURCE_DIR}/src/cli/main.c)
target_link_libraries(shadowlayers PRIVATE slcore)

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

# The folder layering of src/ (docs/ARCHITECTURE.md): a forbidden include fails the suite.
add_test(NAME include_rules COMMAND sh ${CMAKE_SOURCE_DIR}/tools/check-includes.sh ${CMAKE_SOURCE_DIR}/src)
