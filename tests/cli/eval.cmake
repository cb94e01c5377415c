# `constellation eval`: outputs on shipped networks, clipping of .nnet inputs, conditioning, and
# the exit code (3) and message of bad input. Expected values were computed independently
# with plain Python loops over the files (float64), checked here to 12 significant digits.
set(_cli $<TARGET_FILE:constellation>)
set(_nets ${PROJECT_SOURCE_DIR}/datasets/networks)
set(_acas ${PROJECT_SOURCE_DIR}/datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet)

cli_json_test(NAME cli:eval:json_output ARGS eval ${_nets}/random_2x8x8x1_seed1.json --input 0.5,-0.25
  CHECKS "command == eval" "schema_version == 1" "output length 1"
         "output.0 >= 0.408553396674" "output.0 < 0.408553396675" "clipped absent")
cli_json_test(NAME cli:eval:nnet_output ARGS eval ${_acas} --input 30000,0.5,-0.5,300,400
  CHECKS "clipped == false" "output length 5"
         "output.0 <= -0.480096458567" "output.0 > -0.480096458568"
         "output.1 >= 0.421579506839" "output.1 < 0.421579506840"
         "output.2 >= 0.394174458805" "output.2 < 0.394174458806"
         "output.3 >= 0.391112038849" "output.3 < 0.391112038850"
         "output.4 >= 0.410910061205" "output.4 < 0.410910061206")
cli_json_test(NAME cli:eval:nnet_clipped ARGS eval ${_acas} --input 70000,0.1,0.2,500,500
  CHECKS "clipped == true" "evaluated_at.0 >= 60760" "evaluated_at.0 <= 60760")
# Conditioning on a 60-entry state leaves the 2 action inputs.
string(REPEAT "0," 59 _state)
cli_json_test(NAME cli:eval:state
  ARGS eval ${_nets}/random_62x8x8x1_seed7.json --input 0.1,0.2 --state ${_state}0
  CHECKS "output.0 type NUMBER" "state length 60")
# Bad input: message on stderr and exit code 3 (kExitInputError), checked together via sh.
add_test(NAME cli:eval:missing_file
         COMMAND sh -c "\"$0\" eval /nonexistent/net.json --input 1,2 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:eval:missing_file PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: /nonexistent/net.json: cannot open file.*exit=3")

add_test(NAME cli:eval:unknown_format
         COMMAND sh -c "\"$0\" eval /nonexistent/net.onnx --input 1,2 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:eval:unknown_format PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "unknown network format '.onnx'.*exit=3")

add_test(NAME cli:eval:wrong_input_size
         COMMAND sh -c "\"$0\" eval \"$1\" --input 1,2,3 2>&1; echo \"exit=$?\"" ${_cli}
                 ${_nets}/random_2x8x8x1_seed1.json)
set_tests_properties(cli:eval:wrong_input_size PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --input has 3 entries, the network .*random_2x8x8x1_seed1.json takes 2 inputs.*exit=3")

add_test(NAME cli:eval:wrong_state_size
         COMMAND sh -c "\"$0\" eval \"$1\" --state 1,2 --input 1,2 2>&1; echo \"exit=$?\"" ${_cli}
                 ${_nets}/random_62x8x8x1_seed7.json)
set_tests_properties(cli:eval:wrong_state_size PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --state has 2 and --input 2 entries \\(4 in all\\), the network .* takes 62 inputs.*exit=3")

add_test(NAME cli:eval:malformed_input
         COMMAND sh -c "\"$0\" eval \"$1\" --input 1,x 2>&1; echo \"exit=$?\"" ${_cli}
                 ${_nets}/random_2x8x8x1_seed1.json)
set_tests_properties(cli:eval:malformed_input PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --input: item 1 \\('x'\\) is not a finite number.*exit=3")

# Finite inputs whose output overflows float64: a message and exit 3, not a null in the JSON.
add_test(NAME cli:eval:overflow
         COMMAND sh -c "\"$0\" eval \"$1\" --input 1e308,-1e308 2>&1; echo \"exit=$?\"" ${_cli}
                 ${_nets}/random_2x8x8x1_seed1.json)
set_tests_properties(cli:eval:overflow PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: the output of .*random_2x8x8x1_seed1.json overflows at this input.*exit=3")
