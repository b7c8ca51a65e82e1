cmake_minimum_required(VERSION 3.16)
project(rotor_twin_msgs)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(diagnostic_msgs REQUIRED)

set(_interface_deps builtin_interfaces std_msgs diagnostic_msgs)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ProbeBlock.msg"
  "msg/HarmonicAmplitude.msg"
  "msg/SteadyStatePrediction.msg"
  "msg/SeverityEstimate.msg"
  "msg/FaultReport.msg"
  "msg/Progress.msg"
  "msg/SpeedCommand.msg"
  "msg/HoldUntil.msg"
  "srv/SetSpeed.srv"
  "srv/SetFault.srv"
  DEPENDENCIES ${_interface_deps}
)

# Fix for the ROS 2 PyPI wheels: their exported <dep>__rosidl_generator_py targets
# name the include directories of the machine the wheels were built on
# (/opt/python/cp311-cp311/...), and generation fails with "includes non-existent
# path". Only when such a path does not exist, point the target at this machine's
# Python and NumPy headers. On a regular ROS 2 install the paths exist and nothing
# is changed.
set(_py_fix_deps ${_interface_deps} service_msgs)
foreach(dep ${_py_fix_deps})
  set(_t ${dep}::${dep}__rosidl_generator_py)
  if(TARGET ${_t})
    get_target_property(_incs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    set(_broken FALSE)
    if(_incs)
      foreach(_d ${_incs})
        if(NOT _d MATCHES "^\\$<" AND NOT EXISTS "${_d}")
          set(_broken TRUE)
        endif()
      endforeach()
    endif()
    if(_broken)
      if(NOT Python3_NumPy_INCLUDE_DIRS)
        find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
      endif()
      message(STATUS "rotor_twin_msgs: fixing include dirs of ${_t} (PyPI wheel paths)")
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()

if(BUILD_TESTING)
  # `colcon test`: the generated Python interfaces, from this package's install prefix
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(interfaces test/test_interfaces.py
    APPEND_ENV PYTHONPATH=${CMAKE_INSTALL_PREFIX}/${PYTHON_INSTALL_DIR}
    APPEND_LIBRARY_DIRS ${CMAKE_INSTALL_PREFIX}/lib
    TIMEOUT 120)
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
