# `constellation random-network`: the shipped datasets/networks files regenerate byte for byte
# from the commands in their README, and bad arguments give exit code 3 with a message.
set(_cli $<TARGET_FILE:constellation>)
set(_nets ${PROJECT_SOURCE_DIR}/datasets/networks)

foreach(_spec "2,8,8,1;1;random_2x8x8x1_seed1" "68,64,64,1;8;random_68x64x64x1_seed8")
  list(GET _spec 0 _sizes)
  list(GET _spec 1 _seed)
  list(GET _spec 2 _name)
  add_test(NAME cli:random-network:regenerates_${_name}
           COMMAND sh -c "\"$0\" random-network --sizes $1 --seed $2 --out \"$3\" >/dev/null && cmp \"$3\" \"$4\" && echo identical"
                   ${_cli} ${_sizes} ${_seed} ${CMAKE_CURRENT_BINARY_DIR}/${_name}.json
                   ${_nets}/${_name}.json)
  set_tests_properties(cli:random-network:regenerates_${_name} PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "identical")
endforeach()

cli_json_test(NAME cli:random-network:stdout ARGS random-network --sizes 2,3,1 --seed 4 --scale 0.5
  CHECKS "command == random-network" "network.layers length 2" "scale == 0.5" "seed == 4")

add_test(NAME cli:random-network:bad_sizes
         COMMAND sh -c "\"$0\" random-network --sizes 2,0,1 --seed 1 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:random-network:bad_sizes PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --sizes: item 1 \\(0\\) is not a positive integer layer width.*exit=3")

add_test(NAME cli:random-network:bad_scale
         COMMAND sh -c "\"$0\" random-network --sizes 2,3,1 --seed 1 --scale -1 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:random-network:bad_scale PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --scale: -1 is not finite and positive.*exit=3")
