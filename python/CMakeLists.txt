# The Python module `m2as` (docs/python.md): pybind11 bindings of the perceived environment, the world, the M²VAE,
# the baselines and the evaluation, against this LibTorch and Debian's python3-torch (libtorch_python, the same
# PyTorch 1.13 build), so tensors cross without a copy. Built into build/python/m2as (PYTHONPATH=build/python) and
# installed by `cmake --install` into M2AS_PYTHON_INSTALL_DIR.
set(PYBIND11_FINDPYTHON ON)
# Debian's python3 (the one python3-torch belongs to), not another python3 found first on the PATH.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python whose torch the module binds (Debian's python3-torch)")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)
find_library(M2AS_TORCH_PYTHON_LIBRARY torch_python REQUIRED)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import torch; print(torch.__version__)"
  OUTPUT_VARIABLE M2AS_PYTHON_TORCH_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE torch_found)
if(NOT torch_found EQUAL 0)
  message(FATAL_ERROR "${Python_EXECUTABLE} cannot import torch: install python3-torch (scripts/setup.sh)")
endif()
if(NOT M2AS_PYTHON_TORCH_VERSION MATCHES "^${Torch_VERSION_MAJOR}\\.${Torch_VERSION_MINOR}")
  message(FATAL_ERROR "python3's torch ${M2AS_PYTHON_TORCH_VERSION} is not this LibTorch (${Torch_VERSION})")
endif()

set(M2AS_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/m2as)
# NO_EXTRAS: no link-time optimisation (minutes of linking for nothing measurable: the time is in the library).
pybind11_add_module(m2as_python MODULE NO_EXTRAS src/module.cpp src/bind_env.cpp src/bind_models.cpp)
set_target_properties(m2as_python PROPERTIES OUTPUT_NAME _m2as LIBRARY_OUTPUT_DIRECTORY ${M2AS_PYTHON_PACKAGE_DIR})
target_link_libraries(m2as_python PRIVATE m2as m2as_opencv ${M2AS_TORCH_PYTHON_LIBRARY})
# What torch.utils.cpp_extension defines for an extension: torch/extension.h's Python parts and the module's name.
target_compile_definitions(m2as_python PRIVATE TORCH_API_INCLUDE_EXTENSION_H TORCH_EXTENSION_NAME=_m2as)
target_compile_options(m2as_python PRIVATE -Wall -Wextra -Wno-unused-parameter)

# The package's Python files next to the module, so that PYTHONPATH=build/python imports the build tree.
file(GLOB M2AS_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/m2as/*.py)
foreach(source ${M2AS_PYTHON_SOURCES})
  get_filename_component(name ${source} NAME)
  configure_file(${source} ${M2AS_PYTHON_PACKAGE_DIR}/${name} COPYONLY)
endforeach()

set(M2AS_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages/m2as
  CACHE STRING "Where `cmake --install` puts the Python package (relative to the prefix)")
install(TARGETS m2as_python LIBRARY DESTINATION ${M2AS_PYTHON_INSTALL_DIR})
install(FILES ${M2AS_PYTHON_SOURCES} DESTINATION ${M2AS_PYTHON_INSTALL_DIR})
