# `constellation verify`: the quick tier of the verification study as a CTest test,
# the mutation list, and that every mutation is caught (the study exits 1 and prints
# "verdict: FAIL") on a reduced case set (the hidden --cases N: the first N quick cases).
# Each run starts from an empty output directory, so that no case file of an earlier build is
# resumed.
set(_cli $<TARGET_FILE:constellation>)
set(_vout ${CMAKE_BINARY_DIR}/verify-ctest)

cli_json_test(NAME cli:verify:mutate_list ARGS verify --mutate list
  CHECKS ". length 5" "0 == child-probability-2pct" "1 == ignore-leaf-safe-part"
         "2 == shrink-bounds-1pct" "3 == estimator-tail-bias-1pct" "4 == thread-dependent-seed")

add_test(NAME cli:verify:unknown_mutation COMMAND ${_cli} verify --mutate nope --out ${_vout}/nope)
set_tests_properties(cli:verify:unknown_mutation PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "--mutate: unknown mutation 'nope'")

add_test(NAME cli:verify:bad_shard COMMAND ${_cli} verify --shard 3/2 --out ${_vout}/bad)
set_tests_properties(cli:verify:bad_shard PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "--shard: need 0 ≤ i < N")

# The quick tier: every property must hold (exit 0, "verdict: PASS").
add_test(NAME cli:verify:quick
         COMMAND sh -c "rm -rf \"$1\" && \"$0\" verify --tier quick --threads 2 --out \"$1\" --source-dir \"$2\""
                 ${_cli} ${_vout}/quick ${PROJECT_SOURCE_DIR})
# In the default tier (label unit): 13 cases, 176 s on this 2-core machine (2026-12-13).
set_tests_properties(cli:verify:quick PROPERTIES LABELS unit TIMEOUT 600
  PASS_REGULAR_EXPRESSION "verdict: PASS")

# Each mutation must be caught: exit code 1 and the FAIL verdict.
foreach(_m child-probability-2pct ignore-leaf-safe-part shrink-bounds-1pct
           estimator-tail-bias-1pct thread-dependent-seed)
  add_test(NAME cli:verify:mutation_caught:${_m}
           COMMAND sh -c "rm -rf \"$1\"; mkdir -p \"$1\"; \"$0\" verify --tier quick --cases 3 --threads 2 --mutate $3 --out \"$1\" --source-dir \"$2\" > \"$1/run.log\" 2>&1; rc=$?; cat \"$1/run.log\"; test $rc -eq 1 && grep -q 'verdict: FAIL' \"$1/run.log\""
                   ${_cli} ${_vout}/mutation-${_m} ${PROJECT_SOURCE_DIR} ${_m})
  set_tests_properties(cli:verify:mutation_caught:${_m} PROPERTIES LABELS unit TIMEOUT 300)
endforeach()
