# Bad input by class (README "Bad input"): one data-driven pytest over every command that reads
# outside data; the cases, their messages and exit codes are the table in tests/cli/bad_input.py.
add_test(NAME cli:bad_input
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_LIST_DIR}/bad_input.py)
set_tests_properties(cli:bad_input PROPERTIES LABELS unit TIMEOUT 300
  ENVIRONMENT "CONSTELLATION_CLI=$<TARGET_FILE:constellation>")
