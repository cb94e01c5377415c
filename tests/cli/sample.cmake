# `constellation sample | leaves | mass` on shipped queries (datasets/queries/), and the exit
# code (3) and field-naming message of bad input. Bad query files are written at configure time
# into the build tree (they reference the shipped networks by absolute path).
set(_cli $<TARGET_FILE:constellation>)
set(_q ${PROJECT_SOURCE_DIR}/datasets/queries)
set(_n ${PROJECT_SOURCE_DIR}/datasets/networks)
set(_bad ${CMAKE_CURRENT_BINARY_DIR}/cli_bad_queries)

function(_sample_test name regex)
  add_test(NAME cli:sample:${name} COMMAND ${ARGN})
  set_tests_properties(cli:sample:${name} PROPERTIES LABELS unit TIMEOUT 60 PASS_REGULAR_EXPRESSION "${regex}")
endfunction()

# Runs the tool through sh so that stderr and the exit code are matched together.
function(_sample_error_test name regex)
  add_test(NAME cli:sample:${name}
           COMMAND sh -c "\"$0\" \"$@\" 2>&1; echo \"exit=$?\"" ${_cli} ${ARGN})
  set_tests_properties(cli:sample:${name} PROPERTIES LABELS unit TIMEOUT 60 PASS_REGULAR_EXPRESSION "${regex}")
endfunction()

# --- sample, every mode
_sample_test(walk "\"command\": \"sample\".*\"log_density\".*\"path_probability\".*\"source\": \"(safe-node|leaf|opportunistic)\".*\"seed\": 4,.*\"safe_mass\""
             ${_cli} sample ${_q}/small_2x4x1.json --count 3 --seed 4)
_sample_test(walk_62 "\"outcome\": \"action\".*\"safe\": true"
             ${_cli} sample ${_q}/point_62x8x8x1_1e-2.json --count 2)
_sample_test(exact "\"mode\": \"exact\".*\"resolved\": true"
             ${_cli} sample ${_q}/small_2x8x8x1.json --mode exact --count 2)
_sample_test(rejection "\"source\": \"rejection\".*\"box_sampler\": \"truncated-coordinates\".*\"safe_fraction\""
             ${_cli} sample ${_q}/small_2x4x1.json --mode rejection --count 5)
_sample_test(linear_tangent "\"model_cost\".*\"source\": \"linear\".*\"linear_model\": \"tangent-at-mean\""
             ${_cli} sample ${_q}/small_2x4x1.json --mode linear --count 3)
_sample_test(linear_network "\"linear_model\": \"network\""
             ${_cli} sample ${_q}/point_62x8x8x1_linear.json --mode linear --count 3 --projection qp)
_sample_test(split_and_estimator "\"estimator\": \"genz\".*\"split\": \"network-order\".*\"samples\""
             ${_cli} sample ${_q}/small_2x4x4x1.json --split network-order --estimator genz)
_sample_test(law_exact_trials "\"law\": \"exact-trials\".*\"outcome\": \"action\""
             ${_cli} sample ${_q}/point_62x8x8x1_1e-2.json --law exact-trials --count 3)
_sample_test(no_safe_action "\"outcome\": \"no-safe-action\".*\"source\": \"none\".*\"root_dead\": true"
             ${_cli} sample ${_q}/no_safe_action.json --count 4)
_sample_test(law_bound_trials "\"law\": \"bound-trials\".*\"outcome\": \"action\".*\"safe\": true"
             ${_cli} sample ${_q}/point_62x8x8x1_1e-2.json --law bound-trials --count 3)
_sample_test(law_bound_trials_d3 "\"law\": \"bound-trials\".*\"safe\": true"
             ${_cli} sample ${_q}/small_3x6x1.json --law bound-trials --count 3 --fresh)
_sample_test(auto "\"rejection_draws\": [0-9]+.*\"source\": \"rejection\".*\"mode\": \"auto\".*\"safe_proposals\""
             ${_cli} sample ${_q}/point_62x8x8x1_half.json --mode auto --count 3)
