# The Python module (docs/python.md): the package python/sketch2mocap/ (its __init__.py,
# type stubs and py.typed) with the compiled part _core, laid out in the build tree as it
# is installed, so PYTHONPATH=<build>/python imports it (tests/python does).
set(S2M_PY_PACKAGE "${CMAKE_CURRENT_BINARY_DIR}/sketch2mocap")

pybind11_add_module(s2m_python MODULE
  src/module.cc
  src/convert.cc
  src/database.cc
  src/search.cc
  src/index.cc
  src/motion.cc
  src/evaluate.cc
)
target_include_directories(s2m_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(s2m_python PRIVATE s2m_app pybind11_json)
target_compile_definitions(s2m_python PRIVATE S2M_VERSION="${PROJECT_VERSION}")
set_target_properties(s2m_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY "${S2M_PY_PACKAGE}")

# The pure-Python files, copied at configure time (a change re-runs CMake).
foreach(file __init__.py _errors.py __init__.pyi py.typed)
  configure_file(sketch2mocap/${file} "${S2M_PY_PACKAGE}/${file}" COPYONLY)
endforeach()

# The on-demand libraries a command may load (FBX, glTF and Collada input; drawings on
# paper for eval's image input) go beside the module; __init__.py points the loaders at
# them (S2M_ASSIMP_LIBRARY, S2M_IMAGE_LIBRARY) unless the environment already does.
add_dependencies(s2m_python s2m_assimp s2m_image)
add_custom_command(TARGET s2m_python POST_BUILD
  COMMAND "${CMAKE_COMMAND}" -E copy_if_different "$<TARGET_FILE:s2m_assimp>" "$<TARGET_FILE:s2m_image>"
          "${S2M_PY_PACKAGE}/"
  VERBATIM)

# cmake --install BUILD --component python: the package into the interpreter's
# site-packages (its sysconfig platlib; -DS2M_PYTHON_SITE=DIR for another folder).
execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['platlib'])"
                OUTPUT_VARIABLE S2M_PY_PLATLIB OUTPUT_STRIP_TRAILING_WHITESPACE)
set(S2M_PYTHON_SITE "${S2M_PY_PLATLIB}" CACHE PATH "Where cmake --install puts the Python package")
install(DIRECTORY "${S2M_PY_PACKAGE}/" DESTINATION "${S2M_PYTHON_SITE}/sketch2mocap" COMPONENT python
        PATTERN "__pycache__" EXCLUDE)
