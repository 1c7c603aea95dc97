cmake_minimum_required(VERSION 3.20)
# C as well: VTK (found through PCL) asks for MPI with its C component.
project(ctx3d VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Debian's PCL is built for baseline x86-64. Code that shares PCL or Eigen fixed-size
# types with it must be built the same way: never -march=native here (Eigen alignment
# would differ across the library boundary and crash).
if(CMAKE_CXX_FLAGS MATCHES "march=native")
  message(FATAL_ERROR "ctx3d must not be built with -march=native (see docs/architecture.md, 'Build flags')")
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features filters sample_consensus segmentation)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(tinyxml2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
find_package(embree 3 REQUIRED)          # ray casting for scene.synthesize
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)  # PNG/SVG pictures and plots

set(CTX3D_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)

# ---- the kernel library and the ctx3d executable ------------------------------------------
add_library(ctx3d_kernel SHARED
  kernel/src/artifacts.cpp
  kernel/src/graph.cpp
  kernel/src/registry.cpp
  kernel/src/report.cpp
  kernel/src/run.cpp
  kernel/src/util.cpp)
target_include_directories(ctx3d_kernel PUBLIC ${CMAKE_SOURCE_DIR}/kernel/include ${PCL_INCLUDE_DIRS})
target_compile_definitions(ctx3d_kernel
  PUBLIC ${PCL_DEFINITIONS}
  PRIVATE CTX3D_DEFAULT_PLUGIN_DIR="${CTX3D_PLUGIN_OUTPUT_DIR}" CTX3D_VERSION="${PROJECT_VERSION}")
target_link_libraries(ctx3d_kernel
  PUBLIC ${PCL_COMMON_LIBRARIES} Boost::boost
  PRIVATE tinyxml2::tinyxml2 nlohmann_json::nlohmann_json Boost::filesystem Threads::Threads ${CMAKE_DL_LIBS})
set_target_properties(ctx3d_kernel PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_executable(ctx3d kernel/cli/main.cpp)
target_compile_definitions(ctx3d PRIVATE CTX3D_VERSION="${PROJECT_VERSION}" CTX3D_GRAPH_DIR="${CMAKE_SOURCE_DIR}/graphs")
target_link_libraries(ctx3d PRIVATE ctx3d_kernel)

# ctx3d_add_plugin(NAME SOURCES ... [LIBS ...] [OUTPUT_DIR dir])
# One MODULE library per plugin, hidden visibility: only the manifest is exported.
function(ctx3d_add_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIR" "SOURCES;LIBS" ${ARGN})
  if(NOT P_OUTPUT_DIR)
    set(P_OUTPUT_DIR ${CTX3D_PLUGIN_OUTPUT_DIR})
  endif()
  add_library(ctx3d_${name} MODULE ${P_SOURCES})
  set_target_properties(ctx3d_${name} PROPERTIES
    PREFIX "" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${P_OUTPUT_DIR})
  target_link_libraries(ctx3d_${name} PRIVATE ctx3d_kernel ${P_LIBS})
  add_dependencies(ctx3d ctx3d_${name})
endfunction()

add_subdirectory(plugins)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
