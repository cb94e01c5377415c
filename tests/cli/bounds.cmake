# `constellation bounds`: one valid call per method on the running example of Singh et al.
# (POPL 2019, Fig. 2; inputs [−1, 1]², outputs x11, x12), whose published DeepPoly bounds are
# x11 ∈ [1, 5.5], x12 ∈ [0, 2] (interval arithmetic: x11 ∈ [1, 7]); conditioning on a state;
# --list; and bad input (inverted box, size mismatch, unknown method) with message and exit code.
set(_cli $<TARGET_FILE:constellation>)
set(_nets ${PROJECT_SOURCE_DIR}/datasets/networks)
# The example network, written at configure time into the build tree (no file to maintain).
set(_paper ${CMAKE_CURRENT_BINARY_DIR}/deeppoly_paper_fig2.json)
file(WRITE ${_paper} [=[
{"layers": [
  {"weights": [[1, 1], [1, -1]], "biases": [0, 0]},
  {"weights": [[1, 1], [1, -1]], "biases": [0, 0]},
  {"weights": [[1, 1], [0, 1]], "biases": [1, 0]}
]}
]=])
# Bounds are widened outward by 1e-12 of the magnitude of the computation (~3e-11 here): 5.5
# prints as 5.50000000004, 1 as 0.99999999997, 0 as -1.6e-11. The checks allow up to 1e-9.
set(_x11_lower "lower.0 >= 0.999999999" "lower.0 <= 1" "lower.1 < 0" "lower.1 >= -1e-9")
set(_x12_upper "upper.1 >= 2" "upper.1 <= 2.000000001")
cli_json_test(NAME cli:bounds:deeppoly ARGS bounds ${_paper} --lower -1,-1 --upper 1,1
  CHECKS "command == bounds" "method == deeppoly" ${_x11_lower} ${_x12_upper}
         "upper.0 >= 5.5" "upper.0 <= 5.500000001")
cli_json_test(NAME cli:bounds:interval ARGS bounds ${_paper} --lower -1,-1 --upper 1,1 --method interval
  CHECKS "method == interval" ${_x11_lower} ${_x12_upper} "upper.0 >= 7" "upper.0 <= 7.000000001")
cli_json_test(NAME cli:bounds:deeppoly_lp
  ARGS bounds ${_paper} --lower -1,-1 --upper 1,1 --method deeppoly-lp
  CHECKS "method == deeppoly-lp" "lp_calls == 0" ${_x12_upper} "upper.0 >= 5.5"
         "upper.0 <= 5.500000001")
# 62 inputs = 60 state + 2 action: the box is over the action.
string(REPEAT "0.1," 59 _state)
set(_state "${_state}0.1")
cli_json_test(NAME cli:bounds:state
  ARGS bounds ${_nets}/random_62x8x8x1_seed7.json --state ${_state} --lower -1,-1 --upper 1,1
  CHECKS "lower length 1" "lower.0 type NUMBER" "upper.0 type NUMBER" "state length 60")
cli_json_test(NAME cli:bounds:list ARGS bounds --list
  CHECKS ". length 3" "0 == interval" "1 == deeppoly" "2 == deeppoly-lp")
# Bad input: message on stderr and exit code 3 (kExitInputError) or 2 (usage), via sh.
add_test(NAME cli:bounds:inverted_box
         COMMAND sh -c "\"$0\" bounds \"$1\" --lower 1,-1 --upper -1,1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_paper})
set_tests_properties(cli:bounds:inverted_box PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --lower/--upper box: lower\\[0\\] = 1 is not below upper\\[0\\] = -1.*exit=3")

add_test(NAME cli:bounds:size_mismatch
         COMMAND sh -c "\"$0\" bounds \"$1\" --lower -1,-1,-1 --upper 1,1,1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_paper})
set_tests_properties(cli:bounds:size_mismatch PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --lower has 3 entries, but the network .*deeppoly_paper_fig2.json takes 2 inputs.*exit=3")

add_test(NAME cli:bounds:upper_size
         COMMAND sh -c "\"$0\" bounds \"$1\" --lower -1,-1 --upper 1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_paper})
set_tests_properties(cli:bounds:upper_size PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --upper has 1 entries but --lower has 2.*exit=3")

add_test(NAME cli:bounds:unknown_method
         COMMAND sh -c "\"$0\" bounds \"$1\" --lower -1,-1 --upper 1,1 --method zonotope 2>&1; echo \"exit=$?\""
                 ${_cli} ${_paper})
set_tests_properties(cli:bounds:unknown_method PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "--method: zonotope not in \\{.*interval.*\\}.*exit=2")

add_test(NAME cli:bounds:missing_box
         COMMAND sh -c "\"$0\" bounds \"$1\" 2>&1; echo \"exit=$?\"" ${_cli} ${_paper})
set_tests_properties(cli:bounds:missing_box PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: bounds: --lower is required.*exit=2")
