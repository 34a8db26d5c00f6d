# Command-line tools: race_sim (simulated races, their logs and full-pipeline replays), train_policy
# (the policy distillation that writes data/weights/vq2_policy.json), train_ppo (PPO on the
# simulator, docs/training.md) and racetick_log (tools over race
# logs). racetick_log finds tools/plot_run.py through RACETICK_SOURCE_DIR (or --script /
# RACETICK_PLOT_SCRIPT).
racetick_add_executable(race_sim
  race_sim/main.cpp race_sim/options.cpp race_sim/race.cpp race_sim/replay.cpp race_sim/report.cpp
  race_sim/trace_csv.cpp)
racetick_add_executable(train_policy train_policy/main.cpp)
racetick_add_executable(train_ppo train_ppo/main.cpp)
racetick_add_executable(racetick_log racetick_log.cpp)
racetick_add_executable(gate_dataset gate_dataset/main.cpp)