_sample_test(auto_tree "\"fresh\": true.*\"rejection_draws\": 0.*\"source\": \"(leaf|safe-node|opportunistic)\""
             ${_cli} sample ${_q}/point_62x8x8x1_1e-4.json --mode auto --auto-rejection-draws 0 --count 2 --fresh)
_sample_test(rejection_budget "\"outcome\": \"budget\""
             ${_cli} sample ${_q}/no_safe_action.json --mode rejection --max-proposals 1000)
_sample_test(fallback "\"safe\": false.*\"source\": \"fallback\""
             ${_cli} sample ${_q}/no_safe_action.json --mode rejection --time-limit-ms 1
                     --max-proposals 1000000000000)
_sample_test(list "\"bounders\".*\"estimators\".*\"exact-2d\".*\"laws\".*\"bound-trials\".*\"modes\".*\"auto\".*\"rejection\".*\"samplers\".*\"envelope-2d\".*\"splits\".*\"widest-bound\""
             ${_cli} sample --list)
_sample_test(list_splits "\"splits\".*\"network-order\"" ${_cli} sample --list-splits)

# --- leaves: 2->4->1 has 11 activation regions in the box; probabilities sum to 1.
_sample_test(leaves "\"count\": 11.*\"leaves\".*\"cost_lower\".*\"cost_upper\".*\"log_probability\".*\"pattern\": \"[01][01][01][01]\".*\"probability\".*\"probability_sum\": (1\\.0|0\\.99999999|1\\.00000000)"
             ${_cli} leaves ${_q}/small_2x4x1.json)
_sample_test(leaves_estimator "\"estimator\": \"genz\".*\"probability_sum\": (1\\.0|0\\.99|1\\.00)"
             ${_cli} leaves ${_q}/small_2x4x1.json --estimator genz)

# --- mass: the root interval is [0, 1]; a resolved small tree gives lower = upper.
_sample_test(mass_root "\"expansions\": 0.*\"safe_mass\": {[^}]*\"lower\": 0\\.0,[^}]*\"upper\": 1\\.0"
             ${_cli} mass ${_q}/small_2x4x1.json --nodes 0)
_sample_test(mass "\"refine_status\": \"resolved\".*\"safe_mass\""
             ${_cli} mass ${_q}/small_2x4x1.json --nodes 1000)
_sample_test(mass_no_safe "\"no_safe_action\": true" ${_cli} mass ${_q}/no_safe_action.json)

# --- bad input: exit 3, the field named.
file(MAKE_DIRECTORY ${_bad})
file(WRITE ${_bad}/nan_limit.json
  "{\"network\": \"${_n}/random_2x4x1_seed2.json\", \"mean\": [0, 0], \"std\": [1, 1], \"limit\": \"nan\"}")
file(WRITE ${_bad}/state_size.json
  "{\"network\": \"${_n}/random_62x8x8x1_seed7.json\", \"state\": [0, 0, 0], \"mean\": [0, 0], \"std\": [1, 1], \"limit\": 0}")
file(WRITE ${_bad}/missing_network.json
  "{\"network\": \"no_such_network.json\", \"mean\": [0, 0], \"std\": [1, 1], \"limit\": 0}")
file(WRITE ${_bad}/singular.json
  "{\"network\": \"${_n}/random_2x4x1_seed2.json\", \"mean\": [0, 0], \"covariance\": [[1, 1], [1, 1]], \"limit\": 0}")
file(WRITE ${_bad}/inverted_box.json
  "{\"network\": \"${_n}/random_2x4x1_seed2.json\", \"mean\": [0, 0], \"std\": [1, 1], \"lower\": [-1, 1], \"upper\": [1, -1], \"limit\": 0}")
file(WRITE ${_bad}/no_mass_box.json
  "{\"network\": \"${_n}/random_2x4x1_seed2.json\", \"mean\": [0, 0], \"std\": [1, 1], \"lower\": [90, 0], \"upper\": [91, 1], \"limit\": 0}")
