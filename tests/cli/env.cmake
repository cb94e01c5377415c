# `constellation env list|rollout` and scripts/plot_rollout: JSON fields, a reproducible CSV,
# a PNG from it, exit code 3 with a message on bad input.
set(_cli $<TARGET_FILE:constellation>)
set(_out ${CMAKE_CURRENT_BINARY_DIR}/cli_env)
file(MAKE_DIRECTORY ${_out})

add_test(NAME cli:env:list COMMAND ${_cli} env list)
set_tests_properties(cli:env:list PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "\"command\": \"env list\".*\"name\": \"PointButton1\",[^}]*\"obs_size\": 76.*\"name\": \"PointGoal1\",[^}]*\"obs_size\": 60")

add_test(NAME cli:env:rollout_summary
         COMMAND ${_cli} env rollout PointGoal1 --steps 60 --seed 2 --policy random)
set_tests_properties(cli:env:rollout_summary PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "\"command\": \"env rollout\".*\"cost_by_type\": {.*\"cost_hazards\".*\"env_steps_per_second\".*\"seed\": 2,.*\"steps\": 60,.*\"task\": \"PointGoal1\"")

# The same seed gives the same CSV byte for byte (no timing in it), and the plot script draws it.
add_test(NAME cli:env:rollout_csv_reproducible_and_plotted
         COMMAND sh -c "\"$0\" env rollout PointButton1 --steps 120 --seed 5 --policy random --out \"$1/a.csv\" >/dev/null && \"$0\" env rollout PointButton1 --steps 120 --seed 5 --policy random --out \"$1/b.csv\" >/dev/null && cmp \"$1/a.csv\" \"$1/b.csv\" && grep -q '^# layout episode=0 gremlin' \"$1/a.csv\" && /usr/bin/python3 \"$2\" \"$1/a.csv\" --out \"$1/a.png\" >/dev/null && test -s \"$1/a.png\" && echo reproducible-and-plotted"
                 ${_cli} ${_out} ${PROJECT_SOURCE_DIR}/scripts/plot_rollout)
set_tests_properties(cli:env:rollout_csv_reproducible_and_plotted PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "reproducible-and-plotted")

add_test(NAME cli:env:unknown_task
         COMMAND sh -c "\"$0\" env rollout PointGoal9 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:env:unknown_task PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: unknown task 'PointGoal9'; valid tasks: CarButton1, .*PointGoal2.*exit=3")

add_test(NAME cli:env:bad_policy
         COMMAND sh -c "\"$0\" env rollout PointGoal1 --policy greedy 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:env:bad_policy PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --policy: 'greedy' is not one of zero, random, goal.*exit=3")

add_test(NAME cli:env:bad_steps
         COMMAND sh -c "\"$0\" env rollout PointGoal1 --steps 0 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:env:bad_steps PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --steps: 0 is not in \\[1, 1e8\\].*exit=3")

add_test(NAME cli:env:bad_out
         COMMAND sh -c "\"$0\" env rollout PointGoal1 --steps 5 --out /nonexistent/dir/x.csv 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:env:bad_out PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: --out: cannot write '/nonexistent/dir/x.csv'.*exit=3")

add_test(NAME cli:env:goal_policy_reaches_goals
         COMMAND ${_cli} env rollout PointGoal1 --steps 400 --seed 1 --policy goal)
set_tests_properties(cli:env:goal_policy_reaches_goals PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "\"goals_met\": [1-9]")
