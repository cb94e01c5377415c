# `constellation sample | leaves | mass` on shipped queries (datasets/queries/), and the exit
# code (3) and field-naming message of bad input. Bad query files are written at configure time
# into the build tree (they reference the shipped networks by absolute path).
set(_cli $<TARGET_FILE:constellation>)
set(_q ${PROJECT_SOURCE_DIR}/datasets/queries)
set(_n ${PROJECT_SOURCE_DIR}/datasets/networks)
set(_bad ${CMAKE_CURRENT_BINARY_DIR}/cli_bad_queries)

# Runs the tool through sh so that stderr and the exit code are matched together.
function(_sample_error_test name regex)
  add_test(NAME cli:sample:${name}
           COMMAND sh -c "\"$0\" \"$@\" 2>&1; echo \"exit=$?\"" ${_cli} ${ARGN})
  set_tests_properties(cli:sample:${name} PROPERTIES LABELS unit TIMEOUT 60 PASS_REGULAR_EXPRESSION "${regex}")
endfunction()

# --- sample, every mode (JSON parsed: tests/support/json_check.cmake)
cli_json_test(NAME cli:sample:walk ARGS sample ${_q}/small_2x4x1.json --count 3 --seed 4
  CHECKS "command == sample" "seed == 4" "samples length 3" "samples.0.log_density type NUMBER"
         "samples.0.path_probability type NUMBER"
         "samples.0.source MATCHES ^(safe-node|leaf|opportunistic)$" "stats.safe_mass type OBJECT")
cli_json_test(NAME cli:sample:walk_62 ARGS sample ${_q}/point_62x8x8x1_1e-2.json --count 2
  CHECKS "samples length 2" "samples.0.outcome == action" "samples.0.safe == true"
         "samples.1.outcome == action" "samples.1.safe == true")
cli_json_test(NAME cli:sample:exact ARGS sample ${_q}/small_2x8x8x1.json --mode exact --count 2
  CHECKS "options.mode == exact" "stats.tree.resolved == true" "samples.0.outcome == action")
cli_json_test(NAME cli:sample:rejection ARGS sample ${_q}/small_2x4x1.json --mode rejection --count 5
  CHECKS "samples.0.source == rejection" "stats.box_sampler == truncated-coordinates"
         "stats.safe_fraction type NUMBER")
cli_json_test(NAME cli:sample:linear_tangent ARGS sample ${_q}/small_2x4x1.json --mode linear --count 3
  CHECKS "samples.0.model_cost type NUMBER" "samples.0.source == linear"
         "stats.linear_model == tangent-at-mean")
cli_json_test(NAME cli:sample:linear_network
  ARGS sample ${_q}/point_62x8x8x1_linear.json --mode linear --count 3 --projection qp
  CHECKS "stats.linear_model == network" "options.projection == qp")
cli_json_test(NAME cli:sample:split_and_estimator
  ARGS sample ${_q}/small_2x4x4x1.json --split network-order --estimator genz
  CHECKS "options.estimator == genz" "options.split == network-order" "samples type ARRAY")
cli_json_test(NAME cli:sample:law_exact_trials
  ARGS sample ${_q}/point_62x8x8x1_1e-2.json --law exact-trials --count 3
  CHECKS "options.law == exact-trials" "samples.0.outcome == action")
cli_json_test(NAME cli:sample:no_safe_action ARGS sample ${_q}/no_safe_action.json --count 4
  CHECKS "samples.0.outcome == no-safe-action" "samples.0.source == none"
         "stats.tree.root_dead == true")
cli_json_test(NAME cli:sample:law_bound_trials
  ARGS sample ${_q}/point_62x8x8x1_1e-2.json --law bound-trials --count 3
  CHECKS "options.law == bound-trials" "samples.0.outcome == action" "samples.2.safe == true")
cli_json_test(NAME cli:sample:law_bound_trials_d3
  ARGS sample ${_q}/small_3x6x1.json --law bound-trials --count 3 --fresh
  CHECKS "options.law == bound-trials" "options.fresh == true" "samples length 3"
         "samples.2.safe == true")
cli_json_test(NAME cli:sample:auto ARGS sample ${_q}/point_62x8x8x1_half.json --mode auto --count 3
  CHECKS "options.mode == auto" "samples.0.rejection_draws type NUMBER"
         "samples.0.source == rejection" "stats.safe_proposals type NUMBER")
cli_json_test(NAME cli:sample:auto_tree
  ARGS sample ${_q}/point_62x8x8x1_1e-4.json --mode auto --auto-rejection-draws 0 --count 2
       --fresh
  CHECKS "options.fresh == true" "samples.0.rejection_draws == 0"
         "samples.0.source MATCHES ^(leaf|safe-node|opportunistic)$" "samples.1.safe == true")
cli_json_test(NAME cli:sample:rejection_budget
  ARGS sample ${_q}/no_safe_action.json --mode rejection --max-proposals 1000
  CHECKS "samples.0.outcome == budget")
cli_json_test(NAME cli:sample:fallback
  ARGS sample ${_q}/no_safe_action.json --mode rejection --time-limit-ms 1
       --max-proposals 1000000000000
  CHECKS "samples.0.safe == false" "samples.0.source == fallback")
cli_json_test(NAME cli:sample:list ARGS sample --list
  CHECKS "bounders type ARRAY" "estimators contains exact-2d" "modes contains rejection"
         "splits contains widest-bound" "samplers contains tilting" "samplers contains envelope-2d"
         "modes contains auto" "laws contains bound-trials")
cli_json_test(NAME cli:sample:list_splits ARGS sample --list-splits
  CHECKS "splits contains network-order")

# --- leaves: 2->4->1 has 11 activation regions in the box; probabilities sum to 1.
cli_json_test(NAME cli:sample:leaves ARGS leaves ${_q}/small_2x4x1.json
  CHECKS "count == 11" "leaves length 11" "leaves.0.cost_lower type NUMBER"
         "leaves.0.cost_upper type NUMBER" "leaves.0.log_probability type NUMBER"
         "leaves.0.pattern MATCHES ^[01][01][01][01]$" "leaves.0.probability > 0"
         "probability_sum >= 0.99999999" "probability_sum <= 1.00000001")
cli_json_test(NAME cli:sample:leaves_estimator ARGS leaves ${_q}/small_2x4x1.json --estimator genz
  CHECKS "estimator == genz" "probability_sum >= 0.99" "probability_sum < 1.01")

# --- mass: the root interval is [0, 1]; a resolved small tree gives lower = upper.
cli_json_test(NAME cli:sample:mass_root ARGS mass ${_q}/small_2x4x1.json --nodes 0
  CHECKS "expansions == 0" "safe_mass.lower <= 0" "safe_mass.lower >= 0" "safe_mass.upper >= 1"
         "safe_mass.upper <= 1")
cli_json_test(NAME cli:sample:mass ARGS mass ${_q}/small_2x4x1.json --nodes 1000
  CHECKS "refine_status == resolved" "safe_mass.lower type NUMBER")
cli_json_test(NAME cli:sample:mass_no_safe ARGS mass ${_q}/no_safe_action.json
  CHECKS "no_safe_action == true")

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
