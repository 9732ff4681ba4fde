# sim: scene -> MPS solver -> particle cache. Depends on nothing of ours.
file(GLOB_RECURSE SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mpsfx_sim STATIC ${SIM_SOURCES})
mpsfx_code_identity(mpsfx_sim sim LIBRARY_HEADERS openvdb/version.h Eigen/src/Core/util/Macros.h
                    SuiteSparse_config.h oneapi/tbb/version.h)
target_include_directories(mpsfx_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mpsfx_sim PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
                                 OpenVDB::openvdb mpsfx_cholmod)
target_compile_definitions(mpsfx_sim PRIVATE MPSFX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The neighbour search's float distance test: SSE2 intrinsics on x86; elsewhere a loop written to be vectorised,
# which GCC does at -O3 (its -O2 cost model leaves loops of unknown trip count scalar). No -ffast-math: the lists
# equal a double-precision test's.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/mps/neighbor_grid.cpp PROPERTIES COMPILE_OPTIONS "-O3")
