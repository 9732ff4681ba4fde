# render: meshes -> Embree path tracer / OSMesa preview -> PNG/EXR frames, image comparison, movies.
# Depends on sim (utilities, cache manifest); never on surface. See ../shared/DEPENDENCIES.md for the traps.
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenImageIO CONFIG REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

# Trap 3: OpenImageIO's target names /usr/include/opencv4, which exists only with libopencv-dev installed.
foreach(_oiio_target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  if(TARGET ${_oiio_target})
    get_target_property(_dirs ${_oiio_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      set(_kept)
      foreach(_d ${_dirs})
        if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
          list(APPEND _kept "${_d}")
        endif()
      endforeach()
      set_target_properties(${_oiio_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endif()
endforeach()

file(GLOB_RECURSE RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mpsfx_render STATIC ${RENDER_SOURCES})
mpsfx_code_identity(mpsfx_render render LIBRARY_HEADERS embree3/rtcore_config.h OpenImageIO/oiioversion.h
                    GL/osmesa.h)
target_include_directories(mpsfx_render PUBLIC ${PROJECT_SOURCE_DIR})
# Trap 5: OSMesa carries its own GL entry points; nothing may link libGL before it.
# OSMesa is public so that bench_render can time a plain OpenGL draw beside the preview in one process.
target_link_libraries(mpsfx_render PUBLIC mpsfx_sim PkgConfig::OSMESA PRIVATE embree assimp::assimp
                      OpenImageIO::OpenImageIO)
# The path tracer's inner loop: -fno-math-errno lets sqrt compile to one instruction (results are unchanged; only
# errno would be); -O3 inlines the BSDF and sampling code into the loop. No -ffast-math: results stay reproducible.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/path_tracer.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno")
