# Learned perception beyond the unit tests (needs the tools, built with the examples): the training
# script's smoke test (3 iterations, export, OpenCV check); skipped without torch.
if(RACETICK_BUILD_EXAMPLES)
  add_test(NAME "tools/train_gate_net smoke"
    COMMAND ${CMAKE_SOURCE_DIR}/tools/train_gate_net/smoke_test.sh $<TARGET_FILE:gate_dataset>
            ${RACETICK_TEST_OUTPUT_DIR}/train_gate_net_smoke)
  set_tests_properties("tools/train_gate_net smoke" PROPERTIES SKIP_RETURN_CODE 77 LABELS "perception;tools" TIMEOUT 600)
endif()
