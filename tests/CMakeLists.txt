find_package(GTest REQUIRED)
include(GoogleTest)

add_library(voxrig_testing INTERFACE)
target_include_directories(voxrig_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

function(voxrig_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE voxrig_showcase voxrig_testing GTest::gtest_main)
  add_dependencies(${name} ${VOXRIG_BACKENDS})  # loaded at run time (core/plugin.hpp)
  target_compile_options(${name} PRIVATE ${VOXRIG_WARNINGS})
  target_compile_definitions(${name} PRIVATE VOXRIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

voxrig_test(test_core core/test_plugin.cpp core/test_text.cpp core/test_grid.cpp core/test_segment.cpp core/test_atomic_file.cpp core/test_polyline.cpp
            core/test_memory.cpp core/test_allocator.cpp core/test_error.cpp core/test_progress.cpp core/test_timings.cpp)
voxrig_test(test_dt dt/test_chamfer345.cpp dt/test_euclidean.cpp dt/test_metric.cpp dt/test_label_chamfer.cpp)
voxrig_test(test_skeleton skeleton/test_thinness.cpp)
voxrig_test(test_tree tree/test_skeleton_tree.cpp tree/test_tree_io.cpp)
voxrig_test(test_regrow regrow/test_reconstruct.cpp regrow/test_grey.cpp)
voxrig_test(test_generate generate/test_shapes.cpp)
voxrig_test(test_io io/test_volume_io.cpp io/test_isolate.cpp io/test_itk_io.cpp io/test_raw_io.cpp io/test_vdb_io.cpp
            io/test_tiff_io.cpp io/test_dicom_io.cpp)
target_include_directories(test_io PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(test_io PRIVATE ZLIB::ZLIB)  # zlib streams for MetaImage's compressed blocks
# Writes VDB files in every layout OpenVDB has, and hostile variants of them.
voxrig_test(test_vdb io/test_vdb_walk.cpp)
target_link_libraries(test_vdb PRIVATE voxrig_openvdb OpenVDB::openvdb)
target_include_directories(test_vdb PRIVATE ${CMAKE_SOURCE_DIR}/src)
# The blended-joints study lives with the benchmarks; its figures are tested here.
voxrig_test(test_pose pose/test_limb.cpp pose/test_pose.cpp pose/test_armature.cpp pose/test_animation.cpp
            ${CMAKE_SOURCE_DIR}/bench/elbow_study.cpp)
target_include_directories(test_pose PRIVATE ${CMAKE_SOURCE_DIR}/bench)
voxrig_test(test_interchange interchange/test_bvh.cpp interchange/test_gltf.cpp interchange/test_blender_addon.cpp)
target_link_libraries(test_interchange PRIVATE ZLIB::ZLIB)
voxrig_test(test_render render/test_render.cpp render/test_flythrough.cpp render/test_slice.cpp render/test_image.cpp
            render/test_video.cpp)
voxrig_test(test_path path/test_centerline.cpp path/test_centerline_formats.cpp path/test_network.cpp path/test_path_io.cpp path/test_centerline_tree.cpp)
voxrig_test(test_codec codec/test_vxs.cpp codec/test_label_coder.cpp)
voxrig_test(test_morph morph/test_morph.cpp)
voxrig_test(test_filter filter/test_smooth.cpp filter/test_filter.cpp)
voxrig_test(test_model model/test_model.cpp)
voxrig_test(test_physics physics/test_simulate.cpp)
voxrig_test(test_rig rig/test_rig.cpp)
voxrig_test(test_pipeline pipeline/test_skeletonize.cpp pipeline/test_blockwise.cpp pipeline/test_labels.cpp pipeline/test_animate.cpp)

# The CLI contract, exercised through the real binary.
add_test(NAME cli_contract
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(cli_contract PROPERTIES TIMEOUT 600)

# The rig through the real binary, on the insect, the figure and Debian's scans.
add_test(NAME rig_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/rig/test_rig_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(rig_cli PROPERTIES TIMEOUT 600)
# Template rigs on characters made from Rigify's metarigs, against the metarigs' joints.
add_test(NAME rig_templates
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/rig/test_templates.py $<TARGET_FILE:voxrig>
                 ${CMAKE_CURRENT_BINARY_DIR}/rig_templates)
set_tests_properties(rig_templates PROPERTIES TIMEOUT 600)

# Real-scan formats and metrics, with scans written by pydicom and tifffile and SciPy's EDT.
add_test(NAME scans_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/io/test_scans.sh $<TARGET_FILE:voxrig>)
set_tests_properties(scans_cli PROPERTIES TIMEOUT 600)

# Real scans from Debian's packages (scripts/setup.sh --test fetches them).
add_test(NAME real_scans
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/io/test_real_data.sh $<TARGET_FILE:voxrig>)
set_tests_properties(real_scans PROPERTIES TIMEOUT 900)

# Real clients: Blender headless and the Khronos glTF validator (installed by setup.sh --test).
add_test(NAME blender_roundtrip
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_blender.sh $<TARGET_FILE:voxrig>)
set_tests_properties(blender_roundtrip PROPERTIES TIMEOUT 600)
# The Blender add-on from its zip: import, live regrowth, regrow = pose + reconstruct, bake, Cycles.
add_test(NAME blender_addon
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon.sh $<TARGET_FILE:voxrig>)
set_tests_properties(blender_addon PROPERTIES TIMEOUT 600)

# Every example in README.md and docs/ runs (the Debian scans come from scripts/setup.sh --test).
add_test(NAME doc_examples
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_doc_examples.sh $<TARGET_FILE:voxrig>)
set_tests_properties(doc_examples PROPERTIES TIMEOUT 900)

# Ctrl-C and SIGTERM during animate and a turntable: exit 130 within a second, nothing staged
# left, earlier outputs unchanged.
add_test(NAME cli_interrupt
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_interrupt.py $<TARGET_FILE:voxrig>)
set_tests_properties(cli_interrupt PROPERTIES TIMEOUT 300)

# Byte-identical outputs for 1 and 2 threads and across runs, for every command that writes.
add_test(NAME cli_determinism
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_determinism.sh $<TARGET_FILE:voxrig>)
set_tests_properties(cli_determinism PROPERTIES TIMEOUT 900)

# The bad-input catalogue: malformed files and arguments, their exit codes and messages.
add_test(NAME bad_input_catalogue
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/catalogue/run_catalogue.py $<TARGET_FILE:voxrig>)
set_tests_properties(bad_input_catalogue PROPERTIES TIMEOUT 900)

# Centrelines, networks, exports and fly-throughs through the CLI, read back by VTK and ffprobe.
add_test(NAME path_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/path/test_path_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(path_cli PROPERTIES TIMEOUT 600)
add_test(NAME compress_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/codec/test_compress_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(compress_cli PROPERTIES TIMEOUT 300)
add_test(NAME model_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/model/test_model_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(model_cli PROPERTIES TIMEOUT 300)

# The Python module (import voxrig) against the CLI, SciPy and its own promises, under pytest.
if(VOXRIG_PYTHON)
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;VOXRIG_CLI=$<TARGET_FILE:voxrig>"
                       TIMEOUT 600)
  # `cmake --install` gives a package that imports from site-packages alone (its libraries beside it).
  add_test(NAME python_install
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/test_install.sh ${CMAKE_BINARY_DIR} ${Python3_EXECUTABLE})
endif()

# The editor: its session and mesh, its HTTP server through a real client, the command, and the
# page in Debian's chromium driven by playwright-core (npm, web/package-lock.json).
voxrig_test(test_edit edit/test_session.cpp edit/test_server.cpp edit/test_mesh.cpp)
target_link_libraries(test_edit PRIVATE voxrig_edit voxrig_showcase PkgConfig::HTTPLIB)
add_test(NAME edit_cli
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/edit/test_edit_cli.py $<TARGET_FILE:voxrig>)
set_tests_properties(edit_cli PROPERTIES TIMEOUT 300)
if(VOXRIG_HAVE_WEB)
  add_test(NAME edit_browser COMMAND node --test ${CMAKE_CURRENT_SOURCE_DIR}/web/test_editor.mjs)
  set_tests_properties(edit_browser PROPERTIES TIMEOUT 600 ENVIRONMENT
                       "VOXRIG_CLI=$<TARGET_FILE:voxrig>;VOXRIG_WEB_TIMINGS=${CMAKE_BINARY_DIR}/edit_browser_timings.json")
endif()

# Label maps through the real binary: every label at once against each alone, labels carried.
add_test(NAME labels_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_labels_cli.sh $<TARGET_FILE:voxrig>)
set_tests_properties(labels_cli PROPERTIES TIMEOUT 600)

# The showcases: the demo, the figure sheets and the report.
voxrig_test(test_showcase showcase/test_demo.cpp showcase/test_figure.cpp showcase/test_report.cpp)
