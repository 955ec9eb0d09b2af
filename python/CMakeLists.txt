# The Python module: `import voxrig`, pybind11 over the same library as the CLI (Debian's
# pybind11-dev, for Debian's /usr/bin/python3). The package is assembled in build/python/voxrig/
# (PYTHONPATH=build/python) and installed by `cmake --install` into Python's site-packages, with
# the voxrig libraries beside the module (found through $ORIGIN).
find_package(pybind11 CONFIG REQUIRED)

# NO_EXTRAS: no link-time optimisation (the bindings only call into the library; LTO doubled the
# link on two cores for no measurable gain).
pybind11_add_module(_voxrig MODULE NO_EXTRAS src/module.cpp src/core.cpp src/io.cpp src/codec.cpp src/dt.cpp src/skeleton.cpp
                    src/pipeline.cpp src/rig.cpp src/tree.cpp src/blocks.cpp src/interchange.cpp src/render.cpp)
target_link_libraries(_voxrig PRIVATE voxrig_pipeline)
add_dependencies(_voxrig ${VOXRIG_BACKENDS})  # loaded at run time, from beside libvoxrig_core.so
target_compile_options(_voxrig PRIVATE ${VOXRIG_WARNINGS})
set(VOXRIG_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/voxrig)
set_target_properties(_voxrig PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${VOXRIG_PYTHON_PACKAGE}
                                         INSTALL_RPATH "$ORIGIN")

# The pure-Python part and the stubs, copied beside the module whenever they change.
set(VOXRIG_PYTHON_SOURCES __init__.py __init__.pyi py.typed dask.py)
set(copied)
foreach(f ${VOXRIG_PYTHON_SOURCES})
  add_custom_command(OUTPUT ${VOXRIG_PYTHON_PACKAGE}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/voxrig/${f} ${VOXRIG_PYTHON_PACKAGE}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/voxrig/${f})
  list(APPEND copied ${VOXRIG_PYTHON_PACKAGE}/${f})
endforeach()
add_custom_target(voxrig_python ALL DEPENDS ${copied} _voxrig)

execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('purelib', 'posix_prefix', {'base': ''}).lstrip('/'))"
                OUTPUT_VARIABLE VOXRIG_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
set(VOXRIG_PYTHON_INSTALL_DIR "${VOXRIG_PYTHON_SITE}/voxrig" CACHE STRING "where cmake --install puts the voxrig package (relative to the prefix)")
set_target_properties(voxrig_core voxrig_io voxrig_render voxrig_interchange voxrig_codec voxrig_pipeline ${VOXRIG_BACKENDS}
                      PROPERTIES INSTALL_RPATH "$ORIGIN")
install(TARGETS _voxrig voxrig_core voxrig_io voxrig_render voxrig_interchange voxrig_codec voxrig_pipeline ${VOXRIG_BACKENDS}
        LIBRARY DESTINATION ${VOXRIG_PYTHON_INSTALL_DIR})
foreach(f ${VOXRIG_PYTHON_SOURCES})
  install(FILES voxrig/${f} DESTINATION ${VOXRIG_PYTHON_INSTALL_DIR})
endforeach()
