# A layer's code identity: the SHA-256 of its sources (.h/.cpp, sorted by path), as a generated header
# <build>/generated/mpsfx/code_<layer>.h defining MPSFX_CODE_<LAYER>. It is regenerated whenever one of those files
# changes, so `mpsfx run` can tell outputs made by other code of that layer and redo them (app/verb_run.cpp).
#   mpsfx_code_identity(<target> <layer>)   e.g. mpsfx_code_identity(mpsfx_sim sim)
function(mpsfx_code_identity target layer)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${layer}/*.cpp ${PROJECT_SOURCE_DIR}/${layer}/*.h)
  list(SORT files)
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
