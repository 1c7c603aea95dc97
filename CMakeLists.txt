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

include(GNUInstallDirs)
set(CTX3D_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)
# Installed, the binaries find the kernel library, and the kernel its plugins, relative to
# themselves (bin/../lib, lib/ctx3d/plugins): the prefix can move.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CTX3D_INSTALL_PLUGINS ON)

# ---- the kernel library and the ctx3d executable ------------------------------------------
add_library(ctx3d_kernel SHARED
  kernel/src/cache.cpp
  kernel/src/graph.cpp
  kernel/src/registry.cpp
  kernel/src/report.cpp
  kernel/src/run.cpp
  kernel/src/recorder.cpp
  kernel/src/util.cpp)
target_include_directories(ctx3d_kernel PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/kernel/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> ${PCL_INCLUDE_DIRS})
target_compile_definitions(ctx3d_kernel
  PUBLIC ${PCL_DEFINITIONS}
  PRIVATE CTX3D_DEFAULT_PLUGIN_DIR="${CTX3D_PLUGIN_OUTPUT_DIR}" CTX3D_VERSION="${PROJECT_VERSION}"
          CTX3D_INSTALLED_PLUGIN_SUBDIR="ctx3d/plugins")
# The kernel links no PCL library: it knows graphs, not point clouds. It sees PCL's headers
# only for the build fingerprint (plugin.hpp), which every plugin must share with it.
target_link_libraries(ctx3d_kernel
  PUBLIC Boost::boost
  PRIVATE tinyxml2::tinyxml2 nlohmann_json::nlohmann_json Boost::filesystem Threads::Threads ${CMAKE_DL_LIBS})
set_target_properties(ctx3d_kernel PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# ---- the port types shared by the point-cloud stages (scene, samples, model, ...) ----------
# A library of its own that stage plugins link; its manifest registers the types with the
# kernel when the first plugin linking it loads (plugins/types/manifest.cpp).
add_library(ctx3d_types SHARED plugins/types/artifacts.cpp plugins/types/manifest.cpp)
target_include_directories(ctx3d_types PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/plugins/types/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ctx3d_types PUBLIC ctx3d_kernel ${PCL_COMMON_LIBRARIES})
set_target_properties(ctx3d_types PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON EXPORT_NAME types)

add_executable(ctx3d kernel/cli/main.cpp)
target_compile_definitions(ctx3d PRIVATE CTX3D_VERSION="${PROJECT_VERSION}" CTX3D_GRAPH_DIR="${CMAKE_SOURCE_DIR}/graphs"
  CTX3D_INSTALLED_GRAPH_DIR="../${CMAKE_INSTALL_DATADIR}/ctx3d/graphs")
target_link_libraries(ctx3d PRIVATE ctx3d_kernel)

include(${CMAKE_SOURCE_DIR}/cmake/ctx3dPlugin.cmake)  # ctx3d_add_plugin()

add_subdirectory(plugins)

# ---- install and find_package(ctx3d) ----------------------------------------------------------
# `cmake --install build --prefix P`: bin/ctx3d, lib/libctx3d_kernel.so, lib/libctx3d_types.so, lib/ctx3d/plugins/,
# include/ctx3d/, share/ctx3d/graphs/, lib/cmake/ctx3d/ (find_package(ctx3d) for plugins
# built out of tree; the build tree exports the same, so -Dctx3d_DIR=build works too).
include(CMakePackageConfigHelpers)
set_target_properties(ctx3d_kernel PROPERTIES EXPORT_NAME kernel)
install(TARGETS ctx3d_kernel ctx3d_types EXPORT ctx3dTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS ctx3d RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY kernel/include/ plugins/types/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY graphs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ctx3d/graphs)
install(EXPORT ctx3dTargets NAMESPACE ctx3d:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ctx3d)
install(FILES cmake/ctx3dPlugin.cmake ${CMAKE_BINARY_DIR}/ctx3dConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ctx3d)
install(FILES ${CMAKE_BINARY_DIR}/ctx3dConfig-install.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ctx3d RENAME ctx3dConfig.cmake)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/ctx3dConfigVersion.cmake COMPATIBILITY SameMinorVersion)
set(CTX3D_CONFIG_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/ctx3d/plugins)
configure_package_config_file(cmake/ctx3dConfig.cmake.in ${CMAKE_BINARY_DIR}/ctx3dConfig-install.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ctx3d PATH_VARS CTX3D_CONFIG_PLUGIN_DIR)
# The build tree as a package too.
export(EXPORT ctx3dTargets NAMESPACE ctx3d:: FILE ${CMAKE_BINARY_DIR}/ctx3dTargets.cmake)
configure_file(cmake/ctx3dPlugin.cmake ${CMAKE_BINARY_DIR}/ctx3dPlugin.cmake COPYONLY)
set(CTX3D_CONFIG_PLUGIN_DIR ${CTX3D_PLUGIN_OUTPUT_DIR})
configure_package_config_file(cmake/ctx3dConfig.cmake.in ${CMAKE_BINARY_DIR}/ctx3dConfig.cmake
  INSTALL_DESTINATION ${CMAKE_BINARY_DIR} PATH_VARS CTX3D_CONFIG_PLUGIN_DIR INSTALL_PREFIX ${CMAKE_BINARY_DIR})

# `cpack -G TGZ` in the build folder: the installed tree above as ctx3d-VERSION-Linux.tar.gz.
set(CPACK_PACKAGE_NAME ctx3d)
set(CPACK_PACKAGE_VENDOR "ctx3d")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "3D object context in indoor point clouds: a dataflow plugin pipeline")
set(CPACK_GENERATOR TGZ)
include(CPack)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