file(WRITE ${_bad}/linear_outputs.json
  "{\"network\": \"${_n}/random_62x8x8x1_seed7.json\", \"state\": [0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0], \"mean\": [0, 0], \"std\": [1, 1], \"limit\": 0, \"linear_network\": \"${_n}/random_62x8x8x1_seed7.json\"}")

_sample_error_test(bad_nan_limit "error: .*nan_limit.json: limit: is NaN.*exit=3"
                   sample ${_bad}/nan_limit.json)
_sample_error_test(bad_state_size "error: .*state: has size 3, but the network takes 62 inputs and the policy has 2 actions.*must have size 60.*exit=3"
                   sample ${_bad}/state_size.json)
_sample_error_test(bad_missing_network "error: .*missing_network.json: network: network file '.*no_such_network.json' does not exist.*exit=3"
                   sample ${_bad}/missing_network.json)
_sample_error_test(bad_singular "error: .*covariance.*singular.*exit=3" sample ${_bad}/singular.json)
_sample_error_test(bad_inverted_box "error: .*lower/upper: the box is inverted or empty at index 1.*exit=3"
                   sample ${_bad}/inverted_box.json)
_sample_error_test(bad_no_mass_box "error: .*lower/upper: the box contains no mass.*exit=3"
                   sample ${_bad}/no_mass_box.json)
_sample_error_test(bad_linear_inputs "error: .*linear_network: takes 62 inputs, but the state has size 60.*exit=3"
                   sample ${_bad}/linear_outputs.json)
# A 60 -> 2 linear network: d + 1 = 3 outputs are needed.
string(REPEAT "0," 59 _zeros)
file(WRITE ${_bad}/linear_60x2.json
  "{\"layers\": [{\"weights\": [[${_zeros}0], [${_zeros}0]], \"biases\": [0, 0]}]}")
file(READ ${_bad}/linear_outputs.json _lin)
string(REPLACE "\"linear_network\": \"${_n}/random_62x8x8x1_seed7.json\"" "\"linear_network\": \"linear_60x2.json\"" _lin "${_lin}")
file(WRITE ${_bad}/linear_output_count.json "${_lin}")
_sample_error_test(bad_linear_outputs "error: .*linear_network: has 2 outputs, but must have d \\+ 1 = 3.*exit=3"
                   sample ${_bad}/linear_output_count.json)
_sample_error_test(bad_missing_query "error: .*absent.json: cannot open file.*exit=3"
                   sample ${_bad}/absent.json)
_sample_error_test(bad_mode "error: --mode: unknown sampling mode 'greedy'.*exit=3"
                   sample ${_q}/small_2x4x1.json --mode greedy)
_sample_error_test(bad_count "error: --count: must be at least 1.*exit=3"
                   sample ${_q}/small_2x4x1.json --count 0)
_sample_error_test(bad_time_limit "error: --time-limit-ms: must be a finite number.*exit=3"
                   sample ${_q}/small_2x4x1.json --time-limit-ms -5)
_sample_error_test(bad_split "error: --split: unknown splitting strategy 'random'.*exit=3"
                   sample ${_q}/small_2x4x1.json --split random)
_sample_error_test(bad_no_query "error: sample: QUERY.json: missing.*exit=3" sample)
_sample_error_test(leaves_nan_limit "error: .*limit: is NaN.*exit=3" leaves ${_bad}/nan_limit.json)
_sample_error_test(leaves_bad_estimator "error: .*estimator.*exit=3"
                   leaves ${_q}/small_2x4x1.json --estimator magic)
_sample_error_test(mass_state_size "error: .*state: has size 3.*exit=3" mass ${_bad}/state_size.json)
_sample_error_test(mass_negative_nodes "error: --nodes: must be >= 0.*exit=3"
                   mass ${_q}/small_2x4x1.json --nodes -1)
_sample_error_test(bad_law "--law: unknown walk law 'sideways'.*exit=3"
                   sample ${_q}/small_2x4x1.json --law sideways)
