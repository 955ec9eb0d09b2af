cmake_minimum_required(VERSION 3.20)
# C is enabled because ITK's HDF5 module probes a C compiler.
project(voxrig VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# The binary lands at build/voxrig.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

option(VOXRIG_BUILD_TESTS "Build the unit tests" ON)
option(VOXRIG_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(VOXRIG_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(VOXRIG_FUZZ "Build the libFuzzer harnesses in fuzz/ (implies VOXRIG_SANITIZE)" OFF)
# The Python module (python/): off in the sanitizer build, whose libraries Python cannot load
# without preloading the sanitizer runtime.
if(VOXRIG_SANITIZE OR VOXRIG_FUZZ)
  set(VOXRIG_PYTHON_DEFAULT OFF)
else()
  set(VOXRIG_PYTHON_DEFAULT ON)
endif()
option(VOXRIG_PYTHON "Build the Python module (import voxrig)" ${VOXRIG_PYTHON_DEFAULT})
# Unity builds: each header-only dependency (CLI11, nlohmann-json, Eigen, GoogleTest) is compiled
# once per batch of sources instead of once per source. On two cores this halves the build; the
# sources stay one file per command and per algorithm. Off for checking that every file includes
# what it uses.
option(VOXRIG_UNITY_BUILD "Compile sources in batches (CMake unity build)" ON)
set(CMAKE_UNITY_BUILD ${VOXRIG_UNITY_BUILD})
if(NOT DEFINED CMAKE_UNITY_BUILD_BATCH_SIZE)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

# OpenVDB ships its FindOpenVDB.cmake module in its own folder (Debian: the multiarch lib dir).
find_path(VOXRIG_OPENVDB_MODULE_DIR FindOpenVDB.cmake
          PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB lib64/cmake/OpenVDB
          DOC "folder holding FindOpenVDB.cmake")
if(NOT VOXRIG_OPENVDB_MODULE_DIR)
  message(FATAL_ERROR "FindOpenVDB.cmake not found: install libopenvdb-dev (scripts/setup.sh)")
endif()
list(APPEND CMAKE_MODULE_PATH ${VOXRIG_OPENVDB_MODULE_DIR})
# stb: Debian's libstb-dev puts the headers in include/stb and builds the implementations as libstb.
find_path(VOXRIG_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
find_library(VOXRIG_STB_LIBRARY stb REQUIRED)

find_package(TBB REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenVDB REQUIRED)
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIONRRD ITKIONIFTI ITKIOMeta ITKIOGDCM ITKIOTIFF)
find_package(ZLIB REQUIRED)

# Designated initialisers leave fields at their defaults on purpose.
set(VOXRIG_WARNINGS -Wall -Wextra -Werror -Wno-missing-field-initializers -Wno-error=deprecated-declarations)
if(VOXRIG_UNITY_BUILD)
  # In a batch every source is an included file, so GCC takes each file-local type for one that
  # leaks out of a header.
  list(APPEND VOXRIG_WARNINGS -Wno-subobject-linkage)
endif()
if(VOXRIG_FUZZ)
  set(VOXRIG_SANITIZE ON)  # the fuzzers live in the sanitizer build
endif()
if(VOXRIG_SANITIZE)
  # GCC's -Wmaybe-uninitialized misfires inside Eigen under -fsanitize at low optimisation.
  list(APPEND VOXRIG_WARNINGS -Wno-maybe-uninitialized)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# trace-cmp: the comparison callbacks libFuzzer turns into value-profile feedback (no-ops in
# every other program, see src/core/sanitizer_cov_stubs.cpp), so one build serves the sanitizer
# tests and the fuzzers. Only the code that reads files is instrumented (the readers, the JSON and
# interchange parsers, the .vxs decoder): a callback on every comparison of the distance
# transform, the regrowth or the renderer guides no fuzzer and only slows the sanitizer tests.
set(VOXRIG_TRACE_CMP)
if(VOXRIG_FUZZ)
  set(VOXRIG_TRACE_CMP -fsanitize-coverage=trace-cmp)
endif()
if(VOXRIG_FUZZ)
  # libFuzzer harnesses. Debian's ITK 5.2 headers refuse clang ("Unsupported compiler"), so the
  # fuzzers are built with GCC like the rest, and link libFuzzer's engine (libfuzzer-14-dev) for
  # main(). See docs/fuzzing.md.
  file(GLOB VOXRIG_LIBFUZZER_CANDIDATES
       /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-${CMAKE_SYSTEM_PROCESSOR}.a)
  if(NOT VOXRIG_LIBFUZZER_CANDIDATES)
    message(FATAL_ERROR "libFuzzer not found: install libfuzzer-14-dev (scripts/setup.sh --test)")
  endif()
  list(GET VOXRIG_LIBFUZZER_CANDIDATES 0 VOXRIG_LIBFUZZER)
endif()

# ---- library ---------------------------------------------------------------
add_library(voxrig_core
  src/core/error.cpp
  src/core/grid.cpp
  src/core/progress.cpp
  src/core/segment.cpp
  src/core/atomic_file.cpp
  src/core/timings.cpp
  src/core/text.cpp
  src/core/memory.cpp
  src/core/plugin.cpp
  src/core/polyline.cpp
  src/core/block_halo.cpp
  $<$<BOOL:${VOXRIG_FUZZ}>:${CMAKE_SOURCE_DIR}/src/core/sanitizer_cov_stubs.cpp>
  src/dt/chamfer345.cpp
  src/dt/label_chamfer.cpp
  src/dt/metric.cpp
  src/dt/euclidean.cpp
  src/skeleton/thinness.cpp
  src/tree/skeleton_tree.cpp
  src/tree/tree_io.cpp
  src/regrow/reconstruct.cpp
  src/regrow/grey.cpp
  src/generate/shapes.cpp
  src/generate/neurites.cpp
  src/pose/limb.cpp
  src/pose/armature.cpp
  src/pose/pose.cpp
  src/pose/animation.cpp
  src/path/centerline.cpp
  src/path/network.cpp
  src/path/centerline_tree.cpp
  src/path/path_io.cpp
  src/path/centerline_formats.cpp
  src/filter/filter.cpp
  src/filter/smooth.cpp
  src/morph/morph.cpp
  src/model/model.cpp
  src/physics/simulate.cpp
  src/rig/rig.cpp
  src/rig/template.cpp
)
target_include_directories(voxrig_core PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(voxrig_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json TBB::tbb PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(voxrig_core PRIVATE ${VOXRIG_WARNINGS})
if(VOXRIG_FUZZ)
  set_source_files_properties(src/tree/tree_io.cpp src/pose/pose.cpp src/pose/animation.cpp
                              src/model/model.cpp src/morph/morph.cpp
                              PROPERTIES COMPILE_OPTIONS "${VOXRIG_TRACE_CMP}")
endif()

# File formats. voxrig_io links no third-party reader: ITK, GDCM and OpenVDB live in backend
# libraries loaded on first use (core/plugin.hpp), so a process that reads none of their formats
# (voxrig --version, a raw file) never loads them.
add_library(voxrig_io
  src/io/volume_io.cpp
  src/io/itk_io.cpp
  src/io/vdb_io.cpp
  src/io/raw_io.cpp
  src/io/dicom_lengths.cpp
  src/io/dicom_io.cpp
  src/io/tiff_io.cpp
  src/io/isolate.cpp
)
target_include_directories(voxrig_io PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(voxrig_io PUBLIC voxrig_core)
target_compile_options(voxrig_io PRIVATE ${VOXRIG_WARNINGS} ${VOXRIG_TRACE_CMP})

# The backends: shared libraries no voxrig library links; each is found beside libvoxrig_core.so
# and loaded by dlopen (core/plugin.hpp). --as-needed keeps each to the third-party libraries it
# calls (ITK_LIBRARIES names all of ITK, GDCM's reader included).
function(voxrig_backend name)
  add_library(${name} SHARED ${ARGN})
  target_compile_options(${name} PRIVATE "$<$<COMPILE_LANGUAGE:CXX>:${VOXRIG_WARNINGS}>" "$<$<COMPILE_LANGUAGE:CXX>:${VOXRIG_TRACE_CMP}>")
  target_link_options(${name} PRIVATE -Wl,--as-needed)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src/io)
endfunction()
foreach(format nrrd meta nifti)
  string(TOUPPER ${format} upper)
  voxrig_backend(voxrig_itk_${format} src/io/backend_itk.cpp)
  target_compile_definitions(voxrig_itk_${format} PRIVATE VOXRIG_ITK_${upper}=1)
  target_link_libraries(voxrig_itk_${format} PRIVATE voxrig_io ${ITK_LIBRARIES} ZLIB::ZLIB)
  target_include_directories(voxrig_itk_${format} SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
  set_target_properties(voxrig_itk_${format} PROPERTIES UNITY_BUILD OFF)
endforeach()
voxrig_backend(voxrig_series src/io/backend_dicom.cpp src/io/backend_tiff.cpp src/io/slice_stack.cpp)
target_link_libraries(voxrig_series PRIVATE voxrig_io ${ITK_LIBRARIES})
voxrig_backend(voxrig_openvdb src/io/backend_openvdb.cpp src/io/vdb_walk.cpp)
target_link_libraries(voxrig_openvdb PUBLIC voxrig_io PRIVATE OpenVDB::openvdb)
voxrig_backend(voxrig_mesh src/edit/backend_mesh.cpp)
target_link_libraries(voxrig_mesh PRIVATE voxrig_core OpenVDB::openvdb)
target_include_directories(voxrig_mesh PRIVATE ${CMAKE_SOURCE_DIR}/src/edit)
# ITK ships its own copy of Eigen, which cannot share a translation unit with the system Eigen.
set_target_properties(voxrig_series PROPERTIES UNITY_BUILD OFF)
target_include_directories(voxrig_series SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
set(VOXRIG_BACKENDS voxrig_itk_nrrd voxrig_itk_meta voxrig_itk_nifti voxrig_series voxrig_openvdb voxrig_mesh)

# Pictures: the ray caster, PNG (stb), text labels, video through the ffmpeg program.
add_library(voxrig_render src/render/image.cpp src/render/render.cpp src/render/video.cpp src/render/flythrough.cpp
            src/render/slice.cpp)
target_link_libraries(voxrig_render PUBLIC voxrig_core PRIVATE ${VOXRIG_STB_LIBRARY})
target_include_directories(voxrig_render SYSTEM PRIVATE ${VOXRIG_STB_INCLUDE_DIR})
target_compile_options(voxrig_render PRIVATE ${VOXRIG_WARNINGS})

# Interchange with animation tools: BVH (own reader/writer) and glTF 2.0 (tinygltf).
find_library(TINYGLTF_LIBRARY tinygltf REQUIRED)
# The Blender add-on (python/voxrig_blender/*.py) is embedded by the assembler and zipped by
# minizip (zlib's contrib, Debian's libminizip-dev): `voxrig blender-addon` needs no source tree.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MINIZIP REQUIRED IMPORTED_TARGET minizip)
enable_language(ASM)
set(VOXRIG_ADDON_FILES __init__.py posing.py shading.py live.py ui.py blender_manifest.toml)
set(addon_asm "/* The Blender add-on's sources (generated by CMakeLists.txt). */\n  .section .rodata\n")
set(addon_deps)
set(addon_table "// The add-on's files: VOXRIG_ADDON_FILE(index, name) (generated by CMakeLists.txt).\n")
set(i 0)
foreach(f ${VOXRIG_ADDON_FILES})
  set(src ${CMAKE_SOURCE_DIR}/python/voxrig_blender/${f})
  string(APPEND addon_table "VOXRIG_ADDON_FILE(${i}, \"${f}\")\n")
  string(APPEND addon_asm "  .global voxrig_addon_${i}\n  .global voxrig_addon_${i}_end\n  .balign 16\nvoxrig_addon_${i}:\n  .incbin \"${src}\"\nvoxrig_addon_${i}_end:\n  .byte 0\n")
  list(APPEND addon_deps ${src})
  math(EXPR i "${i} + 1")
endforeach()
string(APPEND addon_asm "  .section .note.GNU-stack,\"\",@progbits\n")
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/blender/addon_assets.S CONTENT "${addon_asm}")
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/blender/addon_files.inc CONTENT "${addon_table}")
set_source_files_properties(${CMAKE_BINARY_DIR}/blender/addon_assets.S PROPERTIES OBJECT_DEPENDS "${addon_deps}")
add_library(voxrig_interchange src/interchange/bvh.cpp src/interchange/gltf.cpp src/interchange/retarget.cpp
            src/interchange/blender_addon.cpp ${CMAKE_BINARY_DIR}/blender/addon_assets.S)
target_link_libraries(voxrig_interchange PUBLIC voxrig_core PRIVATE ${TINYGLTF_LIBRARY} PkgConfig::MINIZIP)
target_include_directories(voxrig_interchange PRIVATE ${CMAKE_BINARY_DIR}/blender)
set_source_files_properties(src/interchange/blender_addon.cpp PROPERTIES
  COMPILE_DEFINITIONS "VOXRIG_PYTHON_BUILD_DIR=\"${CMAKE_BINARY_DIR}/python\""
  OBJECT_DEPENDS ${CMAKE_BINARY_DIR}/blender/addon_files.inc SKIP_UNITY_BUILD_INCLUSION ON)
target_include_directories(voxrig_interchange SYSTEM PRIVATE ${VOXRIG_STB_INCLUDE_DIR})
target_compile_options(voxrig_interchange PRIVATE "$<$<COMPILE_LANGUAGE:CXX>:${VOXRIG_WARNINGS}>" "$<$<COMPILE_LANGUAGE:CXX>:${VOXRIG_TRACE_CMP}>")

# The .vxs codec: skeleton or mask payloads, xz (liblzma) and a CRC-32 (zlib); the anchor sizes
# it reports use the volume writers.
find_package(LibLZMA REQUIRED)
add_library(voxrig_codec src/codec/vxs.cpp src/codec/label_coder.cpp)
target_link_libraries(voxrig_codec PUBLIC voxrig_io PRIVATE LibLZMA::LibLZMA ZLIB::ZLIB)
target_compile_options(voxrig_codec PRIVATE ${VOXRIG_WARNINGS} ${VOXRIG_TRACE_CMP})

# The method's steps end to end (read -> segment -> DT -> skeleton -> tree -> rig, label maps,
# animation to frames and video), on top of the algorithms and the I/O.
add_library(voxrig_pipeline src/pipeline/skeletonize.cpp src/pipeline/labels.cpp src/pipeline/animate.cpp)
target_link_libraries(voxrig_pipeline PUBLIC voxrig_io voxrig_codec voxrig_render voxrig_interchange)
target_compile_options(voxrig_pipeline PRIVATE ${VOXRIG_WARNINGS})

# Showcases built from the pipeline's steps: the demo, the report and the figure sheets.
add_library(voxrig_showcase src/showcase/demo.cpp src/showcase/report.cpp src/showcase/figure.cpp src/showcase/walk.cpp)
target_link_libraries(voxrig_showcase PUBLIC voxrig_pipeline)
target_compile_options(voxrig_showcase PRIVATE ${VOXRIG_WARNINGS})

# ---- editor ------------------------------------------------------------------
# The session and its HTTP server (cpp-httplib: Debian builds it as a shared library); the page is bundled from web/ by
# esbuild (npm packages pinned by web/package-lock.json, installed by scripts/setup.sh) and
# embedded in the library, so voxrig edit serves it with nothing fetched at run time.
# Its header must be compiled with the options the library was (pkg-config's Cflags: TLS, zlib and
# brotli support), or the two disagree on the classes' layout.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB IMPORTED_TARGET cpp-httplib)
if(NOT HTTPLIB_FOUND)
  message(FATAL_ERROR "cpp-httplib not found: install libcpp-httplib-dev (scripts/setup.sh)")
endif()
set(VOXRIG_WEB_DIR ${CMAKE_SOURCE_DIR}/web)
set(VOXRIG_ESBUILD ${VOXRIG_WEB_DIR}/node_modules/.bin/esbuild)
find_program(VOXRIG_NODE node)
set(VOXRIG_WEB_ASSETS)
if(VOXRIG_NODE AND EXISTS ${VOXRIG_ESBUILD} AND EXISTS ${VOXRIG_WEB_DIR}/node_modules/three/package.json)
  set(VOXRIG_HAVE_WEB 1)
  enable_language(ASM)
  file(GLOB VOXRIG_WEB_SOURCES CONFIGURE_DEPENDS ${VOXRIG_WEB_DIR}/src/*.js)
  add_custom_command(
    OUTPUT ${CMAKE_BINARY_DIR}/web/app.js
    COMMAND ${VOXRIG_ESBUILD} ${VOXRIG_WEB_DIR}/src/main.js --bundle --minify --format=esm --target=es2020
            --outfile=${CMAKE_BINARY_DIR}/web/app.js --log-level=warning
    DEPENDS ${VOXRIG_WEB_SOURCES} ${VOXRIG_WEB_DIR}/package-lock.json
    WORKING_DIRECTORY ${VOXRIG_WEB_DIR}
    COMMENT "Bundling the editor's page (esbuild)")
  set(VOXRIG_WEB_JS ${CMAKE_BINARY_DIR}/web/app.js)
  set(VOXRIG_WEB_HTML ${VOXRIG_WEB_DIR}/index.html)
  configure_file(src/edit/web_assets.S.in ${CMAKE_BINARY_DIR}/web/web_assets.S @ONLY)
  set_source_files_properties(${CMAKE_BINARY_DIR}/web/web_assets.S PROPERTIES
                              OBJECT_DEPENDS "${VOXRIG_WEB_JS};${VOXRIG_WEB_HTML}")
  set(VOXRIG_WEB_ASSETS ${CMAKE_BINARY_DIR}/web/web_assets.S)
else()
  set(VOXRIG_HAVE_WEB 0)
  message(WARNING "web/node_modules is missing: voxrig edit is built without its page (run scripts/setup.sh)")
endif()
add_library(voxrig_edit src/edit/session.cpp src/edit/mesh.cpp src/edit/server.cpp)
target_link_libraries(voxrig_edit PUBLIC voxrig_pipeline)
target_compile_definitions(voxrig_edit PRIVATE VOXRIG_HAVE_WEB=${VOXRIG_HAVE_WEB})
target_compile_options(voxrig_edit PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${VOXRIG_WARNINGS}>)
set_target_properties(voxrig_edit PROPERTIES UNITY_BUILD OFF)
# The HTTP server and the embedded page, a backend too: cpp-httplib loads OpenSSL at start.
voxrig_backend(voxrig_server src/edit/backend_server.cpp ${VOXRIG_WEB_ASSETS})
target_link_libraries(voxrig_server PRIVATE voxrig_edit PkgConfig::HTTPLIB)
target_compile_definitions(voxrig_server PRIVATE VOXRIG_HAVE_WEB=${VOXRIG_HAVE_WEB})
target_include_directories(voxrig_server PRIVATE ${CMAKE_SOURCE_DIR}/src/edit)
set_target_properties(voxrig_server PROPERTIES UNITY_BUILD OFF)
list(APPEND VOXRIG_BACKENDS voxrig_server)

# ---- CLI ---------------------------------------------------------------------
add_executable(voxrig
  apps/voxrig/main.cpp
  apps/voxrig/common.cpp
  apps/voxrig/cmd_generate.cpp
  apps/voxrig/cmd_rig.cpp
  apps/voxrig/cmd_info.cpp
  apps/voxrig/cmd_path.cpp
  apps/voxrig/cmd_centerlines.cpp
  apps/voxrig/cmd_distance.cpp
  apps/voxrig/cmd_skeleton.cpp
  apps/voxrig/cmd_reconstruct.cpp
  apps/voxrig/cmd_compare.cpp
  apps/voxrig/cmd_demo.cpp
  apps/voxrig/cmd_render.cpp
  apps/voxrig/cmd_figure.cpp
  apps/voxrig/cmd_report.cpp
  apps/voxrig/cmd_joints.cpp
  apps/voxrig/cmd_pose.cpp
  apps/voxrig/cmd_animate.cpp
  apps/voxrig/cmd_export.cpp
  apps/voxrig/cmd_convert.cpp
  apps/voxrig/cmd_compress.cpp
  apps/voxrig/cmd_smooth.cpp
  apps/voxrig/cmd_model.cpp
  apps/voxrig/cmd_morph.cpp
  apps/voxrig/cmd_simulate.cpp
  apps/voxrig/cmd_edit.cpp
  apps/voxrig/cmd_blender_addon.cpp
)
target_link_libraries(voxrig PRIVATE voxrig_showcase voxrig_edit CLI11::CLI11)
add_dependencies(voxrig ${VOXRIG_BACKENDS})  # loaded at run time, so built with it
target_compile_options(voxrig PRIVATE ${VOXRIG_WARNINGS})

if(VOXRIG_PYTHON)
  # Debian's interpreter, whatever else is first on PATH (the module is built for one Python).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  add_subdirectory(python)
endif()
if(VOXRIG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VOXRIG_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
if(VOXRIG_BUILD_BENCH)
  add_subdirectory(bench)
endif()
