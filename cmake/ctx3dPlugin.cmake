# ctx3d_add_plugin(NAME SOURCES ... [LIBS ...] [OUTPUT_DIR dir])
# One MODULE library ctx3d_NAME.so per plugin, hidden visibility: only its manifest
# (CTX3D_PLUGIN) is exported. It links the kernel and the port types library. Used by the
# project itself and, through find_package(ctx3d), by plugins built out of tree. Never add -march=native: Debian's PCL and Eigen are built
# for baseline x86-64, and Eigen's alignment would differ across the library boundary.
function(ctx3d_add_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIR" "SOURCES;LIBS" ${ARGN})
  if(NOT P_OUTPUT_DIR)
    if(DEFINED CTX3D_PLUGIN_OUTPUT_DIR)
      set(P_OUTPUT_DIR ${CTX3D_PLUGIN_OUTPUT_DIR})
    else()
      set(P_OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
    endif()
  endif()
  add_library(ctx3d_${name} MODULE ${P_SOURCES})
  set_target_properties(ctx3d_${name} PROPERTIES
    PREFIX "" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
    LIBRARY_OUTPUT_DIRECTORY ${P_OUTPUT_DIR})
  # The kernel, and the shared port types (scene, samples, ...): a plugin's specs name them,
  # and the kernel registers them from this library when the plugin loads.
  if(TARGET ctx3d_kernel)
    target_link_libraries(ctx3d_${name} PRIVATE ctx3d_kernel ctx3d_types ${P_LIBS})
  else()
    target_link_libraries(ctx3d_${name} PRIVATE ctx3d::kernel ctx3d::types ${P_LIBS})
  endif()
  if(TARGET ctx3d)
    add_dependencies(ctx3d ctx3d_${name})
  endif()
  if(CTX3D_INSTALL_PLUGINS)
    # Installed in lib/ctx3d/plugins: the kernel and types libraries are two folders up.
    set_target_properties(ctx3d_${name} PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
    install(TARGETS ctx3d_${name} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/ctx3d/plugins)
  endif()
endfunction()
