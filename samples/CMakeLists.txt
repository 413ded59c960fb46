# The facsmap CLI. Each subcommand lives in its own cmd_<name>.cpp and registers itself in main.cpp.
add_executable(facsmap
  facsmap/main.cpp
  facsmap/terminal_progress.cpp
  facsmap/fit_messages.cpp
  facsmap/output_directory.cpp
  facsmap/stop_signals.cpp
  facsmap/bench_harness.cpp
  facsmap/cmd_bench.cpp
  facsmap/cmd_conform.cpp
  facsmap/cmd_landmarks.cpp
  facsmap/auto_landmarks.cpp
  facsmap/bench_conform.cpp
  facsmap/bench_landmarks.cpp
  facsmap/bench_io.cpp
  facsmap/bench_transfer.cpp
  facsmap/bench_blend.cpp
  facsmap/bench_playback.cpp
  facsmap/bench_crowd.cpp
  facsmap/bench_dense_target.cpp
  facsmap/bench_render.cpp
  facsmap/cmd_animate.cpp
  facsmap/cmd_info.cpp
  facsmap/cmd_transfer.cpp
  facsmap/source_loading.cpp
  facsmap/play_to_files.cpp
  facsmap/cmd_demo.cpp
  facsmap/cmd_export.cpp
  facsmap/cmd_render.cpp
  facsmap/cmd_ict_identity.cpp
  facsmap/cmd_stimuli.cpp
  facsmap/bench_stimuli.cpp
  facsmap/cmd_batch.cpp
  facsmap/batch_runner.cpp
)
target_link_libraries(facsmap PRIVATE facsmap::solver facsmap::fixtures CLI11::CLI11 benchmark::benchmark nlohmann_json::nlohmann_json
                      facsmap_warnings facsmap_sanitizers)
if(FACSMAP_BUILD_ENGINE)
  target_link_libraries(facsmap PRIVATE facsmap::engine facsmap::baselines)
endif()
install(TARGETS facsmap RUNTIME DESTINATION bin)
# The demo finds the committed landmark files of the shared faces (data/landmarks) in the source tree.
target_compile_definitions(facsmap PRIVATE FACSMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
