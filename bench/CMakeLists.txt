find_package(benchmark REQUIRED)
add_executable(voxrig_bench
  bench_main.cpp
  bench_dt.cpp
  bench_skeleton.cpp
  bench_tree.cpp
  bench_regrow.cpp
  bench_pipeline.cpp
  bench_render.cpp
  bench_scans.cpp
  bench_path.cpp
  bench_codec.cpp
  bench_support.cpp
  bench_edit.cpp
  bench_rig.cpp
  bench_labels.cpp
  elbow_study.cpp
)
target_link_libraries(voxrig_bench PRIVATE voxrig_showcase voxrig_edit benchmark::benchmark)
add_dependencies(voxrig_bench ${VOXRIG_BACKENDS})
# ${CMAKE_SOURCE_DIR}/src: the reader-process benchmark measures an internal of the readers.
target_include_directories(voxrig_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_compile_options(voxrig_bench PRIVATE ${VOXRIG_WARNINGS})
target_compile_definitions(voxrig_bench PRIVATE VOXRIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# One step on a raw volume, timed as the peers' drivers time theirs (bench/compare_peers.py).
add_executable(voxrig_peer_driver peer_driver.cpp)
target_link_libraries(voxrig_peer_driver PRIVATE voxrig_core)
target_compile_options(voxrig_peer_driver PRIVATE ${VOXRIG_WARNINGS})
