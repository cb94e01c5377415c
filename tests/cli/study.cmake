# `constellation study-complexity`: the JSON parts on tiny grids (well under a second), the
# arrangement bound against hand-computed values, and bad options (message, exit code 3).
set(_cli $<TARGET_FILE:constellation>)

# One hidden layer of n = 4 neurons in d = 2: Σ_{i≤2} C(4, i) = 1 + 4 + 6 = 11 regions at most
# (Zaslavsky), 2^4 = 16; the enumeration inside the box must not exceed 11 leaves.
cli_json_test(NAME cli:study-complexity:arrangement_bound
  ARGS study-complexity --dims 2 --depths 1 --enumerate-neurons 4 --no-walk --no-exact --quiet
  CHECKS "enumeration length 1" "enumeration.0.arrangement_bound == 11"
         "enumeration.0.leaves >= 1" "enumeration.0.leaves <= 11"
         "enumeration.0.status == complete" "enumeration.0.two_pow_n == 16")

# Two layers of width 3 in d = 2: (1 + 3 + 3) · (1 + 3 + 3) = 49 with k = min(2, 3) = 2; and
# d = 4 with width 2: (1 + 2 + 1) · (1 + 2 + 1) = 16 (k = min(4, 2) = 2 in layer 2).
cli_json_test(NAME cli:study-complexity:deep_arrangement_bound
  ARGS study-complexity --dims 2 --depths 2 --enumerate-neurons 6 --no-walk --no-exact --quiet
  CHECKS "enumeration.0.arrangement_bound == 49" "enumeration.0.n == 6")
cli_json_test(NAME cli:study-complexity:deep_arrangement_bound_d4
  ARGS study-complexity --dims 4 --depths 2 --enumerate-neurons 4 --no-walk --no-exact --quiet
  CHECKS "enumeration.0.arrangement_bound == 16" "enumeration.0.n == 4")

# A walk and an exact resolve on one tiny network: actions are drawn, the exact tree resolves.
cli_json_test(NAME cli:study-complexity:walk_and_exact
  ARGS study-complexity --dims 2 --depths 1 --neurons 4 --safe-masses 0.5 --actions 3
       --opportunistic 0 --no-enumeration --quiet
  CHECKS "command == study-complexity" "exact.0.resolved == true" "walk.0.actions == 3"
         "walk.0.first.outcome == action" "walk.0.log10_bound_us type NUMBER"
         "unit_costs length 1" "enumeration length 0")

# Bad options name the option and exit with 3.
add_test(NAME cli:study-complexity:bad_dims
         COMMAND sh -c "\"$0\" study-complexity --dims 0 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:study-complexity:bad_dims PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "error: --dims: need at least one dimension, each >= 1.*exit=3")
add_test(NAME cli:study-complexity:bad_mass
         COMMAND sh -c "\"$0\" study-complexity --safe-masses 0.5,2 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:study-complexity:bad_mass PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "error: --safe-masses: each must be in \\(0, 1\\].*exit=3")
add_test(NAME cli:study-complexity:bad_estimator
         COMMAND sh -c "\"$0\" study-complexity --dims 2 --estimator nope 2>&1; echo \"exit=$?\""
                 ${_cli})
set_tests_properties(cli:study-complexity:bad_estimator PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "error: .*nope.*exit=3")
