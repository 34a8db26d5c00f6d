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
endif()
