# tests/training includes the trainers' headers (tools/train_ppo, tools/nn): they are tools, not
# library headers, so the include path is added here.
if(TARGET test_training)
  target_include_directories(test_training PRIVATE ${PROJECT_SOURCE_DIR}/tools)
endif()

# The shipped PPO policy from the command line: `race_sim --controller ppo` picks
# data/weights/ppo_policy.json (VQ2 telemetry: IMU only, the vision pipeline, the ESKF), and refuses
# --no-map for it with the file and the field named (its gate comes from the map).
if(RACETICK_BUILD_EXAMPLES)
  add_test(NAME "training/race_sim --controller ppo flies circuit on VQ2 telemetry (2 seeds)"
    COMMAND $<TARGET_FILE:race_sim> --track circuit --controller ppo --telemetry vq2 --seeds 2 --no-log --quiet)
  set_tests_properties("training/race_sim --controller ppo flies circuit on VQ2 telemetry (2 seeds)"
    PROPERTIES PASS_REGULAR_EXPRESSION "controller ppo, .*success 2/2" LABELS training TIMEOUT 600)
  add_test(NAME "training/race_sim --controller ppo --no-map is refused, naming the field"
    COMMAND $<TARGET_FILE:race_sim> --track circuit --controller ppo --no-map --no-log --quiet)
  set_tests_properties("training/race_sim --controller ppo --no-map is refused, naming the field"
    PROPERTIES PASS_REGULAR_EXPRESSION
      "ppo_policy.json: field 'observation.gate_source' is \"map\": the policy flies to the map's gates"
    LABELS training TIMEOUT 120)

  # train_ppo's command line: a bad value is refused with the option named, before any training.
  add_test(NAME "training/train_ppo refuses a value out of range, naming the option"
    COMMAND $<TARGET_FILE:train_ppo> --task tracks --track-start-probability 1.5)
  set_tests_properties("training/train_ppo refuses a value out of range, naming the option"
    PROPERTIES PASS_REGULAR_EXPRESSION "--track-start-probability is in \\[0, 1\\], got 1.5" LABELS training TIMEOUT 60)
  add_test(NAME "training/train_ppo refuses a value that is not a number"
    COMMAND $<TARGET_FILE:train_ppo> --crash-penalty ten)
  set_tests_properties("training/train_ppo refuses a value that is not a number"
    PROPERTIES PASS_REGULAR_EXPRESSION "option --crash-penalty: expected a number, got 'ten'" LABELS training TIMEOUT 60)
  add_test(NAME "training/train_ppo refuses an option without its value"
    COMMAND $<TARGET_FILE:train_ppo> --iterations)
  set_tests_properties("training/train_ppo refuses an option without its value"
    PROPERTIES PASS_REGULAR_EXPRESSION "option --iterations needs a value" LABELS training TIMEOUT 60)
endif()
