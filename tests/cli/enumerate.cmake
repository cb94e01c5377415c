# `constellation enumerate`: region counts on a network checked by hand (1 input, three ReLUs
# with breakpoints −0.5, 0, 0.5 in [−1, 1]: 4 regions), the output fields and envelope, an
# ACAS Xu sub-box in raw units (and one clipped to the .nnet domain), and bad input with
# message and exit code.
set(_cli $<TARGET_FILE:constellation>)
set(_acas ${PROJECT_SOURCE_DIR}/datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet)
set(_hinge ${CMAKE_CURRENT_BINARY_DIR}/enumerate_hinges.json)
file(WRITE ${_hinge} [=[
{"layers": [
  {"weights": [[1], [1], [1]], "biases": [0, -0.5, 0.5]},
  {"weights": [[1, 1, 1]], "biases": [0]}
]}
]=])
cli_json_test(NAME cli:enumerate:hinges ARGS enumerate ${_hinge} --lower -1 --upper 1 --patterns
  CHECKS "command == enumerate" "schema_version == 1" "status == complete" "regions == 4"
         "splits == 3" "lp_failures == 0" "lp_calls type NUMBER" "seconds type NUMBER"
         "cpu_seconds type NUMBER" "threads type NUMBER" "tool.git_sha type STRING"
         "tool.compiler type STRING" "tool.build_type type STRING" "layers length 1"
         "layers.0.stars == 4" "patterns length 4" "patterns.0 == 000" "patterns.3 == 111")
# The breakpoint 0.5 lies outside [−1, 0.25]: 3 regions.
cli_json_test(NAME cli:enumerate:hinges_sub_box ARGS enumerate ${_hinge} --lower -1 --upper 0.25
  CHECKS "regions == 3" "box.upper.0 == 0.25")
cli_json_test(NAME cli:enumerate:acas_sub_box
  ARGS enumerate ${_acas} --lower 55947.691,-0.05,-0.05,1145,0 --upper 60760,0.05,0.05,1200,60
       --threads 2
  CHECKS "status == complete" "regions >= 100" "lp_calls >= 1" "layers length 6"
         "clipped_to_domain == false" "threads == 2" "lp_failures == 0")
cli_json_test(NAME cli:enumerate:acas_clipped
  ARGS enumerate ${_acas} --lower 55947.691,-0.05,-0.05,1145,0 --upper 70000,0.05,0.05,1300,60
  CHECKS "clipped_to_domain == true" "box.upper.0 == 60760.0" "box.upper.3 == 1200.0"
         "status == complete")

add_test(NAME cli:enumerate:size_mismatch
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower -1,-1 --upper 1,1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_hinge})
set_tests_properties(cli:enumerate:size_mismatch PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --lower has 2 entries, but the network .*enumerate_hinges.json takes 1 inputs.*exit=3")
add_test(NAME cli:enumerate:inverted_box
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower 1 --upper -1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_hinge})
set_tests_properties(cli:enumerate:inverted_box PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --lower/--upper box: lower\\[0\\] = 1 is not below upper\\[0\\] = -1.*exit=3")
add_test(NAME cli:enumerate:outside_domain
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower 0,0,0,1300,0 --upper 1,1,1,1400,1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_acas})
set_tests_properties(cli:enumerate:outside_domain PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --lower/--upper box: coordinate 3 .* does not overlap the network's input domain.*exit=3")
add_test(NAME cli:enumerate:negative_threads
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower -1 --upper 1 --threads -1 2>&1; echo \"exit=$?\""
                 ${_cli} ${_hinge})
set_tests_properties(cli:enumerate:negative_threads PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: enumerate: threads = -1 is negative.*exit=3")
add_test(NAME cli:enumerate:bad_number
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower -1 --upper 1x 2>&1; echo \"exit=$?\""
                 ${_cli} ${_hinge})
set_tests_properties(cli:enumerate:bad_number PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --upper.*exit=3")
add_test(NAME cli:enumerate:missing_file
         COMMAND sh -c "\"$0\" enumerate /nonexistent/net.json --lower -1 --upper 1 2>&1; echo \"exit=$?\""
                 ${_cli})
set_tests_properties(cli:enumerate:missing_file PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: .*nonexistent/net.json.*exit=3")
add_test(NAME cli:enumerate:missing_box
         COMMAND sh -c "\"$0\" enumerate \"$1\" --lower -1 2>&1; echo \"exit=$?\"" ${_cli} ${_hinge})
set_tests_properties(cli:enumerate:missing_box PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "--upper is required.*exit=2")
