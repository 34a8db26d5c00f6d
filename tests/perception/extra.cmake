# Learned perception beyond the unit tests (both need the tools, built with the examples):
# - the training script's smoke test (3 iterations, export, OpenCV check); skipped without torch;
# - a flight with the shipped gate network: race_sim, vq2 look (learned detector by default), circuit,
#   two seeds, every gate in order without a collision on both.
if(RACETICK_BUILD_EXAMPLES)
  add_test(NAME "tools/train_gate_net smoke"
    COMMAND ${CMAKE_SOURCE_DIR}/tools/train_gate_net/smoke_test.sh $<TARGET_FILE:gate_dataset>
            ${RACETICK_TEST_OUTPUT_DIR}/train_gate_net_smoke)
  set_tests_properties("tools/train_gate_net smoke" PROPERTIES SKIP_RETURN_CODE 77 LABELS "perception;tools" TIMEOUT 600)
  # Seeds 1 and 2, which the shipped model flies (its 10-seed figures, 6/10 on circuit, are in
  # docs/perception.md): a regression guard, not the issue's 10/10 target.
  add_test(NAME "perception/learned gate net flies the vq2 look on circuit (2 seeds)"
    COMMAND $<TARGET_FILE:race_sim> --track circuit --look vq2 --telemetry vq1 --detector learned --seeds 2
            --no-log --quiet)
  set_tests_properties("perception/learned gate net flies the vq2 look on circuit (2 seeds)" PROPERTIES
    PASS_REGULAR_EXPRESSION "success 2/2" LABELS "perception;learned-targets" TIMEOUT 900)
endif()
if(RACETICK_BUILD_EXAMPLES)
  # The real VQ2 host's conditions: the vq2 look, camera + IMU only (the ESKF, its gate-fix noise from
  # the model's sidecar data/models/gate_net.eskf.json), the trajectory pilot, circuit, two seeds.
  add_test(NAME "perception/learned gate net flies the vq2 look on VQ2 telemetry (trajectory pilot, circuit, 2 seeds)"
    COMMAND $<TARGET_FILE:race_sim> --track circuit --look vq2 --controller trajectory --seeds 2 --no-log --quiet)
  set_tests_properties("perception/learned gate net flies the vq2 look on VQ2 telemetry (trajectory pilot, circuit, 2 seeds)"
    PROPERTIES PASS_REGULAR_EXPRESSION "success 2/2" LABELS "perception;learned-targets" TIMEOUT 900)
endif()
if(RACETICK_BUILD_EXAMPLES)
  # The colour pipeline through a wide-angle lens it is told (data/sim/vq2_wide_lens.json: the VQ2 host,
  # camera + IMU only), the trajectory pilot, height_turns, three seeds (10/10 on 10 seeds; told a
  # pinhole 5/10: docs/perception.md, "Lens distortion").
  add_test(NAME "perception/the colour pipeline flies the VQ2 host through a wide-angle lens (height_turns, 3 seeds)"
    COMMAND $<TARGET_FILE:race_sim> --track height_turns --controller trajectory
            --sim-config ${CMAKE_SOURCE_DIR}/data/sim/vq2_wide_lens.json --seeds 3 --no-log --quiet)
  set_tests_properties("perception/the colour pipeline flies the VQ2 host through a wide-angle lens (height_turns, 3 seeds)"
    PROPERTIES PASS_REGULAR_EXPRESSION "success 3/3" LABELS "perception" TIMEOUT 600)
endif()
