# A layer's code identity: the SHA-256 of what decides its results, as a generated header
# <build>/generated/mpsfx/code_<layer>.h defining MPSFX_CODE_<LAYER>: its sources (.h/.cpp, sorted by path), its
# CMakeLists.txt and the top-level one (compile options change results), and the version headers of the libraries
# whose arithmetic ends up in its outputs (a package upgrade changes them; a rebuild picks that up). It is
# regenerated whenever one of those files changes, so `mpsfx run` can tell outputs made by other code of that layer
# and redo them (app/verb_run.cpp).
#   mpsfx_code_identity(<target> <layer> [LIBRARY_HEADERS <include path>...])
#   e.g. mpsfx_code_identity(mpsfx_sim sim LIBRARY_HEADERS openvdb/version.h)
function(mpsfx_code_identity target layer)
  cmake_parse_arguments(ARG "" "" "LIBRARY_HEADERS" ${ARGN})
  file(GLOB_RECURSE files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${layer}/*.cpp ${PROJECT_SOURCE_DIR}/${layer}/*.h)
  list(APPEND files ${PROJECT_SOURCE_DIR}/${layer}/CMakeLists.txt ${PROJECT_SOURCE_DIR}/CMakeLists.txt)
  list(SORT files)
  foreach(h IN LISTS ARG_LIBRARY_HEADERS)
    string(MAKE_C_IDENTIFIER "MPSFX_VERSION_HEADER_${h}" var)
    find_file(${var} ${h} PATHS /usr/include /usr/include/eigen3 /usr/include/suitesparse NO_CACHE)
    if(NOT ${var})
      message(FATAL_ERROR "code identity of ${layer}/: library header ${h} not found")
    endif()
    list(APPEND files ${${var}})
  endforeach()
  set(out ${CMAKE_BINARY_DIR}/generated/mpsfx/code_${layer}.h)
  set(list_file ${CMAKE_BINARY_DIR}/generated/code_${layer}.files)
  string(REPLACE ";" "\n" lines "${files}")
  file(WRITE ${list_file}.in "${lines}\n")
  configure_file(${list_file}.in ${list_file} COPYONLY)
  add_custom_command(OUTPUT ${out}
                     COMMAND ${CMAKE_COMMAND} -DLAYER=${layer} -DLIST=${list_file} -DROOT=${PROJECT_SOURCE_DIR}
                             -DOUT=${out} -P ${PROJECT_SOURCE_DIR}/cmake/code_hash.cmake
                     DEPENDS ${files} ${list_file} ${PROJECT_SOURCE_DIR}/cmake/code_hash.cmake
                     COMMENT "Code identity of ${layer}/" VERBATIM)
  target_sources(${target} PRIVATE ${out})
  target_include_directories(${target} PUBLIC ${CMAKE_BINARY_DIR}/generated)
endfunction()
