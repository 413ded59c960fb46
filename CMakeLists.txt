cmake_minimum_required(VERSION 3.25)
project(facsmap VERSION 0.1.0 LANGUAGES CXX)

# Options; nothing here touches global compile flags: every setting goes through a target.
option(FACSMAP_WERROR "Treat warnings as errors" OFF)
option(FACSMAP_SANITIZE_ADDRESS "Build with AddressSanitizer" OFF)
option(FACSMAP_SANITIZE_UNDEFINED "Build with UndefinedBehaviorSanitizer" OFF)
option(FACSMAP_BUILD_ENGINE "Build the Vulkan engine (solver builds without Vulkan)" ON)
# On when facsmap is the top-level project; off when a host adds it with add_subdirectory / FetchContent.
option(FACSMAP_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(FACSMAP_BUILD_SAMPLES "Build the facsmap CLI and samples" ${PROJECT_IS_TOP_LEVEL})
# libFuzzer targets (clang; scripts/fuzz.sh): every facsmap target gets coverage instrumentation.
option(FACSMAP_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(FacsmapWarnings)
include(GNUInstallDirs)
include(FacsmapModule)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)
include(FindCholmod)
# glTF export: Debian's libtinygltf-dev is a shared library (the implementation is compiled there, not here).
find_package(TinyGLTF CONFIG REQUIRED)

add_subdirectory(solver)
if(FACSMAP_BUILD_ENGINE)
  find_package(Vulkan 1.3 REQUIRED)
  find_package(glm REQUIRED)
  find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
  add_subdirectory(shaders)
  add_subdirectory(engine)
endif()
if(FACSMAP_BUILD_SAMPLES)
  find_package(CLI11 REQUIRED)
  find_package(benchmark REQUIRED)
  add_subdirectory(samples)
endif()
if(FACSMAP_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(FACSMAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

include(FacsmapPackage)
