# libFuzzer harnesses: one binary per parser, in the sanitizer build (ASan and UBSan everywhere,
# comparison tracing on the code that reads files: see the top-level VOXRIG_SANITIZE and
# VOXRIG_FUZZ options). ITK, GDCM,
# libtiff, OpenVDB and tinygltf run uninstrumented, so a fault inside them shows as a crash.
# voxrig_fuzzer(NAME SOURCE [NO_SMOKE] DEFINITIONS...): NO_SMOKE builds the harness without a
# CI smoke run (an open finding in a third-party library: docs/fuzzing.md says which).
function(voxrig_fuzzer name source)
  set(defs ${ARGN})
  set(smoke ON)
  if("NO_SMOKE" IN_LIST defs)
    list(REMOVE_ITEM defs NO_SMOKE)
    set(smoke OFF)
  endif()
  add_executable(${name} ${source} new_limit.cpp)
  target_link_libraries(${name} PRIVATE voxrig_pipeline)
  add_dependencies(${name} ${VOXRIG_BACKENDS})
  # The libraries call the comparison callbacks the executable defines.
  target_link_options(${name} PRIVATE -rdynamic)
  target_compile_definitions(${name} PRIVATE ${defs})
  target_compile_options(${name} PRIVATE ${VOXRIG_TRACE_CMP})
  target_link_libraries(${name} PRIVATE ${VOXRIG_LIBFUZZER} pthread)
  # A short smoke run of each, from its seed corpus (copied: the run adds inputs to the copy).
  if(smoke)
    add_test(NAME ${name}_smoke
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh $<TARGET_FILE:${name}> ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(${name}_smoke PROPERTIES TIMEOUT 120 LABELS fuzz)
  endif()
endfunction()

voxrig_fuzzer(fuzz_nrrd fuzz_volume.cpp FUZZ_EXT=".nrrd")
voxrig_fuzzer(fuzz_mha fuzz_volume.cpp FUZZ_EXT=".mha")
voxrig_fuzzer(fuzz_nifti fuzz_volume.cpp FUZZ_EXT=".nii")
voxrig_fuzzer(fuzz_nifti_gz fuzz_volume.cpp FUZZ_EXT=".nii.gz")
voxrig_fuzzer(fuzz_vdb fuzz_volume.cpp FUZZ_EXT=".vdb")
voxrig_fuzzer(fuzz_tiff fuzz_volume.cpp FUZZ_EXT=".tif")
voxrig_fuzzer(fuzz_raw fuzz_raw.cpp)
voxrig_fuzzer(fuzz_dicom fuzz_dicom.cpp)
voxrig_fuzzer(fuzz_tree fuzz_json.cpp FUZZ_KIND=0)
voxrig_fuzzer(fuzz_pose fuzz_json.cpp FUZZ_KIND=1)
voxrig_fuzzer(fuzz_animation fuzz_json.cpp FUZZ_KIND=2)
voxrig_fuzzer(fuzz_bvh fuzz_import.cpp FUZZ_EXT=".bvh")
voxrig_fuzzer(fuzz_gltf fuzz_import.cpp FUZZ_EXT=".glb")
voxrig_fuzzer(fuzz_vxs fuzz_vxs.cpp)
voxrig_fuzzer(fuzz_edit fuzz_edit.cpp)
target_link_libraries(fuzz_edit PRIVATE voxrig_edit)
target_link_libraries(fuzz_vxs PRIVATE ZLIB::ZLIB)
