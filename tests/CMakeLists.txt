include(GoogleTest)
# One test executable per layer keeps process start-up (~0.6 s with all libraries loaded) off the many small cases.
# Validations too long for the default run live in test_long_*.cpp and carry the ctest label "long":
#   default run:   ctest -LE long        long validations:  ctest -L long
function(mpsfx_add_test_dir dir lib)
  file(GLOB fast CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.cpp)
  file(GLOB long CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_long_*.cpp)
  if(long)
    list(REMOVE_ITEM fast ${long})
  endif()
  if(fast)
    add_executable(tests_${dir} ${fast})
    target_link_libraries(tests_${dir} PRIVATE ${lib} GTest::gtest_main)
    target_compile_definitions(tests_${dir} PRIVATE MPSFX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(tests_${dir} DISCOVERY_MODE PRE_TEST WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                         PROPERTIES LABELS ${dir} TIMEOUT 1200)
  endif()
  if(long)
    add_executable(tests_long_${dir} ${long})
    target_link_libraries(tests_long_${dir} PRIVATE ${lib} GTest::gtest_main)
    target_compile_definitions(tests_long_${dir} PRIVATE MPSFX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(tests_long_${dir} DISCOVERY_MODE PRE_TEST WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                         PROPERTIES LABELS "long;${dir}" TIMEOUT 7200)
  endif()
endfunction()

mpsfx_add_test_dir(sim mpsfx_sim)
if(TARGET mpsfx_surface)
  mpsfx_add_test_dir(surface mpsfx_surface)
endif()
if(TARGET mpsfx_render)
  mpsfx_add_test_dir(render mpsfx_render)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)  # end-to-end tests of the mpsfx executable
endif()

# The neighbour search built from the same source without its AVX2 path (as on targets other than x86-64; tests_sim
# also runs the portable loop, with AVX2 switched off at run time). Its own executable: it links that one source
# file, not mpsfx_sim.
add_executable(tests_neighbor_scalar ${CMAKE_CURRENT_SOURCE_DIR}/sim/scalar/test_neighbor_scalar.cpp
                                     ${PROJECT_SOURCE_DIR}/sim/mps/neighbor_grid.cpp)
target_compile_definitions(tests_neighbor_scalar PRIVATE MPSFX_SCALAR_NEIGHBOR_SEARCH)
target_compile_options(tests_neighbor_scalar PRIVATE -O3)
target_include_directories(tests_neighbor_scalar PRIVATE ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/sim)
target_link_libraries(tests_neighbor_scalar PRIVATE Eigen3::Eigen TBB::tbb GTest::gtest_main)
gtest_discover_tests(tests_neighbor_scalar DISCOVERY_MODE PRE_TEST WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     PROPERTIES LABELS sim TIMEOUT 600)
