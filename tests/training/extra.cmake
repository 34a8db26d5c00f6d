# tests/training includes the trainers' headers (tools/train_ppo, tools/nn): they are tools, not
# library headers, so the include path is added here.
if(TARGET test_training)
  target_include_directories(test_training PRIVATE ${PROJECT_SOURCE_DIR}/tools)
endif()
