# Unit tests: every tests/unit/test_*.c is one executable and one ctest test. A first line
# "/* np: 1 2 3" runs it on those rank counts (oversubscribed where needed).
set(ERM_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
file(GLOB ERM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
foreach(src ${ERM_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${ERM_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
  target_link_libraries(${name} PRIVATE ermorph)
  file(STRINGS ${src} np_line LIMIT_COUNT 1 REGEX "^/\\* np:")
  if(np_line)
    string(REGEX REPLACE "^/\\* np:" "" nps "${np_line}")
    separate_arguments(nps)
    foreach(np ${nps})
      add_test(NAME unit.${name}.np${np} COMMAND ${MPIEXEC_EXECUTABLE} -n ${np} --oversubscribe $<TARGET_FILE:${name}> -options_left no)
      set_tests_properties(unit.${name}.np${np} PROPERTIES ENVIRONMENT "${ERM_MPI_ENV};ERM_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data")
    endforeach()
  else()
    add_test(NAME unit.${name} COMMAND ${name} -options_left no)
    set_tests_properties(unit.${name} PROPERTIES ENVIRONMENT "ERM_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data")
  endif()
endforeach()

# Regression tests: every tests/regress/NAME.opts runs through `ermorph -summary` and is compared
# key by key with tests/regress/NAME.json. A line "# np: 1 2" in the options file sets the ranks.
add_executable(erm_jsoncompare regress/jsoncompare.c)
target_compile_options(erm_jsoncompare PRIVATE ${ERM_WARNINGS})
target_link_libraries(erm_jsoncompare PRIVATE PkgConfig::CJSON m)
file(GLOB ERM_REGRESS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regress/*.opts)
foreach(opts ${ERM_REGRESS})
  get_filename_component(name ${opts} NAME_WE)
  file(STRINGS ${opts} np_line REGEX "^# *np:")
  set(nps 1)
  if(np_line)
    string(REGEX REPLACE "^# *np:" "" nps "${np_line}")
    separate_arguments(nps)
  endif()
  foreach(np ${nps})
    add_test(NAME regress.${name}.np${np}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regress/run.sh $<TARGET_FILE:ermorph_app> $<TARGET_FILE:erm_jsoncompare> ${opts} ${np})
    set_tests_properties(regress.${name}.np${np} PROPERTIES ENVIRONMENT "ERM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  endforeach()
endforeach()

# Command-line behaviour tests: tests/cli/*.sh, each run with the ermorph binary.
file(GLOB ERM_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(script ${ERM_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:ermorph_app>)
  # a hang fails here, not through wall-clock limits inside the scripts
  set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "ERM_SOURCE_DIR=${CMAKE_SOURCE_DIR};ERM_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data" TIMEOUT 900)
endforeach()

# The layers of src/ point one way (docs/architecture.md).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME cli.layers COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/layers.py ${CMAKE_SOURCE_DIR})

# The installed tree, used as a user would (pkg-config and find_package).
add_test(NAME install.consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})

# Fuzz campaign over the mesh readers.
add_subdirectory(fuzz)
