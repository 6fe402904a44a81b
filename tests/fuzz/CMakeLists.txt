# Deterministic fuzz campaign over the mesh readers (a few hundred mutants from a fixed seed);
# the long, coverage-guided campaign is bench/fuzz.sh.
add_executable(fuzz_campaign fuzz_campaign.c fuzz_target.c)
target_compile_options(fuzz_campaign PRIVATE ${ERM_WARNINGS})
target_link_libraries(fuzz_campaign PRIVATE ermorph)
add_test(NAME fuzz.readers COMMAND fuzz_campaign -fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus -fuzz_work fuzz_work -fuzz_mutants 100 -options_left no)
set_tests_properties(fuzz.readers PROPERTIES TIMEOUT 600)
