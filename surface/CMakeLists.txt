# surface: particle cache -> per-material meshes (PLY) and level sets (VDB). Depends on sim only.
# OpenVDB tool templates are instantiated in a few .cpp files (levelset_*.cpp, vdb_*.cpp); headers stay light.
file(GLOB_RECURSE SURFACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mpsfx_surface STATIC ${SURFACE_SOURCES})
mpsfx_code_identity(mpsfx_surface surface LIBRARY_HEADERS openvdb/version.h)
target_include_directories(mpsfx_surface PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mpsfx_surface PUBLIC mpsfx_sim)
