# cli_json_test(NAME name ARGS arg... CHECKS check... [EXIT code] [TIMEOUT seconds]): a CTest
# test (label unit) that runs `constellation ARGS` and checks its JSON output by parsing it
# (json_check.cmake documents the checks). The arguments are written at configure time into a
# small spec file in the build tree, so that no quoting survives from here to the command.
set(_cli_json_dir ${CMAKE_BINARY_DIR}/tests/cli_json)
file(MAKE_DIRECTORY ${_cli_json_dir})

function(cli_json_test)
  cmake_parse_arguments(PARSE_ARGV 0 T "" "NAME;EXIT;TIMEOUT" "ARGS;CHECKS")
  if(NOT T_NAME OR NOT T_CHECKS)
    message(FATAL_ERROR "cli_json_test: NAME and CHECKS are required")
  endif()
  if(NOT DEFINED T_EXIT)
    set(T_EXIT 0)
  endif()
  if(NOT DEFINED T_TIMEOUT)
    set(T_TIMEOUT 60)
  endif()
  string(MAKE_C_IDENTIFIER "${T_NAME}" stem)
  set(spec "${_cli_json_dir}/${stem}.cmake")
  set(text "set(EXPECT_EXIT ${T_EXIT})\nset(ARGS\n")
  foreach(a IN LISTS T_ARGS)
    string(APPEND text "  [==[${a}]==]\n")
  endforeach()
  string(APPEND text ")\nset(CHECKS\n")
  foreach(c IN LISTS T_CHECKS)
    string(APPEND text "  [==[${c}]==]\n")
  endforeach()
  string(APPEND text ")\n")
  file(WRITE "${spec}" "${text}")
  add_test(NAME ${T_NAME}
           COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:constellation> -DSPEC=${spec}
                   -P ${PROJECT_SOURCE_DIR}/tests/support/json_check.cmake)
  set_tests_properties(${T_NAME} PROPERTIES LABELS unit TIMEOUT ${T_TIMEOUT})
endfunction()
