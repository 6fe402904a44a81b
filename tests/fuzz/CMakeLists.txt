# Deterministic fuzz campaign over the mesh readers (a few hundred mutants from a fixed seed);
# the long, coverage-guided campaign is bench/fuzz.sh.
add_executable(fuzz_campaign fuzz_campaign.c fuzz_target.c)
target_compile_options(fuzz_campaign PRIVATE ${ERM_WARNINGS})
target_link_libraries(fuzz_campaign PRIVATE ermorph)
add_test(NAME fuzz.readers COMMAND fuzz_campaign -fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus -fuzz_work fuzz_work -fuzz_mutants 100 -options_left no)
set_tests_properties(fuzz.readers PROPERTIES TIMEOUT 600)
# on two ranks: rank 0 reads, every rank must get the same verdict and none may hang
add_test(NAME fuzz.readers.np2 COMMAND ${MPIEXEC_EXECUTABLE} -n 2 --oversubscribe $<TARGET_FILE:fuzz_campaign> -fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus -fuzz_work fuzz_work_np2 -fuzz_mutants 20 -options_left no)
set_tests_properties(fuzz.readers.np2 PROPERTIES TIMEOUT 600 ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# Coverage-guided targets for bench/fuzz.sh (clang, with the library built under
# -fsanitize=fuzzer-no-link,address,undefined): one binary per reader.
option(ERM_LIBFUZZER "Build libFuzzer targets for the mesh readers (clang)" OFF)
if(ERM_LIBFUZZER)
  foreach(fmt fe off h5)
    add_executable(fuzz_${fmt} fuzz_target.c)
    target_compile_definitions(fuzz_${fmt} PRIVATE ERM_LIBFUZZER ERM_FUZZ_FORMAT_NAME="${fmt}")
    target_compile_options(fuzz_${fmt} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${fmt} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${fmt} PRIVATE ermorph)
  endforeach()
endif()
