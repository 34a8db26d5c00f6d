# Command-line tools over race logs. racetick_log finds tools/plot_run.py through RACETICK_SOURCE_DIR
# (or --script / RACETICK_PLOT_SCRIPT).
racetick_add_executable(racetick_log racetick_log.cpp)
