# The Python module snvc (pybind11): build/python/snvc/ holds the package (__init__.py and the extension _snvc), so
# that PYTHONPATH=build/python imports it; tests/python/test_python_api.py runs it in the default suite.
# `pip install .` (pyproject.toml, scikit-build-core) builds the same target and installs the package with the
# shipped weights inside it.
set(SNVC_PY_PKG ${CMAKE_BINARY_DIR}/python/snvc)
# NO_EXTRAS: no link-time optimisation (minutes of serial linking for nothing measurable: the time is in the shaders).
pybind11_add_module(_snvc MODULE NO_EXTRAS snvc_module.cpp)
target_link_libraries(_snvc PRIVATE snvc_engine)
target_compile_options(_snvc PRIVATE ${SNVC_WARNINGS})
set_target_properties(_snvc PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${SNVC_PY_PKG})
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/snvc/__init__.py ${SNVC_PY_PKG}/__init__.py COPYONLY)
file(WRITE ${SNVC_PY_PKG}/_source_dir.py "SOURCE_DIR = \"${CMAKE_SOURCE_DIR}\"\n")
if(SKBUILD)
  install(TARGETS _snvc LIBRARY DESTINATION snvc)
  install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/snvc/__init__.py DESTINATION snvc)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/weights/ DESTINATION snvc/weights
          FILES_MATCHING PATTERN "*.safetensors" PATTERN "*.json" PATTERN "validation" EXCLUDE)
endif()
